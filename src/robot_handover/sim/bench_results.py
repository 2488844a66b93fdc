"""What the transfer bench (:mod:`robot_handover.sim.transfer_bench`) gives: the hardware
a release policy is built on, and one trial's trace and result."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable

import numpy as np
from numpy.typing import NDArray

from robot_handover.control.grip_actuation import CompliantGripModel

Array = NDArray[np.float64]


@dataclass(frozen=True)
class BenchHardware:
    """What the bench offers a release policy to be built on (no simulator types).

    Attributes:
        joint_error_gain_rad_per_n: ``K`` of eq 5 for the elbow, from the known-weight
            calibration (§V-B) on this bench.
        elbow_index, wrist_index: joint indices in the seam's arrays.
        wrist_lever_m: ``L_T`` of eq 2 (wrist axis to tool centre) [m].
        wrist_torque_sign: sign of the wrist torque reading under a downward load (the
            hinges turn about +y, so a load at +x drives the joint positive and the servo
            answers with a negative torque).
        grasp_model: the compliant gripper's grasp model (§V-C), or None.
        fk: forward kinematics joints (3,) -> TCP (3,) [m].
    """

    joint_error_gain_rad_per_n: float
    elbow_index: int
    wrist_index: int
    wrist_lever_m: float
    wrist_torque_sign: float
    grasp_model: CompliantGripModel | None
    fk: Callable[[Array], Array]


@dataclass(frozen=True)
class TransferTrace:
    """Time series of one trial at control rate (N samples).

    Attributes:
        t: time (N,) [s], 0 at the end of the reach.
        receiver_load_n: the receiver's measured load (noise + zero-phase filter) (N,) [N].
        receiver_load_true_n: the force the receiver's hand applies, vertical (N,) [N].
        robot_load_est_n: the policy's load estimate where it has one, else NaN (N,) [N].
        grip_cmd_n: the grip force the policy commanded (N,) [N] (NaN for position mode).
        grip_true_n: mean normal force of the two pads on the object (N,) [N].
        tool_z_m: height of the object's centre (N,) [m].
        bump: True while the object touches the bar (N,).
        guarded: True while the policy's acceleration guard holds (N,).
    """

    t: Array
    receiver_load_n: Array
    receiver_load_true_n: Array
    robot_load_est_n: Array
    grip_cmd_n: Array
    grip_true_n: Array
    tool_z_m: Array
    bump: NDArray[np.bool_]
    guarded: NDArray[np.bool_]


@dataclass(frozen=True)
class TransferResult:
    """One trial: the trace, when the policy let go (s after the reach, or None), faults seen."""

    trace: TransferTrace
    release_time_s: float | None
    weight_n: float
    faults: tuple[str, ...]
    config: dict[str, Any]

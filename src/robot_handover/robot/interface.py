"""What a robot cell offers (layer 7): the simulated cell and a real driver implement this.

All poses are in the world frame unless the name says otherwise; SI units.
The value types it returns live in :mod:`robot_handover.signals` (importable by
every layer). The interface is deliberately small: joint position commands at control rate,
a gripper command, and the sensors (joint state, wrist wrench, RGB-D camera,
receiver hand observations). Everything above (planning, control, episode)
knows a robot only through it.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

from robot_handover.signals import (  # noqa: F401  (re-exported for robot drivers)
    CameraIntrinsics,
    GripperState,
    HandObservation,
    JointState,
    KinematicModel,
    RGBDFrame,
    Wrench,
)

Array = NDArray[np.float64]


@runtime_checkable
class RobotCell(Protocol):
    """The cell an episode drives. One call of :meth:`step` advances one control period."""

    control_dt: float

    def time(self) -> float: ...

    def step(self) -> None: ...

    def joint_state(self) -> JointState: ...

    def command_joints(self, q_target: Array) -> None:
        """Joint position targets (6,) [rad] for the next control period."""

    def command_gripper(self, close: float, force_limit_n: float | None = None) -> None:
        """Close fraction in [0, 1] and, when given, the squeeze force limit [N]."""

    def gripper_state(self) -> GripperState: ...

    def wrist_wrench(self) -> Wrench: ...

    def camera_frame(self) -> RGBDFrame: ...

    def receiver_hand(self) -> HandObservation: ...

    def kinematics(self) -> "KinematicModel": ...


class CellMonitor(Protocol):
    """Ground truth for evaluation and a safety check, sampled every control tick. A
    simulated cell knows everything; on a real robot it is backed by the safety system
    (or absent)."""

    def sample(self) -> dict[str, float]:
        """Scalars for the trace (e.g. receiver load [N], robot-receiver distance [m])."""

    def tool_pose(self) -> Array | None:
        """The tool's true pose (4, 4) or None when unknown."""

    def palm_pose(self) -> Array | None:
        """The receiver's true palm pose (4, 4) or None."""

    def violation(self) -> tuple[str, str] | None:
        """(failure reason, detail) when safety is violated (e.g. robot touches the person)."""

    def receiver_holds_tool(self) -> bool | None:
        """Whether the receiver holds the tool (None when unknown)."""

    def tool_dropped(self) -> bool | None:
        """Whether the tool fell (None when unknown)."""

    def summary(self) -> dict[str, float]:
        """Metrics at the end of the episode (e.g. minimum robot-receiver distance [m])."""

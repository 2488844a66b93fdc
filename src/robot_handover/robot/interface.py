"""What a robot cell offers (layer 7): the simulated cell and a real driver implement this.

All poses are in the world frame unless the name says otherwise; SI units.
The interface is deliberately small: joint position commands at control rate,
a gripper command, and the sensors (joint state, wrist wrench, RGB-D camera,
receiver hand observations). Everything above (planning, control, episode)
knows a robot only through it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import mujoco
import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]


@dataclass(frozen=True)
class JointState:
    """Arm joint state at time ``t`` [s].

    Attributes:
        q: joint positions (6,) [rad]; dq: velocities (6,) [rad/s];
        tau: actuator torques (6,) [N m]; q_cmd: last commanded positions (6,) [rad].
    """

    t: float
    q: Array
    dq: Array
    tau: Array
    q_cmd: Array


@dataclass(frozen=True)
class Wrench:
    """Wrist force/torque reading in the world frame, gripper's weight included.

    Attributes:
        t: time [s]; force (3,) [N]: the force the gripper (and what it holds) exerts on the
        wrist flange; torque (3,) [N m] about the sensor origin.
    """

    t: float
    force: Array
    torque: Array


@dataclass(frozen=True)
class GripperState:
    """Parallel gripper state.

    Attributes:
        t: time [s]; opening_m: distance between the finger pads [m];
        command: last command in [0, 1] (0 open, 1 closed);
        force_limit_n: force limit in effect [N]; grip_force_n: estimated squeeze force [N].
    """

    t: float
    opening_m: float
    command: float
    force_limit_n: float
    grip_force_n: float


@dataclass(frozen=True)
class CameraIntrinsics:
    """Pinhole intrinsics: fx, fy, cx, cy [px]; width, height [px]."""

    fx: float
    fy: float
    cx: float
    cy: float
    width: int
    height: int

    def K(self) -> Array:
        """The 3x3 camera matrix."""
        return np.array([[self.fx, 0, self.cx], [0, self.fy, self.cy], [0, 0, 1.0]])


@dataclass(frozen=True)
class RGBDFrame:
    """One RGB-D frame.

    Attributes:
        t: time [s]; rgb (H, W, 3) uint8; depth (H, W) float [m] along the optical axis,
        0 or NaN where missing; intrinsics; T_world_camera (4, 4) with the OpenCV camera
        convention (x right, y down, z forward).
    """

    t: float
    rgb: NDArray[np.uint8]
    depth: Array
    intrinsics: CameraIntrinsics
    T_world_camera: Array


@dataclass(frozen=True)
class HandObservation:
    """What the cell reports of the receiver's hand at time ``t``.

    Attributes:
        t: time stamp of the observation [s] (may lag the cell's clock).
        keypoints_world: (21, 3) [m] in the MediaPipe order (0 wrist, 1-4 thumb, 5-8 index,
            9-12 middle, 13-16 ring, 17-20 pinky), NaN where not seen.
        valid: False when the hand is not tracked (then keypoints are NaN).
    """

    t: float
    keypoints_world: Array
    valid: bool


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


@dataclass(frozen=True)
class KinematicModel:
    """The robot's kinematics as a MuJoCo model of the arm and gripper alone.

    A real robot has the same kinematics, so planning and control may use this
    model for forward/inverse kinematics without seeing the simulated world.

    Attributes:
        model: compiled MuJoCo model of the robot alone (arm + gripper).
        T_world_model: pose of that model's world frame in the cell's world (4, 4);
            identity when the model was built at the robot's real mount.
        p_world_base: position of the robot base (shoulder axis foot) in the world (3,) [m].
        joint_names: the six arm joints, base to wrist.
        tcp_site: the site between the finger pads (the tool centre point).
        q_home: a comfortable home configuration (6,) [rad].
        q_min, q_max: joint limits (6,) [rad]; dq_max: velocity limits (6,) [rad/s].
        gripper_max_opening_m: widest opening between the pads [m].
    """

    model: mujoco.MjModel
    T_world_model: Array
    p_world_base: Array
    joint_names: tuple[str, ...]
    tcp_site: str
    q_home: Array
    q_min: Array
    q_max: Array
    dq_max: Array
    gripper_max_opening_m: float

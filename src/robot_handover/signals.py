"""The data that crosses the robot boundary: sensor readings and robot descriptions.

Plain frozen dataclasses with shapes and units in their docstrings, and nothing
else, so every layer may import them (perception reads camera frames and hand
observations, control reads joint states and wrenches) while only the episode
knows the :class:`robot_handover.robot.interface.RobotCell` that produces them.
All poses are in the world frame unless the name says otherwise; SI units.
"""

from __future__ import annotations

from dataclasses import dataclass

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

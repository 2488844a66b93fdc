"""What a tool-use cell offers beyond :class:`~robot_handover.robot.interface.RobotCell`
(layer 7): paper 004's executor (``episode.tool_use``) knows the cell only through these.

:class:`ToolUseRobot` is the robot: the :class:`RobotCell` interface plus a joint set-point
with its velocity (the executor's fifth-order segments feed their own velocity forward),
the measured tool centre point, the hand's pusher face on its collision model and the
rigid hold of a grasped tool. :class:`ToolUseScene` is what the task's world shows the
robot: the object, the goal, the presented candidates' poses and the robot's contacts
with named scene parts. The simulated :class:`~robot_handover.sim.tool_use.cell.ToolUseCell`
implements both (:class:`ToolUseWorld`); a real cell would back the scene with its
camera and safety system. All poses are in the world frame; SI units.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

from robot_handover.robot.interface import RobotCell

Array = NDArray[np.float64]


class ObjectSize(Protocol):
    """The pushed object's size: a cylinder of ``radius_m`` and ``height_m`` [m]."""

    @property
    def radius_m(self) -> float: ...

    @property
    def height_m(self) -> float: ...


@runtime_checkable
class ToolUseRobot(RobotCell, Protocol):
    """The robot of a tool-use cell. One :meth:`step` advances one control period."""

    def command_joint_setpoint(self, q_target: Array, dq_target: Array) -> None:
        """Joint position targets (6,) [rad] with the trajectory's velocity (6,) [rad/s] at
        them (fed forward to the servos) for the next control period."""

    def T_world_tcp(self) -> Array:
        """The gripper's tool centre point (4, 4) as the robot measures it."""

    def hand_face_offset_m(self, push_dir: Array, lateral_m: float, z_rel_range_m: tuple[float, float],
                           band_half_m: float) -> float:
        """The hand's pusher face along ``push_dir`` (3,) from the TCP on the robot's
        collision model [m], over the band where the object will be (``band_half_m`` either
        side of its line, ``lateral_m`` to the right of the TCP, ``z_rel_range_m`` [m]
        relative to the TCP)."""

    def weld_candidate(self, i: int) -> None:
        """Hold the grasped candidate ``i`` rigidly in the hand from now on (the force
        closure paper 004 assumes, §III-H)."""


@runtime_checkable
class ToolUseScene(Protocol):
    """What the task's world shows the robot beyond its camera (the simulation knows it as
    ground truth): the object's size (the task names the object), the goal and the object's
    pose for a run that skips perception (``perception="truth"``), trackers on the
    candidates, and the measurements of the outcome.

    Attributes:
        obj: the object's size.
        p_goal_xy: the goal on the table (2,) [m].
        object_path: the object's recorded positions on the table, each (2,) [m].
    """

    obj: ObjectSize
    p_goal_xy: Array
    object_path: list[Array]

    def p_world_object(self) -> Array:
        """The object's centre (3,) [m]."""

    def T_world_candidate(self, i: int) -> Array:
        """Pose (4, 4) of presented candidate ``i``'s frame, as a tracker on it reports it
        (the eq 10 calibration's observation of the held tool's centre point)."""

    def candidate_at(self, p_world: Array, tol_m: float = 0.03) -> int | None:
        """The tracker's identity of the presented candidate at ``p_world`` (3,) [m] (what
        the camera saw there), or None when none lies within ``tol_m`` [m]."""

    def object_moved_m(self) -> float:
        """Horizontal distance the object moved since the trial started [m]."""

    def object_goal_distance_m(self) -> float:
        """Horizontal distance of the object's centre from the goal [m]."""

    def robot_contacts(self, geom_prefix: str) -> int:
        """Active contacts between the robot (or what it holds) and scene parts named
        ``geom_prefix*``."""


@runtime_checkable
class ToolUseWorld(ToolUseRobot, ToolUseScene, Protocol):
    """A tool-use cell: its robot and its task's world (what the executor runs against)."""

"""Looking at the task before acting (paper 004 §III-C): the arm folds out of the camera's
view, one RGB-D frame is taken, the arm returns, and the frame becomes the task's view
(:func:`~robot_handover.planning.tool_use.scene_view.view_task_scene`).

The camera looks down on the table from above the robot; at its home posture the arm
hangs over the near part of the task area (the object and the goal of a bare-hand trial
lie under it). Folded over its base (:data:`Q_LOOK`: upper arm up, forearm folded back,
wrist turned up) and turned to the back of the table, it hides from the camera only the
table around the base and a wedge behind it, within about 33° either side of -x, where
no candidate is presented (the rearmost slots lie at ±132°, 48° from -x). The arm first
folds where it stands, then turns folded (everything within 0.3 m of the base axis,
inside the candidates' handles at 0.42 m); it comes back the same way. What the camera
still sees of the arm is removed by the self-filter.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from robot_handover.episode.tool_use import motion
from robot_handover.perception.self_filter import RobotSelfFilter
from robot_handover.planning.tool_use.scene_view import SceneViewConfig, TaskView, view_task_scene
from robot_handover.robot.tool_use import ToolUseWorld

Array = NDArray[np.float64]

#: The look posture (6,) [rad]: folded over the base, everything of the arm within 0.3 m
#: of the base axis and below 0.65 m, the gripper 0.13 m above the table at its lowest,
#: turned to the back (its shadow in the camera's view: -33° to +33° about -x).
Q_LOOK = np.array([0.7, -1.4, 2.8, 0.0, -1.5708, 0.0])


@dataclass(frozen=True)
class ObserveConfig:
    """Settings of :func:`observe_task`.

    Attributes:
        q_look: the look posture (6,) [rad].
        joint_speed_rad_s: mean joint speed of the moves to and from it [rad/s].
        min_move_s: shortest such move [s].
        settle_s: the arm rests this long before the frame [s].
        view: how the frame becomes the task's view.
    """

    q_look: tuple[float, ...] = tuple(Q_LOOK.tolist())
    joint_speed_rad_s: float = 1.2
    min_move_s: float = 0.5
    settle_s: float = 0.2
    view: SceneViewConfig = field(default_factory=SceneViewConfig)


def _move(cell: ToolUseWorld, q: Array, cfg: ObserveConfig) -> None:
    q0 = cell.joint_state().q_cmd
    t = max(cfg.min_move_s, float(np.max(np.abs(np.asarray(q) - q0))) / cfg.joint_speed_rad_s)
    motion.move_joints(cell, q, t)


def observe_task(cell: ToolUseWorld, cfg: ObserveConfig = ObserveConfig()) -> tuple[TaskView, float]:
    """Fold the arm out of view, take a frame, return to where the arm was; the task's view
    and the simulated seconds the look took (the moves and the rest)."""
    t0 = cell.time()
    q_back = cell.joint_state().q_cmd.copy()
    q_look = np.asarray(cfg.q_look, float)
    _move(cell, np.r_[q_back[0], q_look[1:]], cfg)  # fold where it stands
    _move(cell, q_look, cfg)  # turn folded
    motion.hold(cell, cfg.settle_s)
    frame = cell.camera_frame()
    q = cell.joint_state().q
    view = view_task_scene(frame, RobotSelfFilter(cell.kinematics(), cfg.view.self_filter_margin_m), q, cell.obj.height_m,
                           cell.obj.radius_m, cfg.view)
    _move(cell, np.r_[q_back[0], q_look[1:]], cfg)
    _move(cell, q_back, cfg)
    motion.hold(cell, cfg.settle_s)
    return view, cell.time() - t0

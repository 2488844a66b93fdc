"""Doing the task in the cell: the prior skill bare-handed, or the chosen tool grasped at
its handle and used with the same skill as the new end effector (paper 004 §II-D, §III-D, §III-H).

* ``Delta_min = 0``: the bare-hand skill (start offset, orientation, via-points, 5 cm
  intermediate points beyond 10 cm, fifth-order joint segments, brief stops).
* a tool chosen: top-down grasp at the handle's highest point with the hand's x along the
  stick axis (§III-C), the tool held rigidly (the paper assumes force closure, §III-H; a
  weld enforces it after the fingers close), the hand turned so the stick points along
  world +x (the forearm direction of the bare-hand skills), eq 10 estimated from ``n``
  noisy tool-centre-point / hand position pairs taken in the cell at that orientation,
  then the *same* skill path of the controlled point, mapped to hand positions by eq 10.
* no suitable tool (no candidate, all unsuitable, unreachable): nothing moves.

The executor knows the cell only as a :class:`~robot_handover.robot.tool_use.ToolUseWorld`
(the simulated one is :class:`robot_handover.sim.tool_use.cell.ToolUseCell`). Where the
object and the goal are comes from the robot's view of the task (:class:`TaskTargets`
from :func:`~robot_handover.episode.tool_use.observe.observe_task`), or from the scene's
truth when no targets are given (``perception="truth"``, the comparison run). The chosen
cloud is matched to the cell's tracker of that candidate by its grasp point
(``candidate_at``); the tracker then serves the eq 10 calibration's observations.

Observation noise of the eq 10 pairs (documented, :class:`ExecutorConfig`): the tool
centre point is the head's centroid seen by the RGB-D camera, 1.5 mm per axis per
observation; the hand position is forward kinematics of the joint encoders, 0.5 mm.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from robot_handover.episode.tool_use import motion
from robot_handover.episode.tool_use.kinematics import Q_SEEDS
from robot_handover.geometry.transforms import make_T, transform_points
from robot_handover.planning.tool_use.augmentation import ToolSegmentation
from robot_handover.planning.tool_use.reach import IKSolver
from robot_handover.planning.tool_use.selection import Selection, ToolNeed
from robot_handover.planning.tool_use.skills import (
    PUSH_DIRECTION,
    PusherGeometry,
    SkillConfig,
    SkillPath,
    hand_pusher,
    skill_path,
    tool_pusher,
)
from robot_handover.planning.tool_use.tool_transform import estimate_tool_hand_transform, hand_position_for, tool_position_for
from robot_handover.robot.tool_use import ToolUseWorld

Array = NDArray[np.float64]


@dataclass(frozen=True)
class ExecutorConfig:
    """Execution settings.

    Attributes:
        skill: via-point parameters of the prior skills (§III-D).
        speed_m_s: controlled-point speed that sets a segment's duration [m/s].
        min_segment_s: shortest fifth-order segment [s].
        joint_speed_rad_s: mean joint speed that bounds a transit segment's duration [rad/s].
        transit_step_m: spacing of via-points on transits above the table [m].
        table_clearance_m: lowest gripper point above the table in the bare-hand skills [m].
        grasp_depth_m: TCP below the handle's top when grasping [m] (pads on the post's top).
        tool_lift_m: the tool's body above the table during the task [m] (no drag).
        carry_clearance_m: the tool's lowest point above the table while carried [m].
        calib_n: eq 10 position pairs (paper: n >= 4 non-collinear).
        calib_margin_m: (3,) half extents the calibration box adds around the task path [m].
        calib_height_m: the tool's lowest point above the object's top during calibration [m].
        tcp_noise_m: std of the observed tool centre point, per axis [m].
        hand_noise_m: std of the observed hand position, per axis [m].
        success_tol_m: task success when the object ends this close to the goal (issue: 2 cm).
        face_correction_max_m: largest change the collision-model measurement may make to
            the silhouette's pusher face [m] (the two models differ by millimetres).
        max_ik_miss_m: a via-point whose best IK solution leaves the hand farther than this
            from it is not moved to [m]: the least-error posture of an unreachable target
            can lie anywhere (one swung a held rake through the object, which MuJoCo then
            threw 208 m). A calibration placement that far off is skipped (its pair is not
            needed: eq 10 fits the pairs the arm reached); a skill via-point ends the task
            with the arm stopped where it is.
        seed: seed of the calibration placements and the observation noise.
    """

    skill: SkillConfig = field(default_factory=SkillConfig)
    speed_m_s: float = 0.10
    min_segment_s: float = 0.35
    joint_speed_rad_s: float = 0.8
    transit_step_m: float = 0.15
    table_clearance_m: float = 0.03
    grasp_depth_m: float = 0.025
    tool_lift_m: float = 0.005
    carry_clearance_m: float = 0.17
    calib_n: int = 12
    calib_margin_m: tuple[float, float, float] = (0.04, 0.05, 0.0)
    calib_height_m: float = 0.02
    tcp_noise_m: float = 0.0015
    hand_noise_m: float = 0.0005
    success_tol_m: float = 0.02
    face_correction_max_m: float = 0.015
    max_ik_miss_m: float = 0.03
    seed: int = 0


@dataclass(frozen=True, eq=False)
class TaskTargets:
    """Where the robot takes the object and the goal to be.

    Attributes:
        p_world_object: the object's centre (3,) [m].
        p_goal_xy: the goal on the table (2,) [m].
    """

    p_world_object: Array
    p_goal_xy: Array


def truth_targets(cell: ToolUseWorld) -> TaskTargets:
    """The scene's own object and goal (a run without perception)."""
    return TaskTargets(np.asarray(cell.p_world_object(), float), np.asarray(cell.p_goal_xy, float))


@dataclass(frozen=True)
class ExecutionResult:
    """What happened in the cell.

    Attributes:
        outcome: "no_tool", "tool", or the selection's reason when nothing moved.
        message: one sentence.
        moved_robot: whether the arm moved at all.
        final_distance_m: object-goal distance at the end [m].
        success: ``final_distance_m <= success_tol_m``.
        object_moved_m: how far the object moved [m].
        ik_ok: every via-point had an IK solution within tolerance.
        tool_tip_error_m: eq 10's error: largest distance, over the task via-points, between
            the controlled point eq 10 predicts from the measured hand position and the true
            one (tool trials; NaN otherwise) [m].
        wall_contact_ticks: control ticks with the robot (or held tool) touching a channel wall.
        ik_failures: the via-points without an IK solution ("phase at [x, y, z] (err)").
        calib_residual_m: largest residual of the eq 10 fit over its pairs [m] (tool trials).
        object_path: (n, 2) recorded object positions [m].
        duration_s: simulated time [s].
    """

    outcome: str
    message: str
    moved_robot: bool
    final_distance_m: float
    success: bool
    object_moved_m: float
    ik_ok: bool
    tool_tip_error_m: float
    wall_contact_ticks: int
    object_path: Array
    duration_s: float
    ik_failures: tuple[str, ...] = ()
    calib_residual_m: float = float("nan")


class _Unreachable(Exception):
    """A via-point the arm cannot come within ``max_ik_miss_m`` of (its phase and error)."""


class _Mover:
    """Via-point motion of the hand at a fixed orientation (IK per via-point, quintic joints)."""

    def __init__(self, cell: ToolUseWorld, ik: IKSolver, cfg: ExecutorConfig):
        self.cell, self.ik, self.cfg = cell, ik, cfg
        self.ik_ok = True
        self.wall_ticks = 0
        self.phase = ""
        self.failures: list[str] = []
        self.calib_residual_m = float("nan")

    def solve(self, p: Array, R: Array, seeds: list[Array]) -> Array:
        """Joints (6,) [rad] for the hand at ``p``, ``R``; raises :class:`_Unreachable` when the
        best solution misses by more than ``max_ik_miss_m``."""
        res = self.ik.solve(make_T(R, p), seeds)
        if not res.ok:
            self.ik_ok = False
            self.failures.append(f"{self.phase} at {np.round(p, 3).tolist()} (err {res.pos_err_m * 1000:.0f} mm)")
            if res.pos_err_m > self.cfg.max_ik_miss_m:
                raise _Unreachable(f"{self.phase} at {np.round(p, 3).tolist()} is {res.pos_err_m * 1000:.0f} mm out of reach")
        return res.q

    def to(self, p: Array, R: Array, speed: float | None = None, pause_s: float = 0.0, extra_seeds: tuple = (),
           seeds_first: bool = False) -> None:
        q0 = self.cell.joint_state().q_cmd
        seeds = [*extra_seeds, q0] if seeds_first else [q0, *extra_seeds]
        q1 = self.solve(np.asarray(p, float), R, seeds)
        dist = float(np.linalg.norm(self.ik.fk(q1)[:3, 3] - self.ik.fk(q0)[:3, 3]))
        t = max(self.cfg.min_segment_s, dist / (speed or self.cfg.speed_m_s),
                float(np.max(np.abs(q1 - q0))) / self.cfg.joint_speed_rad_s)
        self.wall_ticks += motion.move_joints(self.cell, q1, t, contact_watch="wall")
        if pause_s > 0:
            motion.hold(self.cell, pause_s)

    def transit(self, p: Array, R: Array, extra_seeds: tuple = ()) -> None:
        """Straight-line transit in steps of ``transit_step_m`` (keeps the height)."""
        p0 = self.ik.fk(self.cell.joint_state().q_cmd)[:3, 3]
        k = max(int(np.ceil(np.linalg.norm(np.asarray(p) - p0) / self.cfg.transit_step_m)), 1)
        for i in range(1, k + 1):
            self.to(p0 + (np.asarray(p) - p0) * i / k, R, speed=0.3, extra_seeds=extra_seeds)


def _result(cell: ToolUseWorld, outcome: str, message: str, moved: bool, mover: _Mover | None, tip_err: float, cfg: ExecutorConfig) -> ExecutionResult:
    motion.hold(cell, 0.3)
    dist = cell.object_goal_distance_m()
    return ExecutionResult(
        outcome, message, moved, dist, bool(dist <= cfg.success_tol_m), cell.object_moved_m(),
        mover.ik_ok if mover else True, tip_err, mover.wall_ticks if mover else 0, np.array(cell.object_path), cell.time(),
        tuple(mover.failures) if mover else (), mover.calib_residual_m if mover else float("nan"),
    )


def run_skill_path(mover: _Mover, points: Array, kinds: tuple[str, ...], R: Array, cfg: ExecutorConfig, map_fn=None, tip_fn=None) -> float:
    """Move the controlled point through a skill path; returns the largest tip error at task points."""
    hand = points if map_fn is None else map_fn(points)
    err = 0.0
    for p, p_ctrl, kind in zip(hand, points, kinds):
        mover.phase = f"skill {kind}"
        if kind == "approach":
            mover.transit(p, R)
            mover.to(p, R, pause_s=cfg.skill.pause_s)
        else:
            mover.to(p, R, pause_s=cfg.skill.pause_s)
        if tip_fn is not None and kind in ("start", "task"):
            err = max(err, float(tip_fn(p_ctrl)))
    return err


def _stopped(cell: ToolUseWorld, mover: _Mover, why: _Unreachable, cfg: ExecutorConfig) -> ExecutionResult:
    """The task ended at an unreachable via-point: the arm stopped where it was."""
    return _result(cell, "unreachable_via_point", f"stopped: {why}", True, mover, float("nan"), cfg)


def execute_no_tool(cell: ToolUseWorld, skill: str, ik: IKSolver, cfg: ExecutorConfig = ExecutorConfig(),
                    targets: TaskTargets | None = None) -> ExecutionResult:
    """The bare-hand prior skill from the object's observed position to the goal; a via-point
    out of reach stops the arm (``unreachable_via_point``)."""
    mover = _Mover(cell, ik, cfg)
    try:
        return _no_tool(cell, skill, mover, cfg, targets)
    except _Unreachable as why:
        return _stopped(cell, mover, why, cfg)


def _no_tool(cell: ToolUseWorld, skill: str, mover: _Mover, cfg: ExecutorConfig, targets: TaskTargets | None) -> ExecutionResult:
    targets = targets or truth_targets(cell)
    r = cell.obj.radius_m
    # The rolled fist (channel) hangs lowest; it keeps the smaller clearance so that its
    # fingers still meet the object's upper half (object 8 cm high).
    geo: PusherGeometry = hand_pusher(skill, r, 0.01 if skill == "channel" else cfg.table_clearance_m)
    o, g = targets.p_world_object, np.r_[targets.p_goal_xy, 0.0]
    motion.gripper(cell, 0.0 if skill == "push_forward" else 1.0, 0.6)
    # At the ready pose above the object, the face is measured on the robot's own collision
    # model (the silhouette's face is of the visual meshes, a few mm off).
    n = np.array(PUSH_DIRECTION[skill])
    pre = skill_path(skill, o, g, r, geo.face_offset_m, geo.height_m, cfg.skill, geo.lateral_m)
    p_ready = pre.points[0]  # the approach via-point
    mover.to(p_ready, geo.R_world_hand, speed=0.3, extra_seeds=tuple(Q_SEEDS), seeds_first=True)
    motion.hold(cell, 0.2)
    z_rel = (0.002 - geo.height_m, cell.obj.height_m - 0.002 - geo.height_m)
    face = cell.hand_face_offset_m(n, geo.lateral_m, z_rel, r)
    # The measurement corrects the silhouette by millimetres; a ray that met another link
    # first (the wrist beside the band, the forearm behind it) would shift the whole
    # path, so the correction is bounded.
    face = float(np.clip(face, geo.face_offset_m - cfg.face_correction_max_m, geo.face_offset_m + cfg.face_correction_max_m))
    path = skill_path(skill, o, g, r, face, geo.height_m, cfg.skill, geo.lateral_m)
    run_skill_path(mover, path.points, path.kinds, geo.R_world_hand, cfg)
    return _result(cell, "no_tool", f"{skill} bare-handed", True, mover, float("nan"), cfg)


@dataclass(frozen=True, eq=False)
class _HeldTool:
    """The chosen candidate and its controlled point.

    Attributes:
        index: the candidate's index in the cell.
        p_cand_ctrl: the controlled point (3,) [m] in the candidate's frame.
    """

    index: int
    p_cand_ctrl: Array

    def p_world_ctrl(self, cell: ToolUseWorld) -> Array:
        """Where the controlled point truly is now (3,) [m, world]."""
        return transform_points(cell.T_world_candidate(self.index), self.p_cand_ctrl[None])[0]


@dataclass(frozen=True, eq=False)
class _Grasp:
    """The grasp at the handle.

    Attributes:
        ax: unit stick axis (3,) in the table plane.
        p_grasp: TCP position at the grasp (3,) [m].
        body_low: the tool body's underside height, about the table's [m].
        z_carry: TCP height while the tool is carried [m].
    """

    ax: Array
    p_grasp: Array
    body_low: float
    z_carry: float


def _grasp_at_handle(cell: ToolUseWorld, mover: _Mover, seg: ToolSegmentation, i: int, cfg: ExecutorConfig) -> _Grasp:
    """Grasp the candidate ``i`` at its handle, hand x along the stick axis, top-down
    (§III-C), weld it to the hand and lift it to the carry height."""
    ax = seg.axis_world / np.linalg.norm(seg.axis_world)
    R_grasp = np.column_stack([ax, np.cross([0.0, 0.0, -1.0], ax), [0.0, 0.0, -1.0]])
    p_grasp = seg.p_world_grasp - [0.0, 0.0, cfg.grasp_depth_m]
    motion.gripper(cell, 0.0, 0.5)
    mover.phase = "grasp"
    mover.transit(p_grasp + [0, 0, 0.12], R_grasp)
    mover.to(p_grasp, R_grasp, speed=0.05, pause_s=0.2)
    motion.gripper(cell, 1.0, 0.8)
    cell.weld_candidate(i)
    body_low = float(seg.p_world_axis_origin[2]) - 0.015  # the body's underside, ~ the table
    z_carry = p_grasp[2] - body_low + cfg.carry_clearance_m
    mover.to([p_grasp[0], p_grasp[1], z_carry], R_grasp, speed=0.1)
    return _Grasp(ax, p_grasp, body_low, z_carry)


def _turn_stick_to_x(mover: _Mover, grasp: _Grasp) -> Array:
    """Turn the held stick to world +x, the forearm direction of the prior skill, at the
    carry height; returns that hand orientation (3, 3)."""
    R_task = np.column_stack([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]) @ np.diag([1.0, -1.0, -1.0])
    mover.phase = "turn"
    mover.to([grasp.p_grasp[0], grasp.p_grasp[1], grasp.z_carry], R_task)
    return R_task


def _tool_skill_path(
    cell: ToolUseWorld, skill: str, seg: ToolSegmentation, grasp: _Grasp, cfg: ExecutorConfig,
    targets: TaskTargets | None,
) -> tuple[SkillPath, Array, float]:
    """The skill path of the controlled point (from the object's observed position), the
    nominal hand-to-controlled-point offset (3,) [m] from the cloud (for placing the
    calibration only) and the lowest calibration height of the controlled point [m].
    Without ``targets`` the scene's object is read here, with the tool in the hand."""
    targets = targets or truth_targets(cell)
    uv_ctrl = seg.uv_head.mean(axis=0)
    h_ctrl = float(seg.p_world_head[2]) + cfg.tool_lift_m
    geo = tool_pusher(skill, seg.uv_body, uv_ctrl, cell.obj.radius_m, h_ctrl)
    o, g = targets.p_world_object, np.r_[targets.p_goal_xy, 0.0]
    path = skill_path(skill, o, g, cell.obj.radius_m, geo.face_offset_m, geo.height_m, cfg.skill)
    p_grasp = grasp.p_grasp
    d_nom = np.array([uv_ctrl[0] - float((seg.p_world_grasp[:2] - seg.p_world_axis_origin[:2]) @ grasp.ax[:2]), uv_ctrl[1],
                      h_ctrl - p_grasp[2] - cfg.tool_lift_m])
    z_lo = cell.obj.height_m + cfg.calib_height_m + (h_ctrl - grasp.body_low)
    return path, d_nom, z_lo


def _calibrate_eq10(
    cell: ToolUseWorld, mover: _Mover, rng: np.random.Generator, held: _HeldTool, path_points: Array, d_nom: Array,
    z_lo: float, R_task: Array, cfg: ExecutorConfig,
) -> Array:
    """Eq 10 from ``calib_n`` noisy position pairs taken in the cell, over the task path's box
    (``path_points`` (n, 3) [m]), above the object; returns the fitted map and stores the
    fit's largest residual in the mover."""
    lo = path_points.min(axis=0) - np.asarray(cfg.calib_margin_m)
    hi = path_points.max(axis=0) + np.asarray(cfg.calib_margin_m)
    X_tcp, X_h = [], []
    for k in range(cfg.calib_n):
        c = np.array([rng.uniform(lo[0], hi[0]), rng.uniform(lo[1], hi[1]), z_lo + (k % 3) * 0.05 + rng.uniform(0, 0.02)])
        mover.phase = f"calibration {k}"
        try:
            mover.transit(c - d_nom, R_task)
        except _Unreachable:
            continue
        motion.hold(cell, 0.15)
        p_h = cell.T_world_tcp()[:3, 3] + rng.normal(0.0, cfg.hand_noise_m, 3)
        p_t = held.p_world_ctrl(cell) + rng.normal(0.0, cfg.tcp_noise_m, 3)
        X_h.append(p_h)
        X_tcp.append(p_t)
    if len(X_h) < 4:  # eq 10 needs n >= 4 non-collinear pairs (paper)
        raise _Unreachable(f"only {len(X_h)} of {cfg.calib_n} calibration placements reachable")
    T_th = estimate_tool_hand_transform(np.array(X_tcp), np.array(X_h))
    mover.calib_residual_m = float(np.max(np.linalg.norm(hand_position_for(T_th, np.array(X_tcp)) - np.array(X_h), axis=1)))
    return T_th


def execute_with_tool(
    cell: ToolUseWorld, skill: str, selection: Selection, ik: IKSolver, cfg: ExecutorConfig = ExecutorConfig(),
    targets: TaskTargets | None = None,
) -> ExecutionResult:
    """Grasp the chosen candidate at its handle, estimate eq 10 in the cell, do the skill with it."""
    if selection.chosen is None or selection.segmentation is None:
        raise ValueError(f"execute_with_tool needs a chosen tool, got reason {selection.reason!r}")
    rng = np.random.default_rng(cfg.seed)
    seg = selection.segmentation
    i = cell.candidate_at(seg.p_world_grasp)
    if i is None:
        motion.hold(cell, 0.5)
        return _result(cell, "no_tracked_tool", f"not attempted: no tracked candidate at the grasp point "
                       f"{np.round(seg.p_world_grasp, 3).tolist()} of {selection.chosen_name}", False, None, float("nan"), cfg)
    mover = _Mover(cell, ik, cfg)
    try:
        return _with_tool(cell, skill, selection, i, mover, rng, cfg, targets)
    except _Unreachable as why:
        return _stopped(cell, mover, why, cfg)


def _with_tool(cell: ToolUseWorld, skill: str, selection: Selection, i: int, mover: _Mover, rng: np.random.Generator,
               cfg: ExecutorConfig, targets: TaskTargets | None) -> ExecutionResult:
    seg = selection.segmentation
    # The controlled point (head centroid, §III-C) is a point of the tool as the cloud saw
    # it: fixed in the tool's frame at the pose it was observed in. (Taken after the grasp,
    # it would move with whatever the closing fingers turned the tool by: 3 degrees about
    # the handle put a stick's tip point 2 cm off its axis, and the tip beside the object.)
    held = _HeldTool(i, transform_points(np.linalg.inv(cell.T_world_candidate(i)), seg.p_world_head[None])[0])
    grasp = _grasp_at_handle(cell, mover, seg, i, cfg)
    R_task = _turn_stick_to_x(mover, grasp)
    path, d_nom, z_lo = _tool_skill_path(cell, skill, seg, grasp, cfg, targets)
    T_th = _calibrate_eq10(cell, mover, rng, held, path.points, d_nom, z_lo, R_task, cfg)

    def tip(p_target: Array) -> float:
        # Eq 10's error: where T_th says the tool point is, given the measured hand, against
        # where it truly is (arm tracking error excluded; that is in the task result).
        p_true = held.p_world_ctrl(cell)
        return float(np.linalg.norm(tool_position_for(T_th, cell.T_world_tcp()[:3, 3]) - p_true))

    err = run_skill_path(mover, path.points, path.kinds, R_task, cfg, map_fn=lambda P: hand_position_for(T_th, P), tip_fn=tip)
    return _result(cell, "tool", f"{skill} with {selection.chosen_name}", True, mover, err, cfg)


def execute(
    cell: ToolUseWorld, need: ToolNeed, selection: Selection | None, ik: IKSolver, cfg: ExecutorConfig = ExecutorConfig(),
    targets: TaskTargets | None = None,
) -> ExecutionResult:
    """Do the task: bare-handed when no tool is needed, with the chosen tool, or not at all.
    ``targets`` None takes the object and the goal from the scene's truth."""
    if not need.needed:
        return execute_no_tool(cell, need.skill, ik, cfg, targets)
    if selection is not None and selection.reason == "tool_chosen":
        return execute_with_tool(cell, need.skill, selection, ik, cfg, targets)
    reason = selection.reason if selection is not None else "no_selection"
    msg = selection.message if selection is not None else "a tool is needed but no selection was made"
    motion.hold(cell, 0.5)
    return _result(cell, reason, f"not attempted: {msg}", False, None, float("nan"), cfg)

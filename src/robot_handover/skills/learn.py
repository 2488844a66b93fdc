"""Learning a task skill from tool-use demonstrations (paper 000 §II-C, TRI-STAR [37]) (layer 4).

Steps, with the details the paper leaves open chosen here:

1. **Effective part.** The effective motion of a demonstration runs from its first to
   its last tool-manipulandum contact; before it is the approach ("hovering") and after
   it the withdrawal. Demonstrations without any contact are left out (counted in
   ``stats``); when they are half of the set or more, learning fails with an error.
2. **Task type.** A demonstration is *pose-change* when the manipulandum moved by more
   than ``pose_change_m`` (3 cm, as in the TRI-STAR implementation) or turned by more
   than ``pose_change_rad`` (0.5 rad; added here so that driving a screw, which turns it
   without moving it, counts as changing its pose). The task is pose-change when at
   least half of the demonstrations are. The goal frame is the one in which the
   start-of-use orientations agree best (median angle to the fitted contact-pose class,
   computed in both frames); within ``frame_tie_rad``, or when the manipulandum's
   orientation hardly varied beyond the class symmetry (``manip_variation_min_rad``),
   the data cannot decide and the task registry's default does. Pose-change + world = *general*, pose-change + manipulandum = *specific*.
3. **Contact area.** Points of the source tool's sampled cloud within ``contact_radius_m``
   of a recorded contact (tool frame) in at least ``contact_min_fraction`` of the
   demonstrations.
4. **Contact-pose class.** The start-of-use poses (goal frame) are compared with the
   first demonstration's: rotations larger than ``symmetry_min_rad`` reveal the class
   axis (principal direction of their rotation axes). The twist angles about it either
   cover the circle without a gap wider than ``continuous_max_gap_rad`` (a *continuous*
   class, full when the covered arc exceeds 240 deg) or form clusters (a *discrete* class,
   one angle per cluster). The axis passes through the goal frame's origin (the
   manipulandum's origin, on its axis for all five manipulanda). The start pose is the
   chordal mean of the demonstrations' start poses after each is rotated back onto the
   reference by its own allowed angle.
5. **Trajectory.** The demonstration whose start pose is closest to the learned one is
   cut into key-point segments: a new key point starts when the step screw (body frame)
   stops being similar (``screw_similarity`` < ``segment_similarity``) to the segment's
   first step, or the segment's angle reaches ``segment_max_rad``. The key points are
   chosen on a low-passed copy of the poses (zero-phase Butterworth, ``smooth_cutoff_hz``
   below the demonstrator's 3-6 Hz tremor), the screws between them are taken from the
   recorded poses, so the chained segments still end exactly where the demonstration
   did. Then, within each phase, consecutive segments whose screw axes are similar (same
   threshold, for the segments and for their merge) and whose merged angle stays within
   ``segment_max_rad`` are merged, and segments that move less than ``min_step_m`` and
   ``min_step_rad`` join their neighbour: TRI-STAR groups a trajectory by similar screw
   axes, and a wobble is no new motion. Segments are grouped by similar screw axes (same
   threshold, against each group's first segment).

The tool clouds are sampled in :mod:`robot_handover.skills.clouds`, step 4 is
:mod:`robot_handover.skills.contact_pose`, the cutting and merging of step 5
:mod:`robot_handover.skills.trajectory`.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree

from robot_handover.geometry.screw import apply_screw, swing_twist_angle
from robot_handover.geometry.transforms import R_from_axis_angle, T_inv, make_T, rotation_angle
# The clouds (step 3's input), the contact-pose class (step 4) and the screw segments
# (step 5) have their own modules; their public names are also importable from here.
from robot_handover.skills.clouds import MIN_TOOL_POINTS, functional_cloud, tool_cloud
from robot_handover.skills.contact_pose import fit_contact_pose_class
from robot_handover.skills.tasks import TaskSpec, get_task
from robot_handover.skills.trajectory import (
    merge_segments,
    motion_axis,  # noqa: F401 (importable from here, as before)
    segment_trajectory,
    smooth_poses,
    trajectory_segments,
)
from robot_handover.skills.types import (
    OTHER,
    POSE_CHANGE_GENERAL,
    POSE_CHANGE_SPECIFIC,
    SYMMETRY_CONTINUOUS,
    ContactArea,
    ContactPoseClass,
    Demonstration,
    TaskSkill,
    TaskType,
    TrajectorySegment,
)
from robot_handover.tools.model import ToolModel

Array = NDArray[np.float64]


@dataclass(frozen=True)
class LearnConfig:
    """Parameters of learning (see the module docstring for where each is used).

    Attributes:
        n_cloud_points: points sampled on the source tool's surface.
        n_functional_points: points sampled on the functional part(s) alone, stored with the
            skill for the local alignment (see :func:`functional_cloud`).
        cloud_seed: seed of that sampling.
        pose_change_m: manipulandum displacement that makes a pose change [m] (TRI-STAR: 3 cm).
        pose_change_rad: manipulandum rotation that makes a pose change [rad].
        frame_tie_rad: start-orientation spread difference below which the registry's
            default goal frame is used [rad].
        manip_variation_min_rad: below this median variation of the manipulandum's
            orientation (beyond the class symmetry) the frames are a tie [rad].
        contact_radius_m: cloud points this close to a recorded contact are in contact [m].
        contact_min_fraction: fraction of demonstrations a point must be in contact in.
        symmetry_min_rad: relative start rotation above which it reveals a symmetry [rad].
        continuous_max_gap_rad: largest gap between twist angles of a continuous class [rad].
        cluster_tol_rad: twist angles closer than this belong to one discrete angle [rad].
        segment_similarity: screw similarity that keeps steps in one segment / one group.
        segment_max_rad: the largest angle of one segment [rad] (keeps log unique).
        min_step_m: steps moving less than this [m] ...
        min_step_rad: ... and less than this [rad] join the current segment.
        step_window: samples over which a step screw is measured (5 at 50 Hz = 0.1 s).
        smooth_cutoff_hz: cut-off of the low-pass filter on which the key points are chosen
            [Hz] (below the demonstrator's 3-6 Hz tremor, above the tasks' 0.5-2 Hz motions);
            0 disables it.
        smooth_order: order of that Butterworth filter (applied forward and backward).
        translation_rot_ratio: see :func:`robot_handover.skills.trajectory.motion_axis`.
    """

    n_cloud_points: int = 2000
    n_functional_points: int = 1000
    cloud_seed: int = 0
    pose_change_m: float = 0.03
    pose_change_rad: float = 0.5
    frame_tie_rad: float = float(np.deg2rad(2.0))
    manip_variation_min_rad: float = float(np.deg2rad(10.0))
    contact_radius_m: float = 0.006
    contact_min_fraction: float = 0.3
    symmetry_min_rad: float = float(np.deg2rad(15.0))
    continuous_max_gap_rad: float = float(np.deg2rad(120.0))
    cluster_tol_rad: float = float(np.deg2rad(30.0))
    segment_similarity: float = 0.8
    segment_max_rad: float = float(np.pi / 2)
    min_step_m: float = 0.002
    min_step_rad: float = float(np.deg2rad(1.0))
    step_window: int = 5
    smooth_cutoff_hz: float = 2.0
    translation_rot_ratio: float = 0.2
    smooth_order: int = 2



def _manip_variation(demos: list[Demonstration], cls_world: ContactPoseClass) -> float:
    """Median angle [rad] by which the manipulandum's start orientation varied across the
    demonstrations (relative to the first), not counting turns about the world-frame class
    axis when that class is continuous (such turns are absorbed by the symmetry)."""
    R0 = demos[0].T_world_manip[0, :3, :3]
    out = []
    for d in demos:
        rel = d.T_world_manip[0, :3, :3] @ R0.T
        if cls_world.kind == SYMMETRY_CONTINUOUS:
            phi = swing_twist_angle(rel, cls_world.axis_goal)
            rel = R_from_axis_angle(cls_world.axis_goal, -phi) @ rel
        out.append(rotation_angle(rel))
    return float(np.median(out))


def _goal_frames(demo: Demonstration, i0: int) -> tuple[Array, Array]:
    """(T_world_goal for a world-defined goal, T_world_goal for a manipulandum-defined goal)."""
    T_wm0 = demo.T_world_manip[0]
    return make_T(np.eye(3), T_wm0[:3, 3]), T_wm0


def _checked_task(demos: list[Demonstration], tool: ToolModel) -> tuple[str, TaskSpec, list[int]]:
    """The demonstrations' task, its registry entry and the indices of the demonstrations
    without tool-manipulandum contact.

    Raises:
        ValueError: no demonstrations, mixed tasks or tools, or contacts in fewer than half.
        KeyError: the task is not registered.
    """
    if not demos:
        raise ValueError("no demonstrations given; need at least one")
    task = demos[0].task
    spec = get_task(task)
    if any(d.task != task for d in demos):
        raise ValueError(f"demonstrations mix tasks {sorted({d.task for d in demos})}; learn one task at a time")
    if any(d.tool_name != tool.name for d in demos):
        raise ValueError(f"demonstrations used tools {sorted({d.tool_name for d in demos})}, not {tool.name!r}")
    no_contact = [i for i, d in enumerate(demos) if not d.has_contact]
    if 2 * len(no_contact) > len(demos) or len(no_contact) == len(demos):
        raise ValueError(
            f"{len(no_contact)} of {len(demos)} demonstrations of {task!r} have no tool-manipulandum contact "
            f"(indices {no_contact}); the contact area and the start of use need contacts in at least half"
        )
    return task, spec, no_contact


@dataclass(frozen=True, eq=False)
class _GoalFrameFit:
    """Steps 1-2 of learning: the task type and the contact-pose class in the chosen goal frame.

    Attributes:
        task_type: category, goal frame and the evidence for them.
        pose_change: whether at least half of the demonstrations changed the manipulandum's pose.
        cls: the contact-pose class fitted in the goal frame.
        err: each demonstration's start-orientation angle to ``cls`` (n,) [rad].
        disp_world: each demonstration's manipulandum displacement (n of (3,)) [m, world].
    """

    task_type: TaskType
    pose_change: bool
    cls: ContactPoseClass
    err: Array
    disp_world: list[Array]


def _start_poses(
    demos: list[Demonstration], i0s: Array, cfg: LearnConfig
) -> tuple[list[bool], list[Array], dict[str, list[Array]]]:
    """Per demonstration: whether it changed the manipulandum's pose (``pose_change_m`` /
    ``pose_change_rad``), the manipulandum's displacement (3,) [m, world], and the tool's
    start-of-use pose (4, 4) in each candidate goal frame ("world", "manipulandum")."""
    moved, disp_world = [], []
    starts: dict[str, list[Array]] = {"world": [], "manipulandum": []}
    for d, i0 in zip(demos, i0s):
        T0, T1 = d.T_world_manip[0], d.T_world_manip[-1]
        dpos = T1[:3, 3] - T0[:3, 3]
        drot = rotation_angle(T0[:3, :3].T @ T1[:3, :3])
        moved.append(np.linalg.norm(dpos) > cfg.pose_change_m or drot > cfg.pose_change_rad)
        disp_world.append(dpos)
        Tw, Tm = _goal_frames(d, i0)
        starts["world"].append(T_inv(Tw) @ d.T_world_tool[i0])
        starts["manipulandum"].append(T_inv(Tm) @ d.T_world_tool[i0])
    return moved, disp_world, starts


def _goal_frame(
    demos: list[Demonstration],
    fits: dict[str, tuple[ContactPoseClass, Array]],
    spread: dict[str, float],
    default_frame: str,
    cfg: LearnConfig,
) -> str:
    """The frame whose start orientations agree best (least median ``spread`` [rad]), or
    ``default_frame`` when the data cannot decide."""
    manip_var = _manip_variation(demos, fits["world"][0])
    if manip_var < cfg.manip_variation_min_rad or abs(spread["world"] - spread["manipulandum"]) < cfg.frame_tie_rad:
        # The manipulandum's orientation did not vary beyond the class symmetry (a pot only
        # turned about its own axis): the data cannot tell the frames apart.
        return default_frame
    return min(spread, key=spread.get)


def _fit_goal_frame(demos: list[Demonstration], i0s: Array, default_frame: str, cfg: LearnConfig) -> _GoalFrameFit:
    """Steps 1-2: pose change, start poses in both candidate goal frames, the frame and its class."""
    moved, disp_world, starts = _start_poses(demos, i0s, cfg)
    frac_moved = float(np.mean(moved))
    fits = {f: fit_contact_pose_class(np.stack(starts[f]), cfg) for f in starts}
    spread = {f: float(np.median(fits[f][1])) for f in fits}
    frame = _goal_frame(demos, fits, spread, default_frame, cfg)
    pose_change = frac_moved >= 0.5
    category = (POSE_CHANGE_GENERAL if frame == "world" else POSE_CHANGE_SPECIFIC) if pose_change else OTHER
    task_type = TaskType(category, frame, frac_moved, spread["world"], spread["manipulandum"])
    cls, err = fits[frame]
    return _GoalFrameFit(task_type, pose_change, cls, err, disp_world)


def _contact_area(demos: list[Demonstration], i0s: Array, i1s: Array, points: Array, cfg: LearnConfig) -> ContactArea:
    """Step 3: the points of the tool cloud ``points`` (N, 3) [m, tool frame] in contact
    during the effective part (samples ``i0s`` to ``i1s``) of enough demonstrations."""
    counts = np.zeros(len(points), dtype=int)
    for d, i0, i1 in zip(demos, i0s, i1s):
        sel = (d.contact_frame >= i0) & (d.contact_frame <= i1)
        dist, _ = cKDTree(d.p_tool_contact[sel]).query(points, distance_upper_bound=cfg.contact_radius_m)
        counts += np.isfinite(dist)
    idx = np.flatnonzero(counts >= max(1, int(np.ceil(cfg.contact_min_fraction * len(demos)))))
    if len(idx) == 0:
        idx = np.flatnonzero(counts > 0)
    if len(idx) == 0:
        # Contacts exist but none within the radius of the sampled surface: use the nearest points.
        allp = np.vstack([d.p_tool_contact for d in demos])
        idx = np.unique(cKDTree(points).query(allp)[1])
    return ContactArea(indices=idx.astype(np.int64), points_tool=points[idx])


def _skill_trajectory(
    demos: list[Demonstration], i0s: Array, i1s: Array, err: Array, frame: str, cfg: LearnConfig
) -> tuple[int, Array, list[TrajectorySegment]]:
    """Step 5: the index of the demonstration closest to the learned start pose (least
    ``err`` (n,) [rad]), its tool poses in the goal ``frame`` (K, 4, 4), and its segments."""
    j = int(np.argmin(err))
    d = demos[j]
    T_goal = T_inv(_goal_frames(d, int(i0s[j]))[0 if frame == "world" else 1])
    T_gt = np.einsum("ij,njk->nik", T_goal, d.T_world_tool)
    return j, T_gt, trajectory_segments(T_gt, d.t_s, int(i0s[j]), int(i1s[j]), cfg)


def _goal_direction(demos: list[Demonstration], fit: _GoalFrameFit) -> Array:
    """Unit mean manipulandum displacement (3,) in the goal frame's orientation (zeros when
    the task changes no pose or the mean is zero)."""
    disp = np.mean(fit.disp_world, axis=0)
    if fit.task_type.goal_frame == "manipulandum":
        disp = np.mean([dd.T_world_manip[0, :3, :3].T @ v for dd, v in zip(demos, fit.disp_world)], axis=0)
    return disp / np.linalg.norm(disp) if fit.pose_change and np.linalg.norm(disp) > 1e-9 else np.zeros(3)


def learn_skill(
    demos: list[Demonstration], tool: ToolModel, cfg: LearnConfig | None = None
) -> TaskSkill:
    """Learn the :class:`TaskSkill` of the demonstrations' task with the source ``tool``.

    Raises:
        ValueError: no demonstrations, mixed tasks or tools, a demonstration with no
            tool-manipulandum contact, or a tool mesh too small to sample.
        KeyError: the demonstrations' task is not registered.
    """
    cfg = cfg or LearnConfig()
    t_start = time.perf_counter()
    task, spec, no_contact = _checked_task(demos, tool)
    # A few demonstrations that missed the manipulandum are left out (and counted in the stats).
    demos = [d for d in demos if d.has_contact]
    points, part_idx = tool_cloud(tool, cfg.n_cloud_points, cfg.cloud_seed)
    # 1. effective part: from the first to the last contact.
    i0s = np.array([int(d.contact_frame.min()) for d in demos])
    i1s = np.array([int(d.contact_frame.max()) for d in demos])
    fit = _fit_goal_frame(demos, i0s, spec.default_goal_frame, cfg)  # 2. (and 4.)
    area = _contact_area(demos, i0s, i1s, points, cfg)  # 3.
    j, T_gt, segments = _skill_trajectory(demos, i0s, i1s, fit.err, fit.task_type.goal_frame, cfg)  # 5.
    goal_dir = _goal_direction(demos, fit)
    stats = {
        "start_orientation_error_median_rad": float(np.median(fit.err)),
        "start_orientation_error_max_rad": float(np.max(fit.err)),
        "trajectory_demo_index": float(j),
        "demos_without_contact": float(len(no_contact)),
        "learn_time_s": time.perf_counter() - t_start,
    }
    return TaskSkill(
        task=task,
        task_type=fit.task_type,
        source_tool=tool.name,
        source_points_tool=points,
        source_part_index=part_idx.astype(np.int64),
        source_part_names=tuple(p.name for p in tool.parts),
        source_part_roles=tuple(p.role for p in tool.parts),
        contact_area=area,
        contact_pose_class=fit.cls,
        trajectory=tuple(segments),
        T_goal_tool_hover=T_gt[0],
        goal_direction_world=goal_dir,
        n_demos=len(demos),
        stats=stats,
        functional_points_tool=functional_cloud(tool, cfg.n_functional_points, cfg.cloud_seed),
    )


def start_orientation_errors(skill: TaskSkill, demos: list[Demonstration]) -> Array:
    """Angle [rad] (n,) between the learned start orientation and each demonstration's,
    modulo the contact-pose symmetry, in the skill's goal frame (demonstrations without
    contact are skipped, as in learning)."""
    out = []
    for d in demos:
        if not d.has_contact:
            continue
        i0 = int(d.contact_frame.min())
        Tw, Tm = _goal_frames(d, i0)
        T_goal = Tw if skill.task_type.goal_frame == "world" else Tm
        R = (T_inv(T_goal) @ d.T_world_tool[i0])[:3, :3]
        out.append(skill.contact_pose_class.angle_to(R))
    return np.asarray(out)


def keypoint_poses(skill: TaskSkill) -> Array:
    """The trajectory's key poses in the goal frame (S+1, 4, 4), replayed from the hover pose
    through every segment (``T_k+1 = T_k exp([S] theta)``)."""
    T = [skill.T_goal_tool_hover]
    for s in skill.trajectory:
        T.append(apply_screw(T[-1], s.S, s.theta))
    return np.stack(T)


__all__ = [
    "LearnConfig",
    "MIN_TOOL_POINTS",
    "fit_contact_pose_class",
    "functional_cloud",
    "keypoint_poses",
    "learn_skill",
    "merge_segments",
    "segment_trajectory",
    "smooth_poses",
    "start_orientation_errors",
    "tool_cloud",
]

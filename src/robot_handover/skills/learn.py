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
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import trimesh
from numpy.typing import NDArray
from scipy.signal import butter, filtfilt
from scipy.spatial import cKDTree

from robot_handover.geometry.screw import apply_screw, relative_screw, screw_similarity, swing_twist_angle
from robot_handover.geometry.transforms import (
    R_from_axis_angle,
    R_to_quat,
    T_inv,
    make_T,
    quat_to_R,
    rotation_angle,
    so3_log,
)
from robot_handover.skills.tasks import get_task
from robot_handover.skills.types import (
    OTHER,
    PHASE_APPROACH,
    PHASE_EFFECTIVE,
    PHASE_WITHDRAWAL,
    POSE_CHANGE_GENERAL,
    POSE_CHANGE_SPECIFIC,
    SYMMETRY_CONTINUOUS,
    SYMMETRY_DISCRETE,
    SYMMETRY_NONE,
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
        translation_rot_ratio: see :func:`motion_axis`.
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


#: Fewest surface points a tool cloud may have for learning or substitution.
MIN_TOOL_POINTS = 100


def tool_cloud(tool: ToolModel, n: int = 2000, seed: int = 0) -> tuple[Array, NDArray[np.int64]]:
    """Sample the tool's surface: points (n, 3) [m, tool frame] and part indices (n,).

    Raises:
        ValueError: the tool's mesh is too small to sample (fewer than 4 vertices or no
            area), or ``n`` < MIN_TOOL_POINTS.
    """
    if n < MIN_TOOL_POINTS:
        raise ValueError(f"a tool cloud needs at least {MIN_TOOL_POINTS} points, asked for {n}")
    n_vert = sum(len(p.mesh.vertices) for p in tool.parts)
    area = sum(float(p.mesh.area) for p in tool.parts)
    if n_vert < 4 or area <= 0:
        raise ValueError(
            f"tool {tool.name!r} mesh has {n_vert} vertices and area {area:.3g} m^2: too few points "
            f"for a surface (need >= 4 vertices and positive area)"
        )
    return tool.sample_surface(n, seed=seed)


def functional_cloud(tool: ToolModel, n: int = 1000, seed: int = 0) -> Array:
    """A dense sample (n, 3) [m, tool frame] of the tool's functional part(s) alone
    (area-weighted over those parts); an empty (0, 3) array when no part has the role
    "functional". The local alignment registers functional parts, and a small working end
    gets only a few dozen points of a whole-tool sample."""
    parts = [p for p in tool.parts if p.role == "functional" and float(p.mesh.area) > 0]
    if not parts:
        return np.zeros((0, 3))
    rng = np.random.default_rng(seed)
    areas = np.array([float(p.mesh.area) for p in parts])
    counts = rng.multinomial(n, areas / areas.sum())
    out = [
        np.asarray(trimesh.sample.sample_surface(p.mesh, int(c), seed=int(rng.integers(2**31)))[0], dtype=float)
        for p, c in zip(parts, counts)
        if c > 0
    ]
    return np.concatenate(out)


def _chordal_mean(Rs: Array) -> Array:
    """Rotation (3, 3) closest (Frobenius) to the mean of rotations (n, 3, 3)."""
    U, _, Vt = np.linalg.svd(Rs.mean(axis=0))
    R = U @ Vt
    if np.linalg.det(R) < 0:
        U[:, -1] *= -1
        R = U @ Vt
    return R


def _circ_mean(a: Array) -> float:
    return float(np.arctan2(np.sin(a).mean(), np.cos(a).mean()))


def _wrap(a: float | Array) -> float | Array:
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi


def fit_contact_pose_class(T_goal_tool: Array, cfg: LearnConfig) -> tuple[ContactPoseClass, Array]:
    """Fit a contact-pose class to start-of-use poses (n, 4, 4) in one goal frame.

    Returns:
        the class, and each pose's angle [rad] to it (n,).
    """
    Rs = T_goal_tool[:, :3, :3]
    n = len(Rs)
    R0 = Rs[0]
    rel = np.einsum("nij,kj->nik", Rs, R0)  # R_i R_0^T: rotation in the goal frame
    w = np.array([so3_log(r) for r in rel])
    ang = np.linalg.norm(w, axis=1)
    big = ang > cfg.symmetry_min_rad
    axis = np.array([0.0, 0.0, 1.0])
    kind = SYMMETRY_NONE
    angles: tuple[float, ...] = (0.0,)
    rng_lo_hi = (0.0, 0.0)
    phi_demo = np.zeros(n)  # the allowed angle that each demonstration used
    if big.sum() >= 1:
        u = w[big] / ang[big, None]
        M = (u[:, :, None] * u[:, None, :]).sum(axis=0)
        axis = np.linalg.eigh(M)[1][:, -1]
        if abs(axis[2]) > 0.5:
            axis = axis * np.sign(axis[2])
        else:
            axis = axis * np.sign(axis[np.argmax(np.abs(axis))])
        phi = np.array([swing_twist_angle(r, axis) for r in rel])
        srt = np.sort(np.mod(phi, 2 * np.pi))
        gaps = np.diff(np.concatenate([srt, [srt[0] + 2 * np.pi]]))
        if gaps.max() < cfg.continuous_max_gap_rad:
            kind = SYMMETRY_CONTINUOUS
            phi_demo = phi
            arc = 2 * np.pi - gaps.max()
            if arc > np.deg2rad(240.0):
                rng_lo_hi = (-np.pi, np.pi)
            else:
                j = int(np.argmax(gaps))
                lo = srt[(j + 1) % n]
                rel_phi = _wrap(phi - lo) % (2 * np.pi)
                rng_lo_hi = (float(_wrap(lo)), float(_wrap(lo) + rel_phi.max()))
        else:
            # Greedy clustering on the circle.
            labels = -np.ones(n, dtype=int)
            centres: list[float] = []
            for i in np.argsort(np.mod(phi, 2 * np.pi)):
                for c, cen in enumerate(centres):
                    if abs(_wrap(phi[i] - cen)) < cfg.cluster_tol_rad:
                        labels[i] = c
                        break
                else:
                    centres.append(float(phi[i]))
                    labels[i] = len(centres) - 1
            cen = np.array([_circ_mean(phi[labels == c]) for c in range(len(centres))])
            if len(cen) > 1:
                counts = np.bincount(labels)
                ref = cen[int(np.argmax(counts))]
                kind = SYMMETRY_DISCRETE
                angles = tuple(sorted(float(_wrap(c - ref)) for c in cen))
                # Shift so the reference orientation is the largest cluster's.
                phi_demo = cen[labels] - ref
                R0 = R_from_axis_angle(axis, ref) @ R0
                rel = np.einsum("nij,kj->nik", Rs, R0)
    # Rotate every start pose back by its own allowed angle and average.
    aligned_R = np.stack([R_from_axis_angle(axis, -phi_demo[i]) @ rel[i] @ R0 for i in range(n)])
    R_start = _chordal_mean(aligned_R)
    p_aligned = np.stack([R_from_axis_angle(axis, -phi_demo[i]) @ T_goal_tool[i, :3, 3] for i in range(n)])
    cls = ContactPoseClass(
        T_goal_tool_start=make_T(R_start, p_aligned.mean(axis=0)),
        axis_goal=axis,
        point_goal=np.zeros(3),
        kind=kind,
        angles_rad=angles,
        angle_range_rad=rng_lo_hi,
    )
    err = np.array([cls.angle_to(R) for R in Rs])
    return cls, err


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


def motion_axis(T_a: Array, T_b: Array, cfg: LearnConfig) -> Array:
    """The screw axis (6,) of the motion ``T_a -> T_b`` (both (4, 4)) as compared when cutting
    and merging segments: a motion whose rotation moves a point at the similarity length
    scale (5 cm) by less than ``translation_rot_ratio`` of its translation counts as a pure
    translation along that translation (a straight approach with a degree of wobble is a
    translation, not a rotation about a far-away axis with a huge pitch)."""
    T_rel = T_inv(T_a) @ T_b
    p = T_rel[:3, 3]
    ang = rotation_angle(T_rel[:3, :3])
    dist = float(np.linalg.norm(p))
    if dist > 0 and ang * 0.05 < cfg.translation_rot_ratio * dist:
        return np.concatenate([np.zeros(3), p / dist])
    return relative_screw(T_a, T_b).S


def segment_trajectory(T_goal_tool: Array, cfg: LearnConfig) -> list[tuple[int, int]]:
    """Key-point index pairs [(k0, k1), ...] cutting the poses (K, 4, 4) into screw segments.

    The step screw at sample k is taken over ``step_window`` samples (k - w -> k), which
    filters the demonstrator's tremor (a 50 Hz, 0.5 mm wobble would otherwise start a new
    segment at every sample).
    """
    K = len(T_goal_tool)
    if K < 2:
        return []
    w = max(1, cfg.step_window)
    segs: list[tuple[int, int]] = []
    k0 = 0
    first_step = None
    for k in range(w, K, w):
        step = motion_axis(T_goal_tool[k - w], T_goal_tool[k], cfg)
        T_rel = T_inv(T_goal_tool[k - w]) @ T_goal_tool[k]
        tiny = np.linalg.norm(T_rel[:3, 3]) < cfg.min_step_m and rotation_angle(T_rel[:3, :3]) < cfg.min_step_rad
        seg = relative_screw(T_goal_tool[k0], T_goal_tool[k])
        too_long = (not seg.is_translation) and seg.theta > cfg.segment_max_rad
        if first_step is None:
            if not tiny:
                first_step = step
            continue
        if too_long or (not tiny and screw_similarity(first_step, step) < cfg.segment_similarity):
            segs.append((k0, k - w))
            k0 = k - w
            first_step = None if tiny else step
    segs.append((k0, K - 1))
    return [s for s in segs if s[1] > s[0]]


def smooth_poses(T: Array, t_s: Array, cutoff_hz: float, order: int = 2) -> Array:
    """Zero-phase low-passed copy (K, 4, 4) of the poses ``T`` (K, 4, 4) sampled at ``t_s`` (K,) [s]:
    positions and sign-continuous unit quaternions filtered with a Butterworth filter of
    ``order`` at ``cutoff_hz`` forward and backward (``scipy.signal.filtfilt``), the quaternions
    renormalised. Too short sequences (or ``cutoff_hz`` <= 0) come back unchanged."""
    K = len(T)
    if cutoff_hz <= 0 or K < 3 * (order + 1) + 2:
        return np.array(T, dtype=float, copy=True)
    dt = float(np.median(np.diff(t_s)))
    wn = cutoff_hz * 2.0 * dt  # normalised by the Nyquist frequency
    if not (0.0 < wn < 1.0):
        return np.array(T, dtype=float, copy=True)
    b, a = butter(order, wn)
    q = np.stack([R_to_quat(R) for R in T[:, :3, :3]])
    for k in range(1, K):  # sign continuity: q and -q are the same rotation
        if q[k] @ q[k - 1] < 0:
            q[k] = -q[k]
    pad = min(3 * max(len(a), len(b)), K - 1)
    qf = filtfilt(b, a, q, axis=0, padlen=pad)
    qf /= np.linalg.norm(qf, axis=1, keepdims=True)
    pf = filtfilt(b, a, T[:, :3, 3], axis=0, padlen=pad)
    out = np.repeat(np.eye(4)[None], K, axis=0)
    out[:, :3, :3] = np.stack([quat_to_R(x) for x in qf])
    out[:, :3, 3] = pf
    return out


def _is_tiny(T_a: Array, T_b: Array, cfg: LearnConfig) -> bool:
    T_rel = T_inv(T_a) @ T_b
    return bool(np.linalg.norm(T_rel[:3, 3]) < cfg.min_step_m and rotation_angle(T_rel[:3, :3]) < cfg.min_step_rad)


def merge_segments(T: Array, segs: list[tuple[int, int]], cfg: LearnConfig) -> list[tuple[int, int]]:
    """Merge consecutive key-point segments [(k0, k1), ...] of the poses ``T`` (K, 4, 4):
    a segment that moves less than ``min_step_m`` / ``min_step_rad`` joins its predecessor
    (the first one its successor), and two neighbours merge when their screw axes and the
    merged screw are all similar (``segment_similarity``) and the merged angle stays within
    ``segment_max_rad``. Repeats until nothing changes."""
    segs = list(segs)
    changed = True
    while changed and len(segs) > 1:
        changed = False
        out: list[tuple[int, int]] = [segs[0]]
        for k0, k1 in segs[1:]:
            a0, a1 = out[-1]
            tiny_prev, tiny_this = _is_tiny(T[a0], T[a1], cfg), _is_tiny(T[k0], T[k1], cfg)
            merged = relative_screw(T[a0], T[k1])
            ok_len = merged.is_translation or merged.theta <= cfg.segment_max_rad
            if ok_len and (tiny_prev or tiny_this):
                out[-1] = (a0, k1)
                changed = True
                continue
            sa, sb = motion_axis(T[a0], T[a1], cfg), motion_axis(T[k0], T[k1], cfg)
            sm = motion_axis(T[a0], T[k1], cfg)
            if (
                ok_len
                and screw_similarity(sa, sb) >= cfg.segment_similarity
                and screw_similarity(sa, sm) >= cfg.segment_similarity
                and screw_similarity(sb, sm) >= cfg.segment_similarity
            ):
                out[-1] = (a0, k1)
                changed = True
            else:
                out.append((k0, k1))
        segs = out
    return segs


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
    # A few demonstrations that missed the manipulandum are left out (and counted in the stats).
    demos = [d for d in demos if d.has_contact]
    points, part_idx = tool_cloud(tool, cfg.n_cloud_points, cfg.cloud_seed)
    n = len(demos)

    # 1-2. effective part, pose change, start poses in both candidate goal frames.
    i0s = np.array([int(d.contact_frame.min()) for d in demos])
    i1s = np.array([int(d.contact_frame.max()) for d in demos])
    moved, disp_world = [], []
    starts = {"world": [], "manipulandum": []}
    for d, i0 in zip(demos, i0s):
        T0, T1 = d.T_world_manip[0], d.T_world_manip[-1]
        dpos = T1[:3, 3] - T0[:3, 3]
        drot = rotation_angle(T0[:3, :3].T @ T1[:3, :3])
        moved.append(np.linalg.norm(dpos) > cfg.pose_change_m or drot > cfg.pose_change_rad)
        disp_world.append(dpos)
        Tw, Tm = _goal_frames(d, i0)
        starts["world"].append(T_inv(Tw) @ d.T_world_tool[i0])
        starts["manipulandum"].append(T_inv(Tm) @ d.T_world_tool[i0])
    frac_moved = float(np.mean(moved))
    fits = {f: fit_contact_pose_class(np.stack(starts[f]), cfg) for f in starts}
    spread = {f: float(np.median(fits[f][1])) for f in fits}
    manip_var = _manip_variation(demos, fits["world"][0])
    if manip_var < cfg.manip_variation_min_rad or abs(spread["world"] - spread["manipulandum"]) < cfg.frame_tie_rad:
        # The manipulandum's orientation did not vary beyond the class symmetry (a pot only
        # turned about its own axis): the data cannot tell the frames apart.
        frame = spec.default_goal_frame
    else:
        frame = min(spread, key=spread.get)
    pose_change = frac_moved >= 0.5
    category = (POSE_CHANGE_GENERAL if frame == "world" else POSE_CHANGE_SPECIFIC) if pose_change else OTHER
    task_type = TaskType(category, frame, frac_moved, spread["world"], spread["manipulandum"])
    cls, err = fits[frame]

    # 3. contact area.
    counts = np.zeros(len(points), dtype=int)
    for d, i0, i1 in zip(demos, i0s, i1s):
        sel = (d.contact_frame >= i0) & (d.contact_frame <= i1)
        dist, _ = cKDTree(d.p_tool_contact[sel]).query(points, distance_upper_bound=cfg.contact_radius_m)
        counts += np.isfinite(dist)
    idx = np.flatnonzero(counts >= max(1, int(np.ceil(cfg.contact_min_fraction * n))))
    if len(idx) == 0:
        idx = np.flatnonzero(counts > 0)
    if len(idx) == 0:
        # Contacts exist but none within the radius of the sampled surface: use the nearest points.
        allp = np.vstack([d.p_tool_contact for d in demos])
        idx = np.unique(cKDTree(points).query(allp)[1])
    area = ContactArea(indices=idx.astype(np.int64), points_tool=points[idx])

    # 5. trajectory of the demonstration closest to the learned start pose.
    j = int(np.argmin(err))
    d = demos[j]
    T_goal = T_inv(_goal_frames(d, int(i0s[j]))[0 if frame == "world" else 1])
    T_gt = np.einsum("ij,njk->nik", T_goal, d.T_world_tool)
    T_smooth = smooth_poses(T_gt, d.t_s, cfg.smooth_cutoff_hz, cfg.smooth_order)
    segments: list[TrajectorySegment] = []
    reps: list[Array] = []
    for phase, (a, b) in (
        (PHASE_APPROACH, (0, int(i0s[j]))),
        (PHASE_EFFECTIVE, (int(i0s[j]), int(i1s[j]))),
        (PHASE_WITHDRAWAL, (int(i1s[j]), d.n_samples - 1)),
    ):
        keys = segment_trajectory(T_smooth[a : b + 1], cfg)
        keys = merge_segments(T_gt[a : b + 1], keys, cfg)
        for k0, k1 in keys:
            sc = relative_screw(T_gt[a + k0], T_gt[a + k1])
            for g, rep in enumerate(reps):
                if screw_similarity(rep, sc.S) >= cfg.segment_similarity:
                    break
            else:
                reps.append(sc.S)
                g = len(reps) - 1
            segments.append(
                TrajectorySegment(S=sc.S, theta=sc.theta, group=g, phase=phase, duration_s=float(d.t_s[a + k1] - d.t_s[a + k0]))
            )
    disp = np.mean(disp_world, axis=0)
    if frame == "manipulandum":
        disp = np.mean([dd.T_world_manip[0, :3, :3].T @ v for dd, v in zip(demos, disp_world)], axis=0)
    goal_dir = disp / np.linalg.norm(disp) if pose_change and np.linalg.norm(disp) > 1e-9 else np.zeros(3)
    stats = {
        "start_orientation_error_median_rad": float(np.median(err)),
        "start_orientation_error_max_rad": float(np.max(err)),
        "trajectory_demo_index": float(j),
        "demos_without_contact": float(len(no_contact)),
        "learn_time_s": time.perf_counter() - t_start,
    }
    return TaskSkill(
        task=task,
        task_type=task_type,
        source_tool=tool.name,
        source_points_tool=points,
        source_part_index=part_idx.astype(np.int64),
        source_part_names=tuple(p.name for p in tool.parts),
        source_part_roles=tuple(p.role for p in tool.parts),
        contact_area=area,
        contact_pose_class=cls,
        trajectory=tuple(segments),
        T_goal_tool_hover=T_gt[0],
        goal_direction_world=goal_dir,
        n_demos=n,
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

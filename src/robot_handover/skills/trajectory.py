"""A skill's trajectory as screw segments (step 5 of :mod:`robot_handover.skills.learn`) (layer 4).

A demonstration is cut into key-point segments: a new key point starts when the step
screw (body frame) stops being similar (``screw_similarity`` < ``segment_similarity``) to
the segment's first step, or the segment's angle reaches ``segment_max_rad``. The key
points are chosen on a low-passed copy of the poses (zero-phase Butterworth,
``smooth_cutoff_hz`` below the demonstrator's 3-6 Hz tremor), the screws between them are
taken from the recorded poses, so the chained segments still end exactly where the
demonstration did. Then, within each phase, consecutive segments whose screw axes are
similar (same threshold, for the segments and for their merge) and whose merged angle
stays within ``segment_max_rad`` are merged, and segments that move less than
``min_step_m`` and ``min_step_rad`` join their neighbour: TRI-STAR groups a trajectory by
similar screw axes, and a wobble is no new motion. Segments are grouped by similar screw
axes (same threshold, against each group's first segment).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray
from scipy.signal import butter, filtfilt

from robot_handover.geometry.screw import relative_screw, screw_similarity
from robot_handover.geometry.transforms import R_to_quat, T_inv, quat_to_R, rotation_angle
from robot_handover.skills.types import PHASE_APPROACH, PHASE_EFFECTIVE, PHASE_WITHDRAWAL, TrajectorySegment

if TYPE_CHECKING:
    from robot_handover.skills.learn import LearnConfig

Array = NDArray[np.float64]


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


def _merges(T: Array, prev: tuple[int, int], this: tuple[int, int], cfg: LearnConfig) -> bool:
    """Whether the key-point segments ``prev`` and ``this`` (consecutive) of the poses ``T``
    (K, 4, 4) merge: the merged angle stays within ``segment_max_rad`` and either one of
    them is tiny or all three screw axes (each and the merged one) are similar."""
    (a0, a1), (k0, k1) = prev, this
    tiny_prev, tiny_this = _is_tiny(T[a0], T[a1], cfg), _is_tiny(T[k0], T[k1], cfg)
    merged = relative_screw(T[a0], T[k1])
    ok_len = merged.is_translation or merged.theta <= cfg.segment_max_rad
    if ok_len and (tiny_prev or tiny_this):
        return True
    sa, sb = motion_axis(T[a0], T[a1], cfg), motion_axis(T[k0], T[k1], cfg)
    sm = motion_axis(T[a0], T[k1], cfg)
    return bool(
        ok_len
        and screw_similarity(sa, sb) >= cfg.segment_similarity
        and screw_similarity(sa, sm) >= cfg.segment_similarity
        and screw_similarity(sb, sm) >= cfg.segment_similarity
    )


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
            if _merges(T, out[-1], (k0, k1), cfg):
                out[-1] = (out[-1][0], k1)
                changed = True
            else:
                out.append((k0, k1))
        segs = out
    return segs


def _screw_group(reps: list[Array], S: Array, cfg: LearnConfig) -> int:
    """Index of the first group whose first screw ``reps[g]`` (6,) is similar to ``S`` (6,);
    a new group (``S`` appended to ``reps``) when none is."""
    for g, rep in enumerate(reps):
        if screw_similarity(rep, S) >= cfg.segment_similarity:
            return g
    reps.append(S)
    return len(reps) - 1


def trajectory_segments(T_gt: Array, t_s: Array, i0: int, i1: int, cfg: LearnConfig) -> list[TrajectorySegment]:
    """The grouped screw segments of one demonstration's tool poses ``T_gt`` (K, 4, 4) in the
    goal frame, sampled at ``t_s`` (K,) [s], whose effective part runs from sample ``i0`` to
    ``i1``: approach, effective motion and withdrawal are each cut (on the low-passed poses)
    and merged separately, the screws taken from the recorded poses."""
    T_smooth = smooth_poses(T_gt, t_s, cfg.smooth_cutoff_hz, cfg.smooth_order)
    segments: list[TrajectorySegment] = []
    reps: list[Array] = []
    for phase, (a, b) in (
        (PHASE_APPROACH, (0, i0)),
        (PHASE_EFFECTIVE, (i0, i1)),
        (PHASE_WITHDRAWAL, (i1, len(t_s) - 1)),
    ):
        keys = segment_trajectory(T_smooth[a : b + 1], cfg)
        keys = merge_segments(T_gt[a : b + 1], keys, cfg)
        for k0, k1 in keys:
            sc = relative_screw(T_gt[a + k0], T_gt[a + k1])
            g = _screw_group(reps, sc.S, cfg)
            segments.append(
                TrajectorySegment(S=sc.S, theta=sc.theta, group=g, phase=phase, duration_s=float(t_s[a + k1] - t_s[a + k0]))
            )
    return segments


__all__ = ["merge_segments", "motion_axis", "segment_trajectory", "smooth_poses", "trajectory_segments"]

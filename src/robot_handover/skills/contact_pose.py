"""Fitting the contact-pose class of a skill (step 4 of :mod:`robot_handover.skills.learn`) (layer 4).

The start-of-use poses (goal frame) are compared with the first demonstration's:
rotations larger than ``symmetry_min_rad`` reveal the class axis (principal direction of
their rotation axes). The twist angles about it either cover the circle without a gap
wider than ``continuous_max_gap_rad`` (a *continuous* class, full when the covered arc
exceeds 240 deg) or form clusters (a *discrete* class, one angle per cluster). The axis
passes through the goal frame's origin (the manipulandum's origin, on its axis for all
five manipulanda). The start pose is the chordal mean of the demonstrations' start poses
after each is rotated back onto the reference by its own allowed angle.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from robot_handover.geometry.screw import swing_twist_angle
from robot_handover.geometry.transforms import R_from_axis_angle, make_T, so3_log
from robot_handover.skills.types import SYMMETRY_CONTINUOUS, SYMMETRY_DISCRETE, SYMMETRY_NONE, ContactPoseClass

if TYPE_CHECKING:
    from robot_handover.skills.learn import LearnConfig

Array = NDArray[np.float64]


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


@dataclass(frozen=True, eq=False)
class _SymmetryFit:
    """The symmetry found in n start orientations, before the start pose is averaged.

    Attributes:
        kind: SYMMETRY_NONE, SYMMETRY_CONTINUOUS or SYMMETRY_DISCRETE.
        axis: unit class axis (3,) in the goal frame.
        angles: the discrete class's angles [rad] ((0.0,) otherwise).
        angle_range: the continuous class's (lo, hi) [rad] ((0, 0) otherwise).
        phi_demo: the allowed angle (n,) [rad] that each demonstration used.
        R0: the reference orientation (3, 3).
        rel: each orientation relative to ``R0``, ``R_i R0^T`` (n, 3, 3).
    """

    kind: str
    axis: Array
    angles: tuple[float, ...]
    angle_range: tuple[float, float]
    phi_demo: Array
    R0: Array
    rel: Array


def _symmetry_axis(u: Array) -> Array:
    """Principal direction (3,) of the unit rotation axes ``u`` (m, 3), signed to point up
    (or along its largest component when it is nearly horizontal)."""
    M = (u[:, :, None] * u[:, None, :]).sum(axis=0)
    axis = np.linalg.eigh(M)[1][:, -1]
    if abs(axis[2]) > 0.5:
        return axis * np.sign(axis[2])
    return axis * np.sign(axis[np.argmax(np.abs(axis))])


def _continuous_range(phi: Array, srt: Array, gaps: Array) -> tuple[float, float]:
    """The (lo, hi) [rad] covered by the twist angles ``phi`` (n,) (sorted on [0, 2 pi) in
    ``srt``, with the ``gaps`` (n,) after each): the full circle beyond a 240 deg arc."""
    arc = 2 * np.pi - gaps.max()
    if arc > np.deg2rad(240.0):
        return (-np.pi, np.pi)
    j = int(np.argmax(gaps))
    lo = srt[(j + 1) % len(srt)]
    rel_phi = _wrap(phi - lo) % (2 * np.pi)
    return (float(_wrap(lo)), float(_wrap(lo) + rel_phi.max()))


def _cluster_on_circle(phi: Array, tol_rad: float) -> tuple[NDArray[np.int64], list[float]]:
    """Greedy clustering of the angles ``phi`` (n,) [rad] on the circle: labels (n,) and the
    first angle of each cluster."""
    labels = -np.ones(len(phi), dtype=int)
    centres: list[float] = []
    for i in np.argsort(np.mod(phi, 2 * np.pi)):
        for c, cen in enumerate(centres):
            if abs(_wrap(phi[i] - cen)) < tol_rad:
                labels[i] = c
                break
        else:
            centres.append(float(phi[i]))
            labels[i] = len(centres) - 1
    return labels, centres


def _discrete_fit(Rs: Array, R0: Array, rel: Array, axis: Array, phi: Array, cfg: LearnConfig) -> _SymmetryFit:
    """The discrete class of twist angles ``phi`` (n,) about ``axis``; no symmetry (about that
    axis) when they form one cluster. The reference becomes the largest cluster's orientation."""
    labels, centres = _cluster_on_circle(phi, cfg.cluster_tol_rad)
    cen = np.array([_circ_mean(phi[labels == c]) for c in range(len(centres))])
    if len(cen) <= 1:
        return _SymmetryFit(SYMMETRY_NONE, axis, (0.0,), (0.0, 0.0), np.zeros(len(Rs)), R0, rel)
    counts = np.bincount(labels)
    ref = cen[int(np.argmax(counts))]
    angles = tuple(sorted(float(_wrap(c - ref)) for c in cen))
    # Shift so the reference orientation is the largest cluster's.
    phi_demo = cen[labels] - ref
    R0 = R_from_axis_angle(axis, ref) @ R0
    rel = np.einsum("nij,kj->nik", Rs, R0)
    return _SymmetryFit(SYMMETRY_DISCRETE, axis, angles, (0.0, 0.0), phi_demo, R0, rel)


def _fit_symmetry(Rs: Array, cfg: LearnConfig) -> _SymmetryFit:
    """The symmetry of the start orientations ``Rs`` (n, 3, 3) relative to the first one."""
    n = len(Rs)
    R0 = Rs[0]
    rel = np.einsum("nij,kj->nik", Rs, R0)  # R_i R_0^T: rotation in the goal frame
    w = np.array([so3_log(r) for r in rel])
    ang = np.linalg.norm(w, axis=1)
    big = ang > cfg.symmetry_min_rad
    if not big.any():
        return _SymmetryFit(SYMMETRY_NONE, np.array([0.0, 0.0, 1.0]), (0.0,), (0.0, 0.0), np.zeros(n), R0, rel)
    axis = _symmetry_axis(w[big] / ang[big, None])
    phi = np.array([swing_twist_angle(r, axis) for r in rel])
    srt = np.sort(np.mod(phi, 2 * np.pi))
    gaps = np.diff(np.concatenate([srt, [srt[0] + 2 * np.pi]]))
    if gaps.max() < cfg.continuous_max_gap_rad:
        return _SymmetryFit(SYMMETRY_CONTINUOUS, axis, (0.0,), _continuous_range(phi, srt, gaps), phi, R0, rel)
    return _discrete_fit(Rs, R0, rel, axis, phi, cfg)


def _class_with_mean_start(T_goal_tool: Array, sym: _SymmetryFit) -> ContactPoseClass:
    """The class of ``sym`` whose start pose is the mean of the poses ``T_goal_tool`` (n, 4, 4),
    each rotated back about the axis by its own allowed angle (chordal mean of the rotations,
    mean of the positions)."""
    n = len(T_goal_tool)
    axis, phi_demo = sym.axis, sym.phi_demo
    aligned_R = np.stack([R_from_axis_angle(axis, -phi_demo[i]) @ sym.rel[i] @ sym.R0 for i in range(n)])
    R_start = _chordal_mean(aligned_R)
    p_aligned = np.stack([R_from_axis_angle(axis, -phi_demo[i]) @ T_goal_tool[i, :3, 3] for i in range(n)])
    return ContactPoseClass(
        T_goal_tool_start=make_T(R_start, p_aligned.mean(axis=0)),
        axis_goal=axis,
        point_goal=np.zeros(3),
        kind=sym.kind,
        angles_rad=sym.angles,
        angle_range_rad=sym.angle_range,
    )


def fit_contact_pose_class(T_goal_tool: Array, cfg: LearnConfig) -> tuple[ContactPoseClass, Array]:
    """Fit a contact-pose class to start-of-use poses (n, 4, 4) in one goal frame.

    Returns:
        the class, and each pose's angle [rad] to it (n,).
    """
    Rs = T_goal_tool[:, :3, :3]
    cls = _class_with_mean_start(T_goal_tool, _fit_symmetry(Rs, cfg))
    err = np.array([cls.angle_to(R) for R in Rs])
    return cls, err


__all__ = ["fit_contact_pose_class"]

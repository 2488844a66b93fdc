"""The in-hand adjustment metric (paper 000 §II-E, Fig. 4).

After the receiver takes the tool it must turn it from the presented orientation
to the orientation in which the task starts. The adjustment is the smallest
rotation angle from the held orientation to any start-of-use orientation the
contact-pose class allows (the symmetry: a slotted screwdriver meets its screw in
two ways, a stirring spoon may be turned freely about the vertical):

    adj = min_k angle(R_held^T R_use_k)

over the discrete class angles, and, for a continuous class, exactly over the
class's angle interval (closed form below), not only at the enumerated 15 deg steps.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from robot_handover.geometry import angle_between_rotations, so3_log

if TYPE_CHECKING:
    from robot_handover.skills.usage import ToolUsage

Array = NDArray[np.float64]


def _uniform_step(angles: Array) -> float | None:
    """The common step of ``angles`` (K,) [rad] when K > 2 and they are equally spaced."""
    if len(angles) <= 2:
        return None
    d = np.diff(angles)
    if np.allclose(d, d[0], atol=1e-6) and d[0] > 1e-6:
        return float(d[0])
    return None


def _best_about_axis(R_held: Array, R0: Array, w: Array, lo: float, hi: float) -> float:
    """min over theta in [lo, hi] of angle(R_held^T Rot(w, theta) R0) [rad].

    trace(R_held^T Rot R0) = trace(M Rot), M = R0 R_held^T, and with Rodrigues
    Rot = cos I + sin [w]x + (1 - cos) w w^T that is a cos + b sin + c with
    a = tr M - w^T M w, b = tr(M [w]x), c = w^T M w: largest at atan2(b, a).
    """
    M = R0 @ R_held.T
    W = np.array([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]])
    c = float(w @ M @ w)
    a = float(np.trace(M)) - c
    b = float(np.trace(M @ W))
    th = np.arctan2(b, a)
    cands = [lo, hi]
    # the optimum and its 2 pi copies inside the interval
    for k in range(-2, 3):
        t = th + 2 * np.pi * k
        if lo <= t <= hi:
            cands.append(t)
    tr = np.array([a * np.cos(t) + b * np.sin(t) + c for t in cands])
    return float(np.arccos(np.clip((tr.max() - 1.0) / 2.0, -1.0, 1.0)))


def in_hand_adjustment_rad(R_world_tool_held: ArrayLike, R_world_tool_use: ArrayLike,
                           symmetry_angles_rad: ArrayLike | None = None) -> float:
    """Smallest rotation [rad] from the held orientation (3, 3) to a start-of-use
    orientation of the class (K, 3, 3) (``ToolUsage.R_world_tool_candidates``).

    Args:
        R_world_tool_held: the tool's orientation in the receiver's hand (3, 3).
        R_world_tool_use: the class's start orientations (K, 3, 3) or one (3, 3).
        symmetry_angles_rad: their class angles (K,) [rad]; when equally spaced over more
            than two poses the class is continuous and the minimum is taken exactly over
            the interval they span (plus one step when they close the circle).

    Raises:
        ValueError: bad shapes.
    """
    Rh = np.asarray(R_world_tool_held, float)
    Ru = np.asarray(R_world_tool_use, float)
    if Ru.shape == (3, 3):
        Ru = Ru[None]
    if Rh.shape != (3, 3) or Ru.ndim != 3 or Ru.shape[1:] != (3, 3) or len(Ru) == 0:
        raise ValueError(f"expected R_world_tool_held (3, 3) and R_world_tool_use (K, 3, 3), got {Rh.shape}, {Ru.shape}")
    best = min(angle_between_rotations(Rh, R) for R in Ru)
    if symmetry_angles_rad is None:
        return float(best)
    ang = np.asarray(symmetry_angles_rad, float).ravel()
    if len(ang) != len(Ru):
        raise ValueError(f"{len(ang)} symmetry angles for {len(Ru)} orientations")
    step = _uniform_step(ang)
    if step is None:
        return float(best)
    # The class rotation is a fixed world-frame axis: R_k = Rot(w, a_k - a_0) R_0.
    omega = so3_log(Ru[1] @ Ru[0].T)
    n = float(np.linalg.norm(omega))
    if n < 1e-9:
        return float(best)
    w = omega / n
    span = float(ang[-1] - ang[0])
    hi = 2 * np.pi if span + step >= 2 * np.pi - 1e-6 else span
    return min(float(best), _best_about_axis(Rh, Ru[0], w, 0.0, hi))


def in_hand_adjustment_deg(R_world_tool_held: ArrayLike, R_world_tool_use: ArrayLike,
                           symmetry_angles_rad: ArrayLike | None = None) -> float:
    """:func:`in_hand_adjustment_rad` in degrees."""
    return float(np.degrees(in_hand_adjustment_rad(R_world_tool_held, R_world_tool_use, symmetry_angles_rad)))


def usage_adjustment_deg(usage: "ToolUsage", R_world_tool_held: ArrayLike) -> float:
    """The in-hand adjustment [deg] of a tool held at ``R_world_tool_held`` (3, 3) for a
    :class:`~robot_handover.skills.usage.ToolUsage`: the rotation to the nearest of its
    start-of-use orientations and, where it has them, their mirror twins
    (``skills.mirror_twin``: the same use with the tool turned half a turn about its axis)."""
    best = in_hand_adjustment_deg(R_world_tool_held, usage.R_world_tool_candidates, usage.symmetry_angles_rad)
    if usage.R_world_tool_twins is not None:
        best = min(best, in_hand_adjustment_deg(R_world_tool_held, usage.R_world_tool_twins, usage.symmetry_angles_rad))
    return float(best)

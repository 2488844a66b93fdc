"""Parallel-jaw squeeze of a prismatic section (Goldberg's diameter function).

A parallel-jaw gripper closing on a part with negligible friction against rotation turns
the part until its width across the jaws is a local minimum (K. Y. Goldberg, "Orienting
polygonal parts without sensors", Algorithmica 10, 1993: the *diameter function*
``d(alpha)`` of the convex hull, and the *squeeze function* that maps the jaws' initial
angle to the angle of the nearest local minimum of ``d`` in the descending direction).
The task grasp uses it for the section of the tool between the 2F-85's pads: a hexagonal
shaft grasped across its corners sits at a maximum of ``d`` and rolls 30 deg to seat on its
flats (measured in the cell: 30.0 deg about the shaft by the end of the transport).

Angles: ``alpha`` is the direction of the jaws' closing normal in the section's (y, z)
plane, measured from +y toward +z [rad]. A part turning by ``phi`` about the section's
normal (x) relative to the jaws moves the jaws' normal, seen in the part, to
``alpha - phi``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial import ConvexHull, QhullError

Array = NDArray[np.float64]


@dataclass(frozen=True)
class SqueezeConfig:
    """Attributes:
    step_rad: resolution of the descent on ``d`` [rad] (0.25 deg).
    probe_rad: the angle on either side at which the start is classified as a minimum,
        a maximum or a slope [rad] (2 deg: a maximum of ``d`` is flat to second order; a
        6 mm hexagon across its corners narrows by 4.3 um over 2 deg).
    flat_tol_m: a change of ``d`` smaller than this over ``probe_rad`` is flat [m] (0.1 um,
        the mesh's numerical noise is far below it): a flat start does not turn.
    max_turn_rad: the descent stops after this turn [rad] (a section with no minimum
        within it is reported as turning by this much).
    """

    step_rad: float = float(np.deg2rad(0.25))
    probe_rad: float = float(np.deg2rad(2.0))
    flat_tol_m: float = 1e-7
    max_turn_rad: float = float(np.pi / 2)


@dataclass(frozen=True)
class SqueezeResult:
    """Outcome of a squeeze.

    Attributes:
        alpha0_rad: the jaws' initial normal angle in the section [rad].
        alpha_rad: the settled angle (a local minimum of ``d``) [rad].
        turn_rad: the part's turn relative to the jaws about the section normal [rad]:
            ``alpha0 - alpha`` (positive: counter-clockwise from +y toward +z).
        width0_m, width_m: ``d`` at the initial and the settled angle [m].
        at_maximum: the initial angle was a local maximum (the turn's direction there
            comes from ``bias``, not from the shape).
    """

    alpha0_rad: float
    alpha_rad: float
    turn_rad: float
    width0_m: float
    width_m: float
    at_maximum: bool


def section_hull(points_yz: ArrayLike) -> Array:
    """Convex-hull vertices (K, 2) [m] of section points (N, 2) [m]; fewer than 3 points,
    or collinear ones, are returned as given (a segment's width is still defined)."""
    P = np.asarray(points_yz, float).reshape(-1, 2)
    if len(P) < 3:
        return P
    try:
        return P[ConvexHull(P).vertices]
    except QhullError:
        return P


def diameter(points_yz: ArrayLike, alpha_rad: ArrayLike) -> Array:
    """Goldberg's diameter function: width [m] of the points (N, 2) along the direction
    ``(cos alpha, sin alpha)`` for each ``alpha`` (M,) [rad]; returns (M,)."""
    P = np.asarray(points_yz, float).reshape(-1, 2)
    if len(P) == 0:
        raise ValueError("the diameter function needs at least one section point, got none")
    a = np.atleast_1d(np.asarray(alpha_rad, float))
    proj = P @ np.stack([np.cos(a), np.sin(a)])
    return proj.max(axis=0) - proj.min(axis=0)


def squeeze(points_yz: ArrayLike, alpha0_rad: float = 0.0, bias: float = 1.0,
            config: SqueezeConfig = SqueezeConfig()) -> SqueezeResult:
    """Settled jaw angle for a part whose section is ``points_yz`` (N, 2) [m] when the jaws
    close with their normal at ``alpha0_rad`` [rad] in the section.

    The descent follows ``d`` downhill in ``step_rad`` steps until it rises again (or stays
    flat within ``flat_tol_m``); at a local maximum (both neighbours lower) it goes toward
    ``sign(bias)`` (the side a deliberate tilt of the jaws favours). A local minimum (or a
    flat ``d``, e.g. a round section) is kept: the part does not turn.
    """
    if not np.isfinite(alpha0_rad):
        raise ValueError(f"alpha0_rad must be finite, got {alpha0_rad}")
    H = section_hull(points_yz)
    h, tol = config.step_rad, config.flat_tol_m
    d0, dp, dm = diameter(H, [alpha0_rad, alpha0_rad + config.probe_rad, alpha0_rad - config.probe_rad])
    at_max = bool(dp < d0 - tol and dm < d0 - tol and abs(dp - dm) <= tol)
    if at_max:
        direction = 1.0 if bias >= 0 else -1.0
    else:
        # a slope (or a minimum within the probe): the finer neighbour that is lower
        _, sp, sm = diameter(H, [alpha0_rad, alpha0_rad + h, alpha0_rad - h])
        if min(sp, sm) >= d0 - 1e-12:
            return SqueezeResult(alpha0_rad, alpha0_rad, 0.0, float(d0), float(d0), False)
        direction = 1.0 if sp < sm else -1.0
    n = int(np.ceil(config.max_turn_rad / h))
    alphas = alpha0_rad + direction * h * np.arange(n + 1)
    d = diameter(H, alphas)
    k = 0
    while k < n and d[k + 1] < d[k] - 1e-12:
        k += 1
    # refine the minimum between the last steps (parabola through three samples)
    a_star = float(alphas[k])
    if 0 < k < n:
        y0, y1, y2 = d[k - 1], d[k], d[k + 1]
        den = y0 - 2 * y1 + y2
        if den > 1e-15:
            a_star = float(alphas[k] + direction * h * 0.5 * (y0 - y2) / den)
    d_star = float(diameter(H, [a_star])[0])
    return SqueezeResult(alpha0_rad, a_star, alpha0_rad - a_star, float(d0), d_star, at_max)

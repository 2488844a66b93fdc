"""Initial pose hypotheses of the registration: principal axes matched with their symmetric
alternatives, shifted and prescored (see :mod:`robot_handover.perception.registration`)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from robot_handover.geometry.transforms import R_from_axis_angle, make_T
from robot_handover.perception.free_space import FreeSpaceCheck
from robot_handover.perception.model_surface import _ModelCache
from robot_handover.perception.results import ObjectCandidate

if TYPE_CHECKING:  # only the type: the settings are read by attribute
    from robot_handover.perception.registration import RegistrationConfig

Array = NDArray[np.float64]


def _midrange(points: Array, axes: Array) -> Array:
    """Centre (3,) of the bounding box of ``points`` (N, 3) along the column ``axes`` (3, 3)."""
    proj = points @ axes
    return axes @ (0.5 * (proj.min(axis=0) + proj.max(axis=0)))


def initial_hypotheses(candidate: ObjectCandidate, model: _ModelCache, n_rot: int = 4,
                       min_length_gap_m: float | None = None) -> list[Array]:
    """Initial T_world_tool (4, 4) alternatives from matched principal axes (see the module docstring of
    :mod:`robot_handover.perception.registration`).

    The translation matches the centres of the bounding boxes along the principal axes, not
    the centroids: a partial view's centroid is pulled toward the densely seen parts, while
    the view's extent along the primary axis is nearly the tool's whole length. When it is
    not — the view is shorter than the model along the model's primary axis by more than
    ``min_length_gap_m`` [m], e.g. a 6 mm shaft that leaves 9 of 300 pixels beside its
    handle — the unseen length may lie at either end, so each alternative is also tried
    with the view's two ends aligned to the model's (:func:`_end_aligned`).
    """
    A, E = candidate.axes_world, model.axes
    a1 = A[:, 0]
    c_obs = _midrange(candidate.cloud.points_world, A)
    c_model = _midrange(model.points, E)
    out = []
    # A compact object (the two largest extents within 1.6x, e.g. a tape measure) has no
    # reliable primary axis: the alternatives with the two major axes swapped are added.
    ext = candidate.extent_m
    swaps = (False, True) if ext[1] > ext[0] / 1.6 or model.extent[1] > model.extent[0] / 1.6 else (False,)
    for swap in swaps:
        S = R_from_axis_angle(A[:, 2], np.pi / 2) if swap else np.eye(3)
        for flip in (False, True):
            F = np.eye(3) if not flip else R_from_axis_angle(A[:, 2], np.pi)
            for k in range(n_rot):
                R = S @ R_from_axis_angle(a1 if not flip else -a1, 2 * np.pi * k / n_rot) @ F @ A @ E.T
                T = make_T(R, c_obs - R @ c_model)
                out.append(T)
                if min_length_gap_m is not None:
                    out.extend(_end_aligned(T, candidate.cloud.points_world, model, min_length_gap_m))
    return out


def _end_aligned(T_world_tool: Array, points_world: Array, model: _ModelCache, min_gap_m: float) -> list[Array]:
    """``T_world_tool`` shifted along the model's primary axis so that one end of the view's
    extent along it meets the same end of the model's (two poses), or [] when the view is
    at most ``min_gap_m`` [m] shorter than the model's length."""
    d_world = T_world_tool[:3, :3] @ model.axes[:, 0]
    proj = points_world @ d_world
    gap = float(model.extent[0] - (proj.max() - proj.min()))
    if gap <= min_gap_m:
        return []
    out = []
    for sign in (-1.0, 1.0):
        T = T_world_tool.copy()
        T[:3, 3] += sign * 0.5 * gap * d_world
        out.append(T)
    return out


def prescore(
    hypotheses: list[Array], source_world: Array, model: _ModelCache, steps: int = 2,
    free_space: FreeSpaceCheck | None = None,
) -> list[tuple[Array, float]]:
    """Translation-only nearest-neighbour alignment of each hypothesis and its score: the
    inlier fraction (5 mm), less the free-space violation fraction when ``free_space`` is given.

    The free-space term tells apart alternatives that fit the seen points about equally (a
    hexagonal handle seen without its thin shaft fits either way round) by where the unseen
    rest of the model would be: over table the camera saw.
    All hypotheses are processed together (one KD-tree query per step).
    """
    H = len(hypotheses)
    Ts = np.array(hypotheses)
    R, t = Ts[:, :3, :3], Ts[:, :3, 3]
    p_tool = np.einsum("nj,hjk->hnk", source_world, R) - np.einsum("hj,hjk->hk", t, R)[:, None, :]
    shift = np.zeros((H, 1, 3))
    n = source_world.shape[0]
    for _ in range(steps):
        q = (p_tool + shift).reshape(-1, 3)
        d, j = model.tree.query(q, k=1, distance_upper_bound=0.03)
        ok = np.isfinite(d).reshape(H, n)
        jj = np.where(np.isfinite(d), j, 0).reshape(H, n)
        diff = (model.points[jj] - (p_tool + shift)) * ok[..., None]
        cnt = np.maximum(ok.sum(axis=1), 1)[:, None]
        shift += (diff.sum(axis=1) / cnt)[:, None, :]
    d, _ = model.tree.query((p_tool + shift).reshape(-1, 3), k=1, distance_upper_bound=0.005)
    score = np.isfinite(d).reshape(H, n).mean(axis=1)
    aligned = Ts.copy()
    aligned[:, :3, 3] -= np.einsum("hij,hj->hi", R, shift[:, 0])
    if free_space is not None:
        score = score - free_space.violations(aligned, model)
    return [(aligned[h], float(score[h])) for h in range(H)]


def _n_coarse(scores: Array, config: RegistrationConfig) -> int:
    """How many of the prescores (descending, (H,)) get the coarse ICP: those within
    ``prescore_margin`` of the best, at least one and at most ``coarse_candidates``."""
    close = int(np.sum(scores >= scores[0] - config.prescore_margin))
    return int(np.clip(close, 1, config.coarse_candidates))

"""How well a pose explains the observed points: fit metrics, the colour ratio and the pose
cost that ranks the registration's alternatives (module docstring of
:mod:`robot_handover.perception.registration`)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from robot_handover.geometry.transforms import T_inv
from robot_handover.perception.free_space import NearestDepth, free_space_violation, table_penetration
from robot_handover.perception.model_surface import _ModelCache, _subset_model
from robot_handover.signals import RGBDFrame

if TYPE_CHECKING:  # only the type: the settings are read by attribute
    from robot_handover.perception.registration import RegistrationConfig

Array = NDArray[np.float64]


def fit_metrics(source_world: Array, T_world_tool: Array, model: _ModelCache, inlier_m: float) -> tuple[float, float]:
    """Fitness and inlier RMSE [m] of observed points against the model surface at a pose.

    The distance of a point to the surface is its point-to-plane distance to the nearest
    surface sample (the samples are a few mm apart, so the plain nearest-sample distance
    would overstate it); a point is an inlier when that distance is below ``inlier_m`` and
    the nearest sample is within ``inlier_m`` + 5 mm.
    """
    R, t = T_world_tool[:3, :3], T_world_tool[:3, 3]
    p = (source_world - t) @ R
    d_nn, j = model.tree.query(p, k=1, distance_upper_bound=inlier_m + 0.005)
    found = np.isfinite(d_nn)
    if not found.any():
        return 0.0, float("inf")
    jj = j[found]
    d_pp = np.abs(np.sum((p[found] - model.points[jj]) * model.normals[jj], axis=1))
    inl = d_pp < inlier_m
    fitness = float(inl.sum()) / len(p)
    rmse = float(np.sqrt(np.mean(d_pp[inl] ** 2))) if inl.any() else float("inf")
    return fitness, rmse


def colour_ratio(colours: Array, groups: NDArray[np.int64]) -> float:
    """Within-group over total sum of squared colour deviations of observed points.

    Args:
        colours: (N, 3) observed RGB in [0, 1].
        groups: (N,) colour group of the model part each point lands on (-1: none; ignored).
    Returns:
        The ratio in [0, 1]; NaN when fewer than two groups are hit or the colours do not vary.
    """
    m = groups >= 0
    c, g = colours[m], groups[m]
    if len(c) < 10 or len(np.unique(g)) < 2:
        return float("nan")
    total = float(((c - c.mean(axis=0)) ** 2).sum())
    if total <= 1e-9:
        return float("nan")
    within = 0.0
    for k in np.unique(g):
        ck = c[g == k]
        within += float(((ck - ck.mean(axis=0)) ** 2).sum())
    return within / total


@dataclass(frozen=True)
class PoseCost:
    """Terms of the pose cost (module docstring of :mod:`robot_handover.perception.registration`) of
    one pose; ``total`` is their weighted sum."""

    residual: float
    free_space: float
    penetration: float
    colour: float
    total: float


def pose_cost(
    T_world_tool: Array, source_world: Array, source_rgb: Array | None, model: _ModelCache, frame: RGBDFrame,
    plane_world: Array | None, config: RegistrationConfig, free_space_points: int | None = None,
    nearest: NearestDepth | None = None,
) -> PoseCost:
    """The pose cost of ``T_world_tool`` (4, 4) for observed points (N, 3) [m] with colours (N, 3) in [0, 1]."""
    tau = config.inlier_distance_m
    R, t = T_world_tool[:3, :3], T_world_tool[:3, 3]
    p = (source_world - t) @ R
    d_nn, j = model.tree.query(p, k=1, distance_upper_bound=tau + 0.005)
    found = np.isfinite(d_nn)
    jj = np.where(found, j, 0)
    d_pp = np.abs(np.sum((p - model.points[jj]) * model.normals[jj], axis=1))
    residual = float(np.mean(np.where(found, np.minimum(d_pp, tau), tau))) / tau
    mc_fs = model
    if free_space_points is not None and free_space_points < len(model.points):
        mc_fs = _subset_model(model, free_space_points)
    fsv = free_space_violation(T_world_tool, mc_fs, frame, config.free_space_tolerance_m, nearest=nearest)
    pen = max(0.0, table_penetration(T_world_tool, model, plane_world) - config.max_penetration_m) / max(
        config.max_penetration_m, 1e-6)
    col = float("nan")
    if model.n_colour_groups >= 2 and source_rgb is not None:
        g = model.colour_group[jj[found]]
        col = colour_ratio(source_rgb[found], g)
        # Points on one colour group alone: the grouping explains no colour difference.
        col = 1.0 if not np.isfinite(col) else col
        # Chromaticity agreement with the part colours (white light keeps chromaticity).
        known = g >= 0
        if known.any():
            rgb = source_rgb[found][known]
            chroma = rgb / np.maximum(rgb.sum(axis=1, keepdims=True), 1e-6)
            dc = np.abs(chroma - model.group_chroma[g[known]]).sum(axis=1)
            col += float(np.mean(np.minimum(dc, config.chroma_scale))) / config.chroma_scale
    total = residual + fsv + pen + (config.colour_weight * col if np.isfinite(col) else 0.0)
    return PoseCost(residual, fsv, pen, col, total)


def same_surface(T_a: Array, T_b: Array, model: _ModelCache, tol_m: float, n: int = 300) -> bool:
    """True when poses ``T_a`` and ``T_b`` (4, 4) put the model's surface in the same place: the
    first ``n`` surface samples moved by T_b⁻¹ T_a stay within ``tol_m`` of the surface (95th
    percentile) — equal poses, or poses that differ by an exact shape symmetry."""
    D = T_inv(T_b) @ T_a
    q = model.points[:n] @ D[:3, :3].T + D[:3, 3]
    d, _ = model.tree.query(q, k=1)
    return bool(np.percentile(d, 95) < tol_m)

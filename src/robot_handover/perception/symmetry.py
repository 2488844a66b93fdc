"""Symmetries of a tool's shape and pose errors modulo them.

A camera cannot tell apart two poses of a symmetric tool that put its surface in
the same place (a screwdriver turned about its shaft, a plain ruler turned over),
so pose errors are reported modulo the tool's shape symmetries. The symmetries are
found from the mesh: a rotation about a tool-frame axis through the centre ``c`` of
the tool's axis-aligned bounding box is a symmetry when the moved surface samples
stay within ``tol_m`` of the surface (95th percentile; the default 2.5 mm is about
2σ of the depth noise at 0.7 m, below which the camera cannot tell the two poses
apart). Tested: rotations about each axis in ``step_deg`` steps (all passing =
continuous symmetry), n-fold orders, and the half-turns about the other two axes.

The centre matters: the tool frame of a scanned mesh (Workshop Tools) is often at
one end of the tool, and a half-turn about an axis through that end is no symmetry
even when the shape has one. A symmetry is therefore a rigid transform of the tool
frame, ``S = [[R, c − R c], [0, 1]]`` (4, 4), and two poses are equivalent when
``T_a = T_b · S``.

:func:`near_symmetries` lists the rotations about the centre that move the surface
by more than the symmetry tolerance but little (a spoon turned upside down, a
wrench flipped over): the alternatives a registration must rule out explicitly,
since a partial view fits them almost as well.
"""

from __future__ import annotations

import weakref

import numpy as np
import open3d as o3d
from numpy.typing import NDArray

from robot_handover.geometry.transforms import R_from_axis_angle, angle_between_rotations
from robot_handover.tools.model import ToolModel

Array = NDArray[np.float64]

_SYM_CACHE: "weakref.WeakKeyDictionary[ToolModel, tuple[Array, ...]]" = weakref.WeakKeyDictionary()


def _distance_scene(model: ToolModel) -> o3d.t.geometry.RaycastingScene:
    mesh = model.mesh()
    scene = o3d.t.geometry.RaycastingScene()
    scene.add_triangles(
        o3d.core.Tensor(np.asarray(mesh.vertices, np.float32)), o3d.core.Tensor(np.asarray(mesh.faces, np.uint32))
    )
    return scene


def surface_distance(model: ToolModel, points_tool: Array) -> Array:
    """Unsigned distance (N,) [m] of tool-frame points (N, 3) to the model's surface."""
    scene = _distance_scene(model)
    return scene.compute_distance(o3d.core.Tensor(np.asarray(points_tool, np.float32))).numpy().astype(float)


def bbox_centre(model: ToolModel) -> Array:
    """Centre (3,) [m] of the model's axis-aligned bounding box in the tool frame."""
    b = np.asarray(model.bounds_m(), float)
    return 0.5 * (b[0] + b[1])


def about_point(R: Array, c: Array) -> Array:
    """The rigid transform (4, 4) rotating by ``R`` (3, 3) about the point ``c`` (3,)."""
    S = np.eye(4)
    S[:3, :3] = R
    S[:3, 3] = np.asarray(c, float) - R @ np.asarray(c, float)
    return S


def symmetry_residual(model: ToolModel, S: Array, n_points: int = 1500) -> float:
    """95th percentile [m] of the distance of the surface samples moved by ``S`` (4, 4) to the surface."""
    scene = _distance_scene(model)
    pts, _ = model.sample_surface(n_points, seed=0)
    q = pts @ S[:3, :3].T + S[:3, 3]
    return float(np.percentile(scene.compute_distance(o3d.core.Tensor(q.astype(np.float32))).numpy(), 95))


class _SurfaceResidual:
    """95th percentile [m] of the distance to the model's surface of its ``n_points`` surface
    samples (seed 0) rotated by ``R`` (3, 3) about the bounding-box centre: ``residual(R)``."""

    def __init__(self, model: ToolModel, n_points: int) -> None:
        self.scene = _distance_scene(model)
        self.pts, _ = model.sample_surface(n_points, seed=0)
        self.centre = bbox_centre(model)

    def __call__(self, R: Array) -> float:
        c = self.centre
        q = (self.pts - c) @ R.T + c
        d = self.scene.compute_distance(o3d.core.Tensor(q.astype(np.float32))).numpy()
        return float(np.percentile(d, 95))


def _fold_order(residual: _SurfaceResidual, axis: Array, tol_m: float) -> int:
    """The n-fold order (8, 6, 4, 3, 2 or 1) of the shape about ``axis`` (3,).

    Every rotation of the order must pass (residual below ``tol_m``); of the passing orders
    the largest nearly exact one (residual below a third of the tolerance), else the one with
    the smallest residual (a hexagon turned by 45° may pass a loose tolerance; turned by 60°
    it is exact).
    """
    res = {}
    for order in (8, 6, 4, 3, 2):
        r = max(residual(R_from_axis_angle(axis, 2 * np.pi * i / order)) for i in range(1, order))
        if r < tol_m:
            res[order] = r
    exact = [o for o, r in res.items() if r < tol_m / 3]
    return max(exact) if exact else (min(res, key=res.get) if res else 1)


def _rotations_about(residual: _SurfaceResidual, axis: Array, angles: Array, tol_m: float,
                     continuous_tol_m: float) -> list[Array]:
    """The rotations (3, 3) about ``axis`` (3,) that keep the shape: every 1° when each of
    ``angles`` [rad] passes ``continuous_tol_m`` (a continuous symmetry; every third angle is
    tried first), else the n rotations of its n-fold order (octagonal or hexagonal handles,
    flat blades)."""
    if all(residual(R_from_axis_angle(axis, a)) < continuous_tol_m for a in angles[::3]) and all(
        residual(R_from_axis_angle(axis, a)) < continuous_tol_m for a in angles
    ):
        return [R_from_axis_angle(axis, a) for a in np.deg2rad(np.arange(0.0, 360.0, 1.0))]
    order = _fold_order(residual, axis, tol_m)
    return [R_from_axis_angle(axis, 2 * np.pi * i / order) for i in range(order)]


def _distinct_products(rotations: list[Array], flips: list[Array]) -> list[Array]:
    """The distinct products R F (3, 3) of the axis group and the half-turns (a flip can map one
    rotation of the axis group onto another), deduplicated on all of them at once: the
    pairwise allclose over ~1,400 rotations of a round handle took seconds."""
    cand = np.array([R @ F for F in flips for R in rotations])
    keep: list[int] = []
    for i in range(len(cand)):
        if not keep or np.min(np.max(np.abs(cand[keep] - cand[i]), axis=(1, 2))) > 1e-6:
            keep.append(i)
    return [cand[i] for i in keep]


def tool_symmetries(
    model: ToolModel, tol_m: float = 0.0025, continuous_tol_m: float = 0.0015, step_deg: float = 10.0,
    n_points: int = 1500,
) -> tuple[Array, ...]:
    """Rigid transforms (4, 4) S (identity first) with the shape unchanged: ``T_tool_tool'``.

    Every S rotates about the bounding-box centre (see the module docstring). The
    symmetry axis is the tool-frame axis (x, y or z) with the highest rotational order:
    continuous (returned as rotations every 1°) or n-fold (its n rotations); combined
    with the half-turns about the other two axes that pass.
    """
    if model in _SYM_CACHE:
        return _SYM_CACHE[model]
    residual = _SurfaceResidual(model, n_points)
    angles = np.deg2rad(np.arange(step_deg, 360.0, step_deg))
    best_axis, best_rot = 0, [np.eye(3)]
    for k, axis in enumerate(np.eye(3)):
        rot = _rotations_about(residual, axis, angles, tol_m, continuous_tol_m)
        if len(rot) > len(best_rot):
            best_axis, best_rot = k, rot
    flips = [np.eye(3)]
    for k, axis in enumerate(np.eye(3)):
        if k != best_axis:
            R = R_from_axis_angle(axis, np.pi)
            if residual(R) < tol_m:
                flips.append(R)
    result = tuple(about_point(R, residual.centre) for R in _distinct_products(best_rot, flips))
    _SYM_CACHE[model] = result
    return result


def near_symmetries(
    model: ToolModel, axes_tool: Array, max_residual_m: float = 0.015, exact_tol_m: float = 0.0025,
    quarter_turns: bool = False, n_points: int = 1500,
) -> tuple[Array, ...]:
    """Rotations (4, 4) about the bounding-box centre that nearly keep the shape.

    Tried: the half-turns about each column of ``axes_tool`` (3, 3) (the model's
    principal axes, tool frame) and, with ``quarter_turns``, the ±90° turns about its
    third (minor) axis — for compact tools whose two major extents are similar. Kept:
    those whose moved surface stays within ``max_residual_m`` (95th percentile) but
    not within ``exact_tol_m`` (an exact symmetry needs no decision).
    """
    scene = _distance_scene(model)
    pts, _ = model.sample_surface(n_points, seed=0)
    c = bbox_centre(model)
    A = np.asarray(axes_tool, float)
    cands = [R_from_axis_angle(A[:, k], np.pi) for k in range(3)]
    if quarter_turns:
        cands += [R_from_axis_angle(A[:, 2], s * np.pi / 2) for s in (1.0, -1.0)]
    out = []
    for R in cands:
        q = (pts - c) @ R.T + c
        r = float(np.percentile(scene.compute_distance(o3d.core.Tensor(q.astype(np.float32))).numpy(), 95))
        if exact_tol_m <= r < max_residual_m:
            out.append(about_point(R, c))
    return tuple(out)


def distinct_symmetries(symmetries: tuple[Array, ...], min_angle_rad: float) -> tuple[Array, ...]:
    """The symmetries (4, 4) of :func:`tool_symmetries` thinned so that every rotation kept is
    at least ``min_angle_rad`` [rad] from the ones kept before it, in order of their rotation
    angle (the identity first): the distinct frames a located pose stands for."""
    order = sorted(symmetries, key=lambda S: float(angle_between_rotations(np.eye(3), _as_transform(S)[:3, :3])))
    kept: list[Array] = []
    for S in order:
        R = _as_transform(S)[:3, :3]
        if all(angle_between_rotations(_as_transform(K)[:3, :3], R) >= min_angle_rad - 1e-9 for K in kept):
            kept.append(_as_transform(S))
    return tuple(kept)


def _as_transform(S: Array) -> Array:
    S = np.asarray(S, float)
    if S.shape == (4, 4):
        return S
    if S.shape == (3, 3):
        return about_point(S, np.zeros(3))
    raise ValueError(f"a symmetry must be a (3, 3) rotation or a (4, 4) transform, got shape {S.shape}")


def pose_error(
    T_est: Array, T_true: Array, symmetries: tuple[Array, ...] = (np.eye(4),)
) -> tuple[float, float]:
    """Translation [m] and rotation [rad] error of T_est against T_true modulo the symmetries.

    ``symmetries`` are (4, 4) transforms of the tool frame (:func:`tool_symmetries`) or
    (3, 3) rotations about the tool-frame origin. The equivalent true pose is
    ``T_true · S``; the S with the smallest rotation error is taken (ties: the smallest
    translation error), and the translation error is the distance of the origins of
    ``T_est`` and ``T_true · S``.
    """
    T_est, T_true = np.asarray(T_est, float), np.asarray(T_true, float)
    errors = []
    for S in symmetries:
        Tt = T_true @ _as_transform(S)
        dr = float(angle_between_rotations(T_est[:3, :3], Tt[:3, :3]))
        errors.append((round(dr, 9), float(np.linalg.norm(T_est[:3, 3] - Tt[:3, 3])), dr))
    _, dt, dr = min(errors)
    return dt, dr


def describe_symmetries(symmetries: tuple[Array, ...]) -> str:
    """A short text for a symmetry set of :func:`tool_symmetries`: e.g. "8-fold about x + half-turn"."""
    if len(symmetries) == 1:
        return "none"
    best = ""
    rots = [_as_transform(S)[:3, :3] for S in symmetries]
    for name, axis in zip("xyz", np.eye(3)):
        n = sum(np.allclose(R @ axis, axis, atol=1e-6) for R in rots)
        if n > 1 and (not best or n > best[0]):
            best = (n, name)
    if not best:
        return f"{len(symmetries)} half-turns"
    n, name = best
    base = f"continuous about {name}" if n >= 360 else f"{n}-fold about {name}"
    return base + (" + half-turn" if len(symmetries) > n else "")

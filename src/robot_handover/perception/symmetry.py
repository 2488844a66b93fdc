"""Symmetries of a tool's shape and pose errors modulo them.

A camera cannot tell apart two poses of a symmetric tool that put its surface in
the same place (a screwdriver turned about its shaft), so pose errors are
reported modulo the tool's shape symmetries. The symmetries are found from the
mesh: a rotation S about a tool-frame axis through the origin (the bounding-box
centre) is a symmetry when the rotated surface samples stay within ``tol_m`` of
the surface (95th percentile; the default 2.5 mm is about 2σ of the depth noise at
0.7 m, below which the camera cannot tell the two poses apart). Tested: rotations about x in ``step_deg`` steps
(all of them passing = continuous symmetry about the primary axis) and the
half-turns about y and z.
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


def tool_symmetries(
    model: ToolModel, tol_m: float = 0.0025, continuous_tol_m: float = 0.0015, step_deg: float = 10.0,
    n_points: int = 1500,
) -> tuple[Array, ...]:
    """Rotation matrices (3, 3) S (identity first) with the shape unchanged: R_tool_tool'.

    The symmetry axis is the tool-frame axis (x, y or z) with the highest rotational order:
    continuous (returned as rotations every 1°) or n-fold (its n rotations); combined with
    the half-turns about the other two axes that pass.
    """
    if model in _SYM_CACHE:
        return _SYM_CACHE[model]
    scene = _distance_scene(model)
    pts, _ = model.sample_surface(n_points, seed=0)

    def residual(R: Array) -> float:
        d = scene.compute_distance(o3d.core.Tensor((pts @ R.T).astype(np.float32))).numpy()
        return float(np.percentile(d, 95))

    def is_sym(R: Array, tol: float) -> bool:
        return residual(R) < tol

    angles = np.deg2rad(np.arange(step_deg, 360.0, step_deg))
    best_axis, best_rot = 0, [np.eye(3)]
    for k, axis in enumerate(np.eye(3)):
        if all(is_sym(R_from_axis_angle(axis, a), continuous_tol_m) for a in angles[::3]) and all(
            is_sym(R_from_axis_angle(axis, a), continuous_tol_m) for a in angles
        ):
            rot = [R_from_axis_angle(axis, a) for a in np.deg2rad(np.arange(0.0, 360.0, 1.0))]
        else:
            # n-fold (octagonal or hexagonal handles, flat blades): every rotation of the order
            # must pass; of the passing orders the largest nearly exact one (residual below
            # a third of the tolerance), else the one with the smallest residual (a hexagon
            # turned by 45° may pass a loose tolerance; turned by 60° it is exact).
            res = {}
            for order in (8, 6, 4, 3, 2):
                r = max(residual(R_from_axis_angle(axis, 2 * np.pi * i / order)) for i in range(1, order))
                if r < tol_m:
                    res[order] = r
            exact = [o for o, r in res.items() if r < tol_m / 3]
            order = max(exact) if exact else (min(res, key=res.get) if res else 1)
            rot = [R_from_axis_angle(axis, 2 * np.pi * i / order) for i in range(order)]
        if len(rot) > len(best_rot):
            best_axis, best_rot = k, rot
    flips = [np.eye(3)]
    for k, axis in enumerate(np.eye(3)):
        if k != best_axis:
            R = R_from_axis_angle(axis, np.pi)
            if is_sym(R, tol_m):
                flips.append(R)
    out: list[Array] = []
    for F in flips:
        for R in best_rot:
            S = R @ F
            if not any(np.allclose(S, Q, atol=1e-6) for Q in out):
                out.append(S)
    result = tuple(out)
    _SYM_CACHE[model] = result
    return result


def pose_error(
    T_est: Array, T_true: Array, symmetries: tuple[Array, ...] = (np.eye(3),)
) -> tuple[float, float]:
    """Translation [m] and rotation [rad] error of T_est against T_true modulo the symmetries.

    The symmetry rotations fix the tool-frame origin, so the translation error is the
    distance between the two origins; the rotation error is the smallest geodesic angle
    between R_est and R_true · S over S.
    """
    dt = float(np.linalg.norm(T_est[:3, 3] - T_true[:3, 3]))
    R_e, R_t = T_est[:3, :3], T_true[:3, :3]
    dr = min(angle_between_rotations(R_e, R_t @ S) for S in symmetries)
    return dt, float(dr)


def describe_symmetries(symmetries: tuple[Array, ...]) -> str:
    """A short text for a symmetry set of :func:`tool_symmetries`: e.g. "8-fold about x + half-turn"."""
    if len(symmetries) == 1:
        return "none"
    best = ""
    for name, axis in zip("xyz", np.eye(3)):
        n = sum(np.allclose(S @ axis, axis, atol=1e-6) for S in symmetries)
        if n > 1 and (not best or n > best[0]):
            best = (n, name)
    if not best:
        return f"{len(symmetries)} half-turns"
    n, name = best
    base = f"continuous about {name}" if n >= 360 else f"{n}-fold about {name}"
    return base + (" + half-turn" if len(symmetries) > n else "")

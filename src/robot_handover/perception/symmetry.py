"""Symmetries of a tool's shape and pose errors modulo them.

A camera cannot tell apart two poses of a symmetric tool that put its surface in
the same place (a screwdriver turned about its shaft), so pose errors are
reported modulo the tool's shape symmetries. The symmetries are found from the
mesh: a rotation S about a tool-frame axis through the origin (the bounding-box
centre) is a symmetry when the rotated surface samples stay within ``tol_m`` of
the surface (95th percentile). Tested: rotations about x in ``step_deg`` steps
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


def tool_symmetries(model: ToolModel, tol_m: float = 0.0015, step_deg: float = 10.0, n_points: int = 1500) -> tuple[Array, ...]:
    """Rotation matrices (3, 3) S (identity first) with the shape unchanged: R_tool_tool'.

    A continuous symmetry about x is returned as rotations every 1°.
    """
    if model in _SYM_CACHE:
        return _SYM_CACHE[model]
    scene = _distance_scene(model)
    pts, _ = model.sample_surface(n_points, seed=0)

    def is_sym(R: Array) -> bool:
        d = scene.compute_distance(o3d.core.Tensor((pts @ R.T).astype(np.float32))).numpy()
        return float(np.percentile(d, 95)) < tol_m

    ex, ey, ez = np.eye(3)
    angles = np.deg2rad(np.arange(step_deg, 360.0, step_deg))
    about_x = [a for a in angles if is_sym(R_from_axis_angle(ex, a))]
    flips = [np.eye(3)]
    for axis in (ey, ez):
        R = R_from_axis_angle(axis, np.pi)
        if is_sym(R):
            flips.append(R)
    if len(about_x) == len(angles):
        rx = [R_from_axis_angle(ex, a) for a in np.deg2rad(np.arange(0.0, 360.0, 1.0))]
    else:
        rx = [np.eye(3)] + [R_from_axis_angle(ex, a) for a in about_x]
    out: list[Array] = []
    for F in flips:
        for R in rx:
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

"""A tool's adjusted frame (paper 000 §II-D1): the tool re-expressed with its primary axis
along x. Pure tool geometry: the planners read the primary axis off it, and the simulated
cell lays a tool on the table in this frame (its resting pose)."""

from __future__ import annotations

import functools
from dataclasses import replace

import numpy as np
from numpy.typing import NDArray

from robot_handover.geometry import make_T
from robot_handover.geometry.bbox import min_volume_obb
from robot_handover.tools.model import ToolModel

Array = NDArray[np.float64]

#: Surface samples used to tell the handle's side of the primary axis from the rest [-].
VIEW_SAMPLES = 2000


@functools.lru_cache(maxsize=64)
def adjusted_tool_view(tool: ToolModel) -> tuple[ToolModel, Array]:
    """The tool re-expressed in its adjusted frame (000 §II-D1), for rules that read the
    primary axis off the tool frame's x (``grasp_topdown``, ``handle_first``) and for the
    tool's resting pose on the table.

    The frame ``view``: x along the longest edge of the whole tool's minimum-volume
    bounding box (:func:`min_volume_obb` of its hull), pointing from the handle toward the
    rest of the tool; z the tool frame's z made orthogonal to x (the side that is up when
    the tool rests z-up, as the cell places it), or the box's shortest edge when x is
    along the tool's z; for a tool not modelled here (a Workshop or other mesh file) its
    most probable resting pose instead (:func:`resting_up`: z its up, x the box's edge
    projected on the table), so that the view laid on the table is the tool at rest; origin
    at the box centre. For a procedural tool (x already the
    primary axis) this is the tool frame up to the origin; for a Workshop Tools mesh, whose
    tool frame is the file's frame (the hammer's long axis is its y), it is not.

    Returns:
        (the view: the same parts, mass, COM, inertia and human grasp frame expressed in
        ``view``; ``T_tool_view`` (4, 4)). A pose of the view is a pose of the tool by
        ``T_world_tool = T_world_view T_tool_view^-1``.
    """
    V = np.asarray(tool.mesh().convex_hull.vertices, float)
    box = min_volume_obb(V)
    x = box.axes[:, 0].copy()
    P, idx = tool.sample_surface(VIEW_SAMPLES, seed=0)
    hmask = np.isin(idx, [i for i, p in enumerate(tool.parts) if p.role == "handle"])
    if hmask.any() and (~hmask).any() and np.dot(P[~hmask].mean(axis=0) - P[hmask].mean(axis=0), x) < 0:
        x = -x
    z = np.array([0.0, 0.0, 1.0]) - x[2] * x
    if np.linalg.norm(z) < 0.3:
        z = box.axes[:, 2] - np.dot(box.axes[:, 2], x) * x
    z /= np.linalg.norm(z)
    if tool.source != "procedural":
        up = resting_up(tool, x)
        if up is not None:
            # The resting pose itself: z its up, x the primary axis as it lies (a screwdriver
            # resting on its handle and its tip has its axis a few degrees off level).
            z = up
            x = x - np.dot(x, z) * z
            x /= np.linalg.norm(x)
    T_tool_view = make_T(np.column_stack([x, np.cross(z, x), z]), box.center_m)
    return _re_expressed(tool, np.linalg.inv(T_tool_view)), T_tool_view


def resting_up(tool: ToolModel, x_tool: Array) -> Array | None:
    """The tool frame's direction (3,) that points up when the tool lies as it most
    likely comes to rest on a table: the most probable stable pose of its convex hull about
    its centre of mass (``trimesh.poses.compute_stable_poses``, deterministic), of two
    equally likely ones (a tool's two flat sides) the one nearer the tool frame's z; None
    when that pose stands the primary axis ``x_tool`` (3,) up (more than 60 deg from level).

    A scanned mesh's file frame says nothing of how the tool lies: the Workshop hammer,
    hacksaw, ruler and adjustable wrench in theirs stand on an edge that a person never
    leaves them on (the ruler on its 1 mm edge); procedural tools are modelled lying.
    """
    import trimesh

    hull = tool.mesh().convex_hull
    T, prob = trimesh.poses.compute_stable_poses(hull, center_mass=np.asarray(tool.com_tool_m, float),
                                                 sigma=0.0, n_samples=1, threshold=0.0)
    if len(prob) == 0:
        return None
    ups = [np.asarray(Ti[:3, :3], float).T @ np.array([0.0, 0.0, 1.0]) for Ti in T]
    best = [u for u, p in zip(ups, prob) if p >= prob[0] - 1e-6]
    up = max(best, key=lambda u: float(u[2]))
    if abs(float(np.dot(up, x_tool))) > np.cos(np.deg2rad(30.0)):
        return None
    return up / np.linalg.norm(up)


def _re_expressed(tool: ToolModel, T_view_tool: Array) -> ToolModel:
    """``tool`` with its parts, COM, inertia and human grasp frame in the frame ``view``."""
    R = T_view_tool[:3, :3]
    parts = []
    for p in tool.parts:
        m = p.mesh.copy()
        m.apply_transform(T_view_tool)
        parts.append(replace(p, mesh=m))
    hg = None if tool.T_tool_humangrasp is None else T_view_tool @ np.asarray(tool.T_tool_humangrasp, float)
    return replace(tool, parts=tuple(parts), com_tool_m=R @ np.asarray(tool.com_tool_m, float) + T_view_tool[:3, 3],
                   inertia_com_kgm2=R @ np.asarray(tool.inertia_com_kgm2, float) @ R.T, T_tool_humangrasp=hg)

"""The presented orientations and the tool placed at the handover location: the candidates'
deviation levels (the exact use orientations, then rotations about the world axes by
growing angles) and the tool pose with its handle centre at the location, raised to clear
the table (:mod:`robot_handover.planning.presentation`)."""

from __future__ import annotations

import functools

import numpy as np
from numpy.typing import NDArray

from robot_handover.geometry import R_from_axis_angle, make_T
from robot_handover.planning.presentation.config import PresentationConfig
from robot_handover.tools.model import ToolModel

Array = NDArray[np.float64]


@functools.lru_cache(maxsize=64)
def _hull_and_handle(tool: ToolModel) -> tuple[Array, Array]:
    """The tool's hull vertices (N, 3) and handle centre (3,) in the tool frame (cached: a
    tool model is immutable)."""
    return np.asarray(tool.mesh().convex_hull.vertices, float), handle_centre_tool(tool)


def handle_centre_tool(tool: ToolModel) -> Array:
    """Centre (3,) [m, tool frame] of the handle's bounding box (where the receiver's palm
    closes); the tool's bounding-box centre when it has no handle part."""
    hs = tool.parts_with_role("handle")
    V = np.concatenate([np.asarray(p.mesh.vertices) for p in (hs or tool.parts)])
    return 0.5 * (V.min(axis=0) + V.max(axis=0))


def _deviation_levels(R_use: Array, cfg: PresentationConfig):
    """Yield (deviation [rad], [(candidate index, R), ...]): first the exact candidates, then
    their rotations about the world x, y, z axes by growing multiples of the step."""
    yield 0.0, [(k, R) for k, R in enumerate(R_use)]
    n = int(round(cfg.max_deviation_rad / cfg.deviation_step_rad))
    for i in range(1, n + 1):
        a = i * cfg.deviation_step_rad
        level = []
        for k, R in enumerate(R_use):
            for axis in ((0, 0, 1), (1, 0, 0), (0, 1, 0)):
                for sgn in (1.0, -1.0):
                    level.append((k, R_from_axis_angle(axis, sgn * a) @ R))
        yield a, level


def place_tool(tool: ToolModel, R_world_tool: Array, p_world_handover: Array, table_height_m: float,
               cfg: PresentationConfig = PresentationConfig(), hull_tool: Array | None = None,
               c_tool_handle: Array | None = None) -> Array:
    """Tool pose (4, 4) with orientation ``R_world_tool`` and the handle centre at the
    handover location, raised until the lowest point clears the table. ``hull_tool``
    (N, 3) and ``c_tool_handle`` (3,) may be passed precomputed."""
    c = handle_centre_tool(tool) if c_tool_handle is None else c_tool_handle
    H = np.asarray(tool.mesh().convex_hull.vertices) if hull_tool is None else hull_tool
    p = np.asarray(p_world_handover, float) - R_world_tool @ c
    V = H @ R_world_tool.T + p
    low = float(V[:, 2].min())
    floor = table_height_m + cfg.table_clearance_m
    if low < floor:
        p = p + np.array([0.0, 0.0, floor - low])
    return make_T(R_world_tool, p)

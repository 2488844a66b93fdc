"""Point clouds of a tool's surface for learning and substitution (layer 4)."""

from __future__ import annotations

import numpy as np
import trimesh
from numpy.typing import NDArray

from robot_handover.tools.model import ToolModel

Array = NDArray[np.float64]

#: Fewest surface points a tool cloud may have for learning or substitution.
MIN_TOOL_POINTS = 100


def tool_cloud(tool: ToolModel, n: int = 2000, seed: int = 0) -> tuple[Array, NDArray[np.int64]]:
    """Sample the tool's surface: points (n, 3) [m, tool frame] and part indices (n,).

    Raises:
        ValueError: the tool's mesh is too small to sample (fewer than 4 vertices or no
            area), or ``n`` < MIN_TOOL_POINTS.
    """
    if n < MIN_TOOL_POINTS:
        raise ValueError(f"a tool cloud needs at least {MIN_TOOL_POINTS} points, asked for {n}")
    n_vert = sum(len(p.mesh.vertices) for p in tool.parts)
    area = sum(float(p.mesh.area) for p in tool.parts)
    if n_vert < 4 or area <= 0:
        raise ValueError(
            f"tool {tool.name!r} mesh has {n_vert} vertices and area {area:.3g} m^2: too few points "
            f"for a surface (need >= 4 vertices and positive area)"
        )
    return tool.sample_surface(n, seed=seed)


def functional_cloud(tool: ToolModel, n: int = 1000, seed: int = 0) -> Array:
    """A dense sample (n, 3) [m, tool frame] of the tool's functional part(s) alone
    (area-weighted over those parts); an empty (0, 3) array when no part has the role
    "functional". The local alignment registers functional parts, and a small working end
    gets only a few dozen points of a whole-tool sample."""
    parts = [p for p in tool.parts if p.role == "functional" and float(p.mesh.area) > 0]
    if not parts:
        return np.zeros((0, 3))
    rng = np.random.default_rng(seed)
    areas = np.array([float(p.mesh.area) for p in parts])
    counts = rng.multinomial(n, areas / areas.sum())
    out = [
        np.asarray(trimesh.sample.sample_surface(p.mesh, int(c), seed=int(rng.integers(2**31)))[0], dtype=float)
        for p, c in zip(parts, counts)
        if c > 0
    ]
    return np.concatenate(out)


__all__ = ["MIN_TOOL_POINTS", "functional_cloud", "tool_cloud"]

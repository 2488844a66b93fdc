"""The tool as data: labelled parts, mass, inertia, frames (layer 2).

Frame convention: every array of a :class:`ToolModel` is expressed in the tool's
own frame ``tool`` [m]. For procedural tools the tool frame has x along the
primary axis pointing from the handle toward the functional end, z up when the
tool lies in its resting pose on a table, origin at the bounding-box centre.
For a tool loaded from a file the tool frame is the file's own frame converted
to metres, so points can be compared with the source data.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import trimesh
from numpy.typing import NDArray

#: Part names with a meaning to the planners. Other names are allowed (e.g. "neck").
HANDLE = "handle"
FUNCTIONAL = "functional"


@dataclass(frozen=True, eq=False)
class ToolPart:
    """One labelled part of a tool.

    Attributes:
        name: label, e.g. ``"handle"``, ``"functional"``, ``"neck"``.
        mesh: the part's surface in the tool frame [m] (watertight when possible).
        hazardous: True when this part can hurt a person (blade, tip, saw teeth):
            the safe strategies keep it pointing away from the receiver.
        role: "handle" (where a person holds it), "functional" (the working end),
            or "other"; planners use ``role``, ``name`` is free text.
    """

    name: str
    mesh: trimesh.Trimesh
    hazardous: bool = False
    role: str = "other"


@dataclass(frozen=True, eq=False)
class ToolModel:
    """A tool: labelled parts in the tool frame, mass properties and known frames.

    Attributes:
        name: identifier, e.g. ``"screwdriver"``.
        parts: the labelled parts; together they make the whole tool.
        mass_kg: total mass [kg].
        com_tool_m: centre of mass in the tool frame (3,) [m].
        inertia_com_kgm2: inertia about the COM, axes of the tool frame (3, 3) [kg m^2].
        T_tool_humangrasp: where a person would intuitively hold the tool (4, 4), or None.
        friction: sliding friction coefficient of the tool's surface against rubber pads.
        source: where the model came from ("procedural", a file path, ...).
        rgba: display colour per part name (optional).
    """

    name: str
    parts: tuple[ToolPart, ...]
    mass_kg: float
    com_tool_m: NDArray[np.float64]
    inertia_com_kgm2: NDArray[np.float64]
    T_tool_humangrasp: NDArray[np.float64] | None = None
    friction: float = 0.9
    source: str = "procedural"
    rgba: dict[str, tuple[float, float, float, float]] = field(default_factory=dict)

    def part(self, name: str) -> ToolPart:
        """The part called ``name``; KeyError lists the known part names.

        When no part has that name and ``name`` is a role ("handle" or
        "functional"), the first part with that role is returned, so
        ``tool.part(FUNCTIONAL)`` finds a working end called "blade" or "head".
        """
        for p in self.parts:
            if p.name == name:
                return p
        for p in self.parts:
            if name in (HANDLE, FUNCTIONAL) and p.role == name:
                return p
        raise KeyError(f"tool {self.name!r} has no part {name!r}; parts: {[p.name for p in self.parts]}")

    def parts_with_role(self, role: str) -> tuple[ToolPart, ...]:
        """All parts whose ``role`` is ``role`` ("handle", "functional", "other")."""
        return tuple(p for p in self.parts if p.role == role)

    def mesh(self) -> trimesh.Trimesh:
        """All parts concatenated into one mesh in the tool frame [m]."""
        return trimesh.util.concatenate([p.mesh for p in self.parts])

    def bounds_m(self) -> NDArray[np.float64]:
        """Axis-aligned bounds in the tool frame, (2, 3): [min, max] [m]."""
        return self.mesh().bounds

    def sample_surface(self, n: int, seed: int = 0) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
        """``n`` points on the surface, area-weighted, and the index of the part each lies on.

        Returns:
            points (n, 3) in the tool frame [m]; part_index (n,) into ``parts``.
        """
        rng = np.random.default_rng(seed)
        areas = np.array([p.mesh.area for p in self.parts])
        counts = rng.multinomial(n, areas / areas.sum())
        pts, idx = [], []
        for i, (p, c) in enumerate(zip(self.parts, counts)):
            if c == 0:
                continue
            s, _ = trimesh.sample.sample_surface(p.mesh, int(c), seed=int(rng.integers(2**31)))
            pts.append(np.asarray(s, dtype=float))
            idx.append(np.full(int(c), i, dtype=np.int64))
        return np.concatenate(pts), np.concatenate(idx)

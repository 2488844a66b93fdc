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

from robot_handover.tools.designated import check_designated_tasks

#: Part names with a meaning to the planners. Other names are allowed (e.g. "neck").
HANDLE = "handle"
FUNCTIONAL = "functional"
#: The roles a part may have.
ROLES = ("handle", "functional", "other")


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

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise ValueError(f"a tool part needs a non-empty name, got {self.name!r}")
        if self.role not in ROLES:
            raise ValueError(f"part {self.name!r} has role {self.role!r}; expected one of {ROLES}")
        if not isinstance(self.mesh, trimesh.Trimesh) or len(self.mesh.faces) == 0:
            raise ValueError(f"part {self.name!r} needs a trimesh.Trimesh with at least one face, "
                             f"got {type(self.mesh).__name__}")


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
        info: how the model was made, for the record (e.g. ``mass_source``:
            "given", "measured", "mesh volume" or "convex hull volume"; the repairs made;
            an inferred part split and its confidence).
        designated_tasks: the tasks the tool is made for (paper 000's level I), each a task
            name of :data:`~robot_handover.tools.designated.TASK_NAMES`; empty when its
            kind is not known (see :mod:`robot_handover.tools.designated`).

    Raises:
        ValueError: no parts, a part that is not a :class:`ToolPart`, a mass that is not
            positive and finite, a COM that is not a finite (3,), an inertia that is not a
            finite positive-definite (3, 3), a grasp frame that is not (4, 4), or a
            friction that is not positive, or an unknown designated task (the field and
            its value named).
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
    info: dict = field(default_factory=dict)
    designated_tasks: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        who = f"tool {self.name!r}"
        object.__setattr__(self, "designated_tasks", check_designated_tasks(self.designated_tasks, who))
        if not self.parts:
            raise ValueError(f"{who} needs at least one part")
        bad = [type(p).__name__ for p in self.parts if not isinstance(p, ToolPart)]
        if bad:
            raise ValueError(f"{who}: parts must be ToolPart objects, got {bad}")
        m = self.mass_kg
        if not (isinstance(m, (int, float, np.floating)) and np.isfinite(m) and m > 0):
            raise ValueError(f"{who}: mass_kg must be a positive finite number [kg], got {m!r}")
        com = np.asarray(self.com_tool_m, dtype=float)
        if com.shape != (3,) or not np.all(np.isfinite(com)):
            raise ValueError(f"{who}: com_tool_m must be a finite (3,) [m], got {com.tolist()}")
        inertia = np.asarray(self.inertia_com_kgm2, dtype=float)
        if inertia.shape != (3, 3) or not np.all(np.isfinite(inertia)):
            raise ValueError(f"{who}: inertia_com_kgm2 must be a finite (3, 3) [kg m^2], got shape {inertia.shape}")
        if not np.allclose(inertia, inertia.T, rtol=1e-6, atol=1e-12) or np.linalg.eigvalsh(inertia).min() <= 0:
            raise ValueError(f"{who}: inertia_com_kgm2 must be symmetric positive definite, "
                             f"got eigenvalues {np.linalg.eigvalsh(0.5 * (inertia + inertia.T)).tolist()}")
        if self.T_tool_humangrasp is not None and np.asarray(self.T_tool_humangrasp).shape != (4, 4):
            raise ValueError(f"{who}: T_tool_humangrasp must be (4, 4), got shape {np.asarray(self.T_tool_humangrasp).shape}")
        if not (np.isfinite(self.friction) and self.friction > 0):
            raise ValueError(f"{who}: friction must be positive, got {self.friction!r}")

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

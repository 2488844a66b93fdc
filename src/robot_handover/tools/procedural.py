"""Building blocks of the procedural tools (layer 2): materials and colours, convex
pieces (prisms, slabs, hulls) and the assembly of parts into a :class:`ToolModel` with
mass properties from their volumes and densities (parallel-axis theorem).

The conventions (build frame, convex parts, solid-equivalent densities) are those of
:mod:`robot_handover.tools.library`, which builds the tool families from these pieces.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import trimesh
from numpy.typing import ArrayLike, NDArray

from robot_handover.geometry.transforms import R_from_two_axes, make_T
from robot_handover.tools.model import ToolModel, ToolPart

Array = NDArray[np.float64]

#: Material densities [kg/m^3] (engineering handbook values).
STEEL = 7850.0
STAINLESS = 7900.0
WOOD = 700.0  # beech / ash
PLASTIC = 1150.0  # cellulose acetate / polypropylene handles
RUBBER = 1100.0

#: Display colours (r, g, b, a) in [0, 1].
RGBA_WOOD = (0.72, 0.52, 0.32, 1.0)
RGBA_STEEL = (0.70, 0.72, 0.75, 1.0)
RGBA_DARK_STEEL = (0.35, 0.36, 0.38, 1.0)
RGBA_RED = (0.80, 0.12, 0.10, 1.0)
RGBA_YELLOW = (0.95, 0.75, 0.10, 1.0)
RGBA_BLACK = (0.12, 0.12, 0.12, 1.0)
RGBA_BLUE = (0.15, 0.30, 0.75, 1.0)


# --------------------------------------------------------------------------- convex primitives


def _ngon_section(n: int, half_y: float, half_z: float) -> Array:
    """Vertices (n, 2) in (y, z) of an n-gon whose bottom (and, for even n, top) is a flat edge.

    The polygon is a regular n-gon with unit apothem scaled by ``half_y`` in y and
    ``half_z`` in z, so its extent in z is exactly ``[-half_z, half_z]`` when n is
    even; for n divisible by 4 its extent in y is exactly ``[-half_y, half_y]``.
    """
    if n < 3:
        raise ValueError(f"an n-gon needs n >= 3, got {n}")
    theta = -np.pi / 2 + np.pi / n + 2 * np.pi * np.arange(n) / n
    scale = 1.0 / np.cos(np.pi / n)
    return np.column_stack([half_y * np.cos(theta) * scale, half_z * np.sin(theta) * scale])


def _section_at(p_center: ArrayLike, axis: ArrayLike, section_yz: Array) -> Array:
    """Place a 2D section (k, 2) in the plane through ``p_center`` (3,) normal to ``axis`` (3,).

    The section's y is the horizontal direction perpendicular to ``axis``, its z is
    as close to world z as possible (so a flat bottom edge stays horizontal).
    """
    R = R_from_two_axes(axis, [0.0, 0.0, 1.0])
    c = np.asarray(p_center, dtype=float)
    return c + section_yz[:, 0:1] * R[:, 1] + section_yz[:, 1:2] * R[:, 2]


def _hull(*point_sets: ArrayLike) -> trimesh.Trimesh:
    """Convex hull of the union of the point sets, as a watertight, outward-facing mesh."""
    pts = np.vstack([np.asarray(p, dtype=float).reshape(-1, 3) for p in point_sets])
    mesh = trimesh.convex.convex_hull(pts)
    if not mesh.is_volume:
        raise ValueError(f"convex piece from {len(pts)} points is degenerate (volume {mesh.volume:.3e} m^3)")
    return mesh


def _prism(
    p0: ArrayLike,
    p1: ArrayLike,
    n: int,
    half_y: float,
    half_z: float,
    half_y1: float | None = None,
    half_z1: float | None = None,
    chamfer0_m: float = 0.0,
    chamfer1_m: float = 0.0,
) -> trimesh.Trimesh:
    """A convex n-gonal prism (or frustum) from ``p0`` to ``p1`` (3,) [m].

    ``half_y``/``half_z`` are the section's half-widths at ``p0`` and
    ``half_y1``/``half_z1`` at ``p1`` (default: the same). A chamfer of
    ``chamfer*_m`` shrinks the end faces by that much, so the long faces end
    ``chamfer*_m`` before the ends (a rounded-off handle end, still convex).
    """
    p0 = np.asarray(p0, dtype=float)
    p1 = np.asarray(p1, dtype=float)
    axis = p1 - p0
    length = float(np.linalg.norm(axis))
    if length <= 0:
        raise ValueError(f"prism needs two distinct end points, got {p0.tolist()} and {p1.tolist()}")
    u = axis / length
    hy1 = half_y if half_y1 is None else half_y1
    hz1 = half_z if half_z1 is None else half_z1
    sets = []
    if chamfer0_m > 0:
        sets.append(_section_at(p0, u, _ngon_section(n, half_y - chamfer0_m, half_z - chamfer0_m)))
        sets.append(_section_at(p0 + chamfer0_m * u, u, _ngon_section(n, half_y, half_z)))
    else:
        sets.append(_section_at(p0, u, _ngon_section(n, half_y, half_z)))
    if chamfer1_m > 0:
        sets.append(_section_at(p1 - chamfer1_m * u, u, _ngon_section(n, hy1, hz1)))
        sets.append(_section_at(p1, u, _ngon_section(n, hy1 - chamfer1_m, hz1 - chamfer1_m)))
    else:
        sets.append(_section_at(p1, u, _ngon_section(n, hy1, hz1)))
    return _hull(*sets)


def _inset(xy: Array, inset_m: float) -> Array:
    """The convex outline (k, 2) shrunk toward its centroid by ``inset_m`` [m]."""
    if inset_m <= 0:
        return xy
    c = xy.mean(axis=0)
    d = xy - c
    r = np.linalg.norm(d, axis=1, keepdims=True)
    return c + d * np.clip(1.0 - inset_m / np.maximum(r, 1e-12), 0.1, 1.0)


def _slab(outline_xy: ArrayLike, z0: float, z1: float, top_inset_m: float = 0.0,
          bottom_inset_m: float = 0.0) -> trimesh.Trimesh:
    """A flat convex slab: the convex outline (k, 2) in xy extruded from z0 to z1 [m].

    ``top_inset_m`` shrinks the top face toward the outline's centroid by that
    distance (a bevelled upper edge, as a carved bowl); ``bottom_inset_m`` shrinks the
    bottom face instead (a pressed shell whose rim is its widest part, as a metal spoon's
    bowl). The other face is exactly the outline.
    """
    xy = np.asarray(outline_xy, dtype=float)
    bottom = np.column_stack([_inset(xy, bottom_inset_m), np.full(len(xy), z0)])
    top = np.column_stack([_inset(xy, top_inset_m), np.full(len(xy), z1)])
    return _hull(bottom, top)


def _ellipse(cx: float, cy: float, ax: float, ay: float, n: int = 24) -> Array:
    """n points (n, 2) on the ellipse with centre (cx, cy) and semi-axes ax, ay [m]."""
    t = 2 * np.pi * np.arange(n) / n
    return np.column_stack([cx + ax * np.cos(t), cy + ay * np.sin(t)])


def _box(lo: ArrayLike, hi: ArrayLike, chamfer_m: float = 0.0) -> trimesh.Trimesh:
    """Axis-aligned box from corner ``lo`` to ``hi`` (3,) [m], edges chamfered by ``chamfer_m``."""
    lo = np.asarray(lo, dtype=float)
    hi = np.asarray(hi, dtype=float)
    if chamfer_m <= 0:
        return trimesh.creation.box(bounds=np.vstack([lo, hi]))
    c = chamfer_m
    pts = []
    for axis in range(3):
        l2, h2 = lo + c, hi - c
        l2[axis], h2[axis] = lo[axis], hi[axis]
        corners = np.array(np.meshgrid(*[[l2[i], h2[i]] for i in range(3)], indexing="ij")).reshape(3, -1).T
        pts.append(corners)
    return _hull(*pts)


def _sloped_end(p_far: Array, run_m: float, half_z: float) -> Array:
    """Start point (3,) at x = 0 of a prism axis rising to ``p_far`` (3,) over ``run_m`` [m]
    such that the bottom edge of its section (half-height ``half_z``) is exactly at z = 0.

    The section is normal to the axis, so its bottom edge lies ``half_z * cos(slope)``
    below the axis; solved by fixed-point iteration (converges in a few steps for
    slopes below 45 degrees).
    """
    z0 = half_z
    for _ in range(20):
        slope = np.arctan2(p_far[2] - z0, run_m)
        z0 = half_z * np.cos(slope)
    return np.array([0.0, 0.0, z0])


# --------------------------------------------------------------------------- assembly


@dataclass(frozen=True)
class PartSpec:
    """One part before assembly (build frame).

    Attributes:
        name: part label ("handle", "shaft", "blade", ...).
        mesh: convex piece in the build frame [m].
        role: "handle", "functional" or "other".
        density_kg_m3: solid-equivalent density used for the part's mass [kg/m^3].
        rgba: display colour.
        hazardous: True for blades, tips, teeth.
    """

    name: str
    mesh: trimesh.Trimesh
    role: str
    density_kg_m3: float
    rgba: tuple[float, float, float, float]
    hazardous: bool = False


def combine_mass_properties(
    masses_kg: ArrayLike, coms_m: ArrayLike, inertias_com_kgm2: ArrayLike
) -> tuple[float, Array, Array]:
    """Total mass [kg], COM (3,) [m] and inertia about the total COM (3, 3) [kg m^2]
    of rigid pieces with masses (k,), COMs (k, 3) and inertias about their own COMs
    (k, 3, 3), all in one frame (parallel-axis theorem)."""
    m = np.asarray(masses_kg, dtype=float)
    c = np.asarray(coms_m, dtype=float).reshape(-1, 3)
    inertia = np.asarray(inertias_com_kgm2, dtype=float).reshape(-1, 3, 3)
    total = float(m.sum())
    if total <= 0:
        raise ValueError(f"total mass must be positive, got {total} kg")
    com = (m[:, None] * c).sum(axis=0) / total
    d = c - com
    shift = m[:, None, None] * (np.einsum("ki,ki->k", d, d)[:, None, None] * np.eye(3) - np.einsum("ki,kj->kij", d, d))
    return total, com, (inertia + shift).sum(axis=0)


def part_mass_properties(mesh: trimesh.Trimesh, density_kg_m3: float) -> tuple[float, Array, Array]:
    """Mass [kg], COM (3,) [m] and inertia about the COM (3, 3) [kg m^2] of a closed mesh
    of uniform density."""
    props = trimesh.triangles.mass_properties(mesh.triangles, density=density_kg_m3)
    return float(props.mass), np.asarray(props.center_mass, dtype=float), np.asarray(props.inertia, dtype=float)


def assemble(
    name: str,
    specs: list[PartSpec],
    p_build_humangrasp: ArrayLike | None = None,
    friction: float = 0.9,
    designated_tasks: tuple[str, ...] = (),
) -> ToolModel:
    """Shift the parts so the bounding-box centre is the origin, compute the mass
    properties, and return the :class:`ToolModel`.

    ``designated_tasks`` are the tasks the tool's kind is made for (task names).

    ``p_build_humangrasp`` (3,) is where a person holds the tool, in the build
    frame; the human grasp frame gets the tool frame's axes there (x along the
    primary axis, z up).
    """
    lo = np.min([s.mesh.bounds[0] for s in specs], axis=0)
    hi = np.max([s.mesh.bounds[1] for s in specs], axis=0)
    centre = (lo + hi) / 2.0
    parts, masses, coms, inertias, rgba = [], [], [], [], {}
    for s in specs:
        mesh = s.mesh.copy()
        mesh.apply_translation(-centre)
        mesh.density = s.density_kg_m3
        m, c, inertia = part_mass_properties(mesh, s.density_kg_m3)
        masses.append(m)
        coms.append(c)
        inertias.append(inertia)
        parts.append(ToolPart(name=s.name, mesh=mesh, hazardous=s.hazardous, role=s.role))
        rgba[s.name] = s.rgba
    total, com, inertia = combine_mass_properties(masses, coms, inertias)
    T_grasp = None
    if p_build_humangrasp is not None:
        T_grasp = make_T(np.eye(3), np.asarray(p_build_humangrasp, dtype=float) - centre)
    return ToolModel(
        name=name,
        parts=tuple(parts),
        mass_kg=total,
        com_tool_m=com,
        inertia_com_kgm2=0.5 * (inertia + inertia.T),
        T_tool_humangrasp=T_grasp,
        friction=friction,
        source="procedural",
        rgba=rgba,
        designated_tasks=designated_tasks,
    )


def _positive(**kwargs: float) -> None:
    for k, v in kwargs.items():
        if not (np.isfinite(v) and v > 0):
            raise ValueError(f"{k} must be a positive length/density, got {v!r}")

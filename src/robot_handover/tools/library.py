"""Procedural tools built from convex pieces (layer 2).

Every part of every tool here is one convex polyhedron, because the simulator
gives each part one convex hull for collision; a part that would be concave in
reality (a spoon bowl, a ladle cup) is modelled by its convex hull and its mass
by a *solid-equivalent* density (the real material density times the fraction
of the hull that is material), stated per tool below.

Frame of every tool (see :mod:`robot_handover.tools.model`): x along the
primary axis from the handle toward the functional end, z up in the resting
pose on a table, origin at the centre of the axis-aligned bounding box. Each
family is first drawn in a *build frame* (x = 0 at the handle's end, z = 0 on
the table top) and then shifted so that the bounding-box centre is the origin.

Resting stability: handles are flat-sided prisms (octagons or hexagons with a
face down), never round cylinders, and each tool's parts are placed so that the
support polygon on the table (the convex hull of the points touching it)
contains the projection of the centre of mass; where the real tool lies on its
handle and its working end (knife, chisel, spatula, mallet, ladle) the blade or
head reaches the table too.

Mass properties come from the part volumes and per-part densities (steel
7850 kg/m^3, beech/ash 700 kg/m^3, handle plastics 1150 kg/m^3), combined with
the parallel-axis theorem, so ``mass_kg``, ``com_tool_m`` and
``inertia_com_kgm2`` are consistent with the geometry.

The builders are cached (same arguments, same object): treat the returned
:class:`ToolModel` and its meshes as read-only; copy a mesh before changing it.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import Callable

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
) -> ToolModel:
    """Shift the parts so the bounding-box centre is the origin, compute the mass
    properties, and return the :class:`ToolModel`.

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
    )


def _positive(**kwargs: float) -> None:
    for k, v in kwargs.items():
        if not (np.isfinite(v) and v > 0):
            raise ValueError(f"{k} must be a positive length/density, got {v!r}")


# --------------------------------------------------------------------------- tool families


@functools.lru_cache(maxsize=64)
def make_screwdriver(
    handle_length_m: float = 0.100,
    handle_width_m: float = 0.028,
    shaft_length_m: float = 0.100,
    shaft_diameter_m: float = 0.006,
    tip_length_m: float = 0.010,
    tip_width_m: float = 0.0055,
    tip_thickness_m: float = 0.0008,
    handle_sides: int = 8,
    name: str = "screwdriver",
) -> ToolModel:
    """A flat-blade screwdriver: plastic prism handle, steel hexagonal shaft, flat tip.

    Lies on a flat face of the handle; the shaft (``shaft_diameter_m`` across
    flats) is coaxial with the handle, so it hangs above the table, which leaves
    room for the gripper fingers. ``shaft_length_m`` includes the tip.
    Defaults: a 200 mm, ~0.10 kg screwdriver. Parts: handle (handle), shaft
    (other), tip (functional, hazardous).
    """
    _positive(
        handle_length_m=handle_length_m, handle_width_m=handle_width_m, shaft_length_m=shaft_length_m,
        shaft_diameter_m=shaft_diameter_m, tip_length_m=tip_length_m, tip_width_m=tip_width_m,
        tip_thickness_m=tip_thickness_m,
    )
    if tip_length_m >= shaft_length_m:
        raise ValueError(f"tip_length_m {tip_length_m} must be shorter than shaft_length_m {shaft_length_m}")
    r = handle_width_m / 2
    z_axis = r
    x_h = handle_length_m
    x_t = x_h + shaft_length_m - tip_length_m
    x_end = x_h + shaft_length_m
    ch = min(0.2 * r, 0.004)
    handle = _prism([0, 0, z_axis], [x_h, 0, z_axis], handle_sides, r, r, chamfer0_m=ch, chamfer1_m=ch)
    a = shaft_diameter_m / 2
    # The shaft starts inside the handle (a real shaft is set into it) for a closed assembly.
    shaft = _prism([x_h - 0.2 * ch, 0, z_axis], [x_t, 0, z_axis], 6, a, a)
    tip_end = np.array([[x_end, sy * tip_width_m / 2, z_axis + sz * tip_thickness_m / 2] for sy in (-1, 1) for sz in (-1, 1)])
    tip = _hull(_section_at([x_t, 0, z_axis], [1, 0, 0], _ngon_section(6, a, a)), tip_end)
    specs = [
        PartSpec("handle", handle, "handle", PLASTIC, RGBA_RED),
        PartSpec("shaft", shaft, "other", STEEL, RGBA_STEEL),
        PartSpec("tip", tip, "functional", STEEL, RGBA_DARK_STEEL, hazardous=True),
    ]
    return assemble(name, specs, p_build_humangrasp=[x_h / 2, 0, z_axis])


def make_stubby_screwdriver(
    handle_length_m: float = 0.045,
    handle_width_m: float = 0.034,
    shaft_length_m: float = 0.035,
    shaft_diameter_m: float = 0.006,
    tip_length_m: float = 0.008,
) -> ToolModel:
    """A stubby screwdriver: a short, fat hexagonal handle and a short shaft (80 mm long).

    A novel tool for paper 000 Exp. I/II: same parts as :func:`make_screwdriver`
    but about half the length and a fatter, six-sided handle.
    """
    return make_screwdriver(
        handle_length_m=handle_length_m,
        handle_width_m=handle_width_m,
        shaft_length_m=shaft_length_m,
        shaft_diameter_m=shaft_diameter_m,
        tip_length_m=tip_length_m,
        tip_width_m=0.0055,
        tip_thickness_m=0.0008,
        handle_sides=6,
        name="stubby_screwdriver",
    )


@functools.lru_cache(maxsize=64)
def make_spoon(
    handle_length_m: float = 0.200,
    handle_width_m: float = 0.018,
    handle_thickness_m: float = 0.010,
    neck_length_m: float = 0.030,
    neck_width_m: float = 0.013,
    bowl_length_m: float = 0.075,
    bowl_width_m: float = 0.055,
    bowl_thickness_m: float = 0.010,
    handle_density_kg_m3: float = WOOD,
    bowl_density_kg_m3: float = WOOD,
    rgba: tuple[float, float, float, float] = RGBA_WOOD,
    name: str = "spoon",
    bowl_rim_widest: bool = False,
) -> ToolModel:
    """A spoon lying face-up: flat-sided handle, tapering neck, flat-bottomed oval bowl.

    Defaults: a 300 mm beech stirring spoon (~0.045 kg; the source tool for
    stirring in paper 000). The bowl is the convex hull of the real bowl (a slab
    ``bowl_thickness_m`` high); all parts sit on the table. Parts: handle
    (handle), neck (other), bowl (functional).
    """
    _positive(
        handle_length_m=handle_length_m, handle_width_m=handle_width_m, handle_thickness_m=handle_thickness_m,
        neck_length_m=neck_length_m, neck_width_m=neck_width_m, bowl_length_m=bowl_length_m,
        bowl_width_m=bowl_width_m, bowl_thickness_m=bowl_thickness_m,
    )
    hy, hz = handle_width_m / 2, handle_thickness_m / 2
    x_n = handle_length_m
    x_b = x_n + neck_length_m
    ch = min(0.3 * hz, 0.003)
    handle = _prism([0, 0, hz], [x_n, 0, hz], 8, hy, hz, chamfer0_m=ch)
    nz = min(hz, bowl_thickness_m / 2) * 0.85
    neck = _hull(
        _section_at([x_n - 0.002, 0, hz], [1, 0, 0], _ngon_section(8, 0.9 * hy, 0.9 * hz)),
        _section_at([x_b + 0.004, 0, nz], [1, 0, 0], _ngon_section(8, neck_width_m / 2, nz)),
    )
    bowl_xy = _ellipse(x_b + bowl_length_m / 2, 0.0, bowl_length_m / 2, bowl_width_m / 2)
    bevel = 0.2 * bowl_thickness_m
    bowl = (_slab(bowl_xy, 0.0, bowl_thickness_m, bottom_inset_m=bevel) if bowl_rim_widest
            else _slab(bowl_xy, 0.0, bowl_thickness_m, top_inset_m=bevel))
    specs = [
        PartSpec("handle", handle, "handle", handle_density_kg_m3, rgba),
        PartSpec("neck", neck, "other", handle_density_kg_m3, rgba),
        PartSpec("bowl", bowl, "functional", bowl_density_kg_m3, rgba),
    ]
    return assemble(name, specs, p_build_humangrasp=[0.45 * handle_length_m, 0, hz])


def make_metal_spoon() -> ToolModel:
    """A stainless table spoon (185 mm, ~0.05 kg): thin flat handle, small bowl.

    A novel tool for paper 000 Exp. I: thinner, shorter and ten times denser than
    the wooden source spoon. The bowl is a 1 mm shell whose convex hull is a
    7 mm slab, so its solid-equivalent density is 0.25 x stainless; as a pressed
    shell its rim is the widest part (the slab's bevel is at the bottom: the curved
    back), unlike the carved wooden bowl.
    """
    return make_spoon(
        handle_length_m=0.115,
        handle_width_m=0.013,
        handle_thickness_m=0.003,
        neck_length_m=0.020,
        neck_width_m=0.008,
        bowl_length_m=0.050,
        bowl_width_m=0.036,
        bowl_thickness_m=0.007,
        handle_density_kg_m3=STAINLESS,
        bowl_density_kg_m3=0.25 * STAINLESS,
        rgba=RGBA_STEEL,
        name="metal_spoon",
        bowl_rim_widest=True,
    )


@functools.lru_cache(maxsize=64)
def make_knife(
    handle_length_m: float = 0.110,
    handle_width_m: float = 0.022,
    handle_thickness_m: float = 0.016,
    bolster_length_m: float = 0.014,
    blade_length_m: float = 0.160,
    blade_width_m: float = 0.030,
    blade_thickness_m: float = 0.002,
) -> ToolModel:
    """A kitchen knife lying flat: plastic handle, steel bolster, hazardous blade.

    The blade's flat lies on the table (its outline: straight spine at +y, edge
    curving up to the tip), so the knife rests on handle, bolster and blade; the
    bolster (``handle_thickness_m`` high, narrower than the handle) is where a
    gripper takes it. Defaults: 284 mm, ~0.13 kg. Parts: handle (handle),
    bolster (other), blade (functional, hazardous).
    """
    _positive(
        handle_length_m=handle_length_m, handle_width_m=handle_width_m, handle_thickness_m=handle_thickness_m,
        bolster_length_m=bolster_length_m, blade_length_m=blade_length_m, blade_width_m=blade_width_m,
        blade_thickness_m=blade_thickness_m,
    )
    hy, hz = handle_width_m / 2, handle_thickness_m / 2
    x_b = handle_length_m
    x_bl = x_b + bolster_length_m
    y_spine = blade_width_m / 2
    handle = _prism([0, 0, hz], [x_b, 0, hz], 8, hy, hz, chamfer0_m=min(0.3 * hz, 0.003))
    bolster = _prism([x_b - 0.001, 0, hz], [x_bl, 0, hz], 8, 0.8 * hy, hz, 0.6 * hy, hz)
    # Blade outline: spine straight along y = +w/2, edge from y = -w/2 curving up to the tip.
    s = np.linspace(0.0, 1.0, 9)
    edge = np.column_stack([x_bl + blade_length_m * (0.6 + 0.4 * s), y_spine - blade_width_m * np.cos(s * np.pi / 2) ** 0.8])
    outline = np.vstack([[[x_bl - 0.001, y_spine], [x_bl - 0.001, -y_spine], [x_bl + 0.6 * blade_length_m, -y_spine]], edge])
    blade = _slab(outline, 0.0, blade_thickness_m)
    specs = [
        PartSpec("handle", handle, "handle", PLASTIC, RGBA_BLACK),
        PartSpec("bolster", bolster, "other", STEEL, RGBA_STEEL),
        PartSpec("blade", blade, "functional", STEEL, RGBA_STEEL, hazardous=True),
    ]
    return assemble("knife", specs, p_build_humangrasp=[x_b / 2, 0, hz])


@functools.lru_cache(maxsize=64)
def make_hammer(
    handle_length_m: float = 0.220,
    neck_length_m: float = 0.080,
    handle_width_m: float = 0.032,
    thickness_m: float = 0.024,
    neck_width_m: float = 0.020,
    head_length_m: float = 0.095,
    head_width_m: float = 0.020,
    handle_density_kg_m3: float = WOOD,
    head_density_kg_m3: float = STEEL,
    head_rgba: tuple[float, float, float, float] = RGBA_DARK_STEEL,
    name: str = "hammer",
) -> ToolModel:
    """A hammer lying on its side: wooden handle and neck, steel head across the axis.

    Handle and head have the same ``thickness_m`` (z), so it rests on both like
    a real one. ``head_length_m`` is the head's extent across the primary axis (y),
    ``head_width_m`` along it (x). The neck (``neck_width_m`` wide) between grip
    and head is where a gripper takes it. Defaults: 320 mm, ~0.48 kg. Parts:
    handle (handle), neck (other), head (functional).
    """
    _positive(
        handle_length_m=handle_length_m, neck_length_m=neck_length_m, handle_width_m=handle_width_m,
        thickness_m=thickness_m, neck_width_m=neck_width_m, head_length_m=head_length_m, head_width_m=head_width_m,
    )
    hz = thickness_m / 2
    x_n = handle_length_m
    x_h = x_n + neck_length_m
    handle = _prism([0, 0, hz], [x_n, 0, hz], 8, handle_width_m / 2, hz, chamfer0_m=min(0.25 * hz, 0.004))
    nz = 0.8 * hz
    neck = _hull(
        _section_at([x_n - 0.002, 0, hz], [1, 0, 0], _ngon_section(8, 0.9 * handle_width_m / 2, 0.95 * hz)),
        _section_at([x_h + 0.004, 0, hz], [1, 0, 0], _ngon_section(8, neck_width_m / 2, nz)),
    )
    head = _box([x_h, -head_length_m / 2, 0.0], [x_h + head_width_m, head_length_m / 2, thickness_m], chamfer_m=0.15 * hz)
    specs = [
        PartSpec("handle", handle, "handle", handle_density_kg_m3, RGBA_WOOD),
        PartSpec("neck", neck, "other", handle_density_kg_m3, RGBA_WOOD),
        PartSpec("head", head, "functional", head_density_kg_m3, head_rgba),
    ]
    return assemble(name, specs, p_build_humangrasp=[0.4 * handle_length_m, 0, hz])


@functools.lru_cache(maxsize=64)
def make_mallet(
    handle_length_m: float = 0.200,
    neck_length_m: float = 0.060,
    handle_width_m: float = 0.030,
    neck_width_m: float = 0.024,
    head_length_m: float = 0.120,
    head_width_m: float = 0.065,
    head_height_m: float = 0.055,
) -> ToolModel:
    """A carpenter's mallet: beech handle through a beech block head.

    Lying on its side, the head's face is on the table and the handle slopes
    down from the head's mid-height to the table at its end (as a real mallet
    rests). Defaults: 326 mm, ~0.43 kg. Parts: handle (handle), neck (other),
    head (functional).
    """
    _positive(
        handle_length_m=handle_length_m, neck_length_m=neck_length_m, handle_width_m=handle_width_m,
        neck_width_m=neck_width_m, head_length_m=head_length_m, head_width_m=head_width_m, head_height_m=head_height_m,
    )
    r = handle_width_m / 2
    x_n = handle_length_m
    x_h = x_n + neck_length_m
    z_head = head_height_m / 2
    p_h = np.array([x_h, 0.0, z_head])
    p0 = _sloped_end(p_h, x_h, r)  # handle end: its bottom edge on the table
    u = (p_h - p0) / np.linalg.norm(p_h - p0)
    p_n = p0 + (p_h - p0) * (x_n / x_h)
    handle = _prism(p0, p_n, 8, r, r, chamfer0_m=0.0)
    neck = _prism(p_n - 0.002 * u, p_h + 0.01 * u, 8, r, r, neck_width_m / 2, neck_width_m / 2)
    head = _box([x_h, -head_length_m / 2, 0.0], [x_h + head_width_m, head_length_m / 2, head_height_m], chamfer_m=0.004)
    lowest = min(handle.bounds[0, 2], neck.bounds[0, 2], head.bounds[0, 2])
    specs = [
        PartSpec("handle", handle, "handle", WOOD, RGBA_WOOD),
        PartSpec("neck", neck, "other", WOOD, RGBA_WOOD),
        PartSpec("head", head, "functional", WOOD, (0.60, 0.42, 0.25, 1.0)),
    ]
    for s in specs:
        s.mesh.apply_translation([0, 0, -lowest])
    p_grasp = p0 + (p_h - p0) * (0.4 * x_n / x_h) - [0, 0, lowest]
    return assemble("mallet", specs, p_build_humangrasp=p_grasp)


@functools.lru_cache(maxsize=64)
def make_spatula(
    handle_length_m: float = 0.130,
    handle_width_m: float = 0.024,
    handle_thickness_m: float = 0.016,
    neck_length_m: float = 0.050,
    neck_width_m: float = 0.016,
    blade_length_m: float = 0.100,
    blade_width_m: float = 0.080,
    blade_thickness_m: float = 0.0012,
) -> ToolModel:
    """A kitchen turner: plastic handle, offset steel neck, thin wide blade flat on the table.

    The neck slopes from the handle's mid-height down to the blade (an offset
    turner), so near the handle it is raised off the table where a gripper can
    pinch it. Defaults: 280 mm, ~0.16 kg. Parts: handle (handle), neck (other),
    blade (functional).
    """
    _positive(
        handle_length_m=handle_length_m, handle_width_m=handle_width_m, handle_thickness_m=handle_thickness_m,
        neck_length_m=neck_length_m, neck_width_m=neck_width_m, blade_length_m=blade_length_m,
        blade_width_m=blade_width_m, blade_thickness_m=blade_thickness_m,
    )
    hy, hz = handle_width_m / 2, handle_thickness_m / 2
    x_n = handle_length_m
    x_b = x_n + neck_length_m
    t = blade_thickness_m
    handle = _prism([0, 0, hz], [x_n, 0, hz], 8, hy, hz, chamfer0_m=min(0.3 * hz, 0.003))
    neck_start = np.array([[x_n - 0.003, sy * neck_width_m / 2, hz + sz * 1.5 * t] for sy in (-1, 1) for sz in (-1, 1)])
    neck_end = np.array([[x_b + 0.003, sy * 0.7 * blade_width_m / 2, sz * t] for sy in (-1, 1) for sz in (0, 1)])
    neck = _hull(neck_start, neck_end)
    c = 0.012  # rounded blade corners (a 16-gon-like outline)
    outline = np.array([
        [x_b, -blade_width_m / 2], [x_b + blade_length_m - c, -blade_width_m / 2],
        [x_b + blade_length_m, -blade_width_m / 2 + c], [x_b + blade_length_m, blade_width_m / 2 - c],
        [x_b + blade_length_m - c, blade_width_m / 2], [x_b, blade_width_m / 2],
    ])
    blade = _slab(outline, 0.0, t)
    specs = [
        PartSpec("handle", handle, "handle", PLASTIC, RGBA_BLACK),
        PartSpec("neck", neck, "other", STAINLESS, RGBA_STEEL),
        PartSpec("blade", blade, "functional", STAINLESS, RGBA_STEEL),
    ]
    return assemble("spatula", specs, p_build_humangrasp=[x_n / 2, 0, hz])


@functools.lru_cache(maxsize=64)
def make_chisel(
    handle_length_m: float = 0.110,
    handle_width_m: float = 0.030,
    ferrule_length_m: float = 0.020,
    blade_length_m: float = 0.120,
    blade_width_m: float = 0.020,
    blade_thickness_m: float = 0.006,
    bevel_length_m: float = 0.015,
) -> ToolModel:
    """A bench chisel: octagonal beech handle, steel ferrule/bolster, flat blade with a bevelled edge.

    The blade's flat back lies on the table together with the handle. Defaults:
    250 mm, ~0.23 kg. Parts: handle (handle), ferrule (other), blade
    (functional, hazardous).
    """
    _positive(
        handle_length_m=handle_length_m, handle_width_m=handle_width_m, ferrule_length_m=ferrule_length_m,
        blade_length_m=blade_length_m, blade_width_m=blade_width_m, blade_thickness_m=blade_thickness_m,
        bevel_length_m=bevel_length_m,
    )
    r = handle_width_m / 2
    x_f = handle_length_m
    x_b = x_f + ferrule_length_m
    x_end = x_b + blade_length_m
    handle = _prism([0, 0, r], [x_f, 0, r], 8, r, r, 0.8 * r, 0.8 * r, chamfer0_m=min(0.25 * r, 0.004))
    fr = 0.6 * r
    ferrule = _hull(
        _section_at([x_f - 0.002, 0, r], [1, 0, 0], _ngon_section(8, 0.75 * r, 0.75 * r)),
        _section_at([x_b, 0, fr], [1, 0, 0], _ngon_section(8, fr, fr)),
        np.array([[x_b + 0.005, sy * blade_width_m / 2, z] for sy in (-1, 1) for z in (0.0, blade_thickness_m)]),
    )
    w, t = blade_width_m / 2, blade_thickness_m
    back = np.array([[x, sy * w, 0.0] for x in (x_b, x_end) for sy in (-1, 1)])
    top = np.array([[x, sy * w, t] for x in (x_b, x_end - bevel_length_m) for sy in (-1, 1)])
    edge = np.array([[x_end, sy * w, 0.0005] for sy in (-1, 1)])
    blade = _hull(back, top, edge)
    specs = [
        PartSpec("handle", handle, "handle", WOOD, RGBA_WOOD),
        PartSpec("ferrule", ferrule, "other", STEEL, RGBA_STEEL),
        PartSpec("blade", blade, "functional", STEEL, RGBA_STEEL, hazardous=True),
    ]
    return assemble("chisel", specs, p_build_humangrasp=[x_f / 2, 0, r])


@functools.lru_cache(maxsize=64)
def make_ladle(
    handle_length_m: float = 0.220,
    neck_length_m: float = 0.040,
    handle_width_m: float = 0.016,
    handle_thickness_m: float = 0.004,
    bowl_diameter_m: float = 0.085,
    bowl_bottom_diameter_m: float = 0.050,
    bowl_depth_m: float = 0.040,
) -> ToolModel:
    """A stainless soup ladle standing on its bowl: 16-sided cup, handle sloping to the table.

    The cup (functional) is the convex hull of a 1 mm shell; its solid-equivalent
    density is 0.07 x stainless (shell volume over hull volume for the default
    size). The neck (other) leaves the cup's rim and the handle runs down to the
    table at its end, so the ladle rests on cup and handle end. Defaults:
    345 mm, ~0.20 kg. Parts: handle (handle), neck (other), bowl (functional).
    """
    _positive(
        handle_length_m=handle_length_m, neck_length_m=neck_length_m, handle_width_m=handle_width_m,
        handle_thickness_m=handle_thickness_m, bowl_diameter_m=bowl_diameter_m,
        bowl_bottom_diameter_m=bowl_bottom_diameter_m, bowl_depth_m=bowl_depth_m,
    )
    if bowl_bottom_diameter_m >= bowl_diameter_m:
        raise ValueError(f"bowl_bottom_diameter_m {bowl_bottom_diameter_m} must be below bowl_diameter_m {bowl_diameter_m}")
    R, Rb, H = bowl_diameter_m / 2, bowl_bottom_diameter_m / 2, bowl_depth_m
    hy, hz = handle_width_m / 2, handle_thickness_m / 2
    L = handle_length_m + neck_length_m
    # Handle axis from (0, 0, hz') on the table to the rim at (L, 0, H - hz); bowl centre at L + R.
    p_rim = np.array([L + 0.25 * R, 0.0, H - hz])
    p0 = _sloped_end(p_rim, L + 0.25 * R, hz)
    u = (p_rim - p0) / np.linalg.norm(p_rim - p0)
    p_n = p0 + (p_rim - p0) * (handle_length_m / L)
    handle = _prism(p0, p_n, 8, hy, hz)
    neck = _prism(p_n - 0.002 * u, p_rim, 8, hy, hz, 0.7 * hy, hz)
    xc = L + R
    bottom = np.column_stack([_ellipse(xc, 0, Rb, Rb, 16), np.zeros(16)])
    rim = np.column_stack([_ellipse(xc, 0, R, R, 16), np.full(16, H)])
    bowl = _hull(bottom, rim)
    shell_volume = (np.pi * (R + Rb) * np.hypot(R - Rb, H) + np.pi * Rb**2) * 0.001
    shell_fraction = shell_volume / bowl.volume
    lowest = min(handle.bounds[0, 2], bowl.bounds[0, 2])
    specs = [
        PartSpec("handle", handle, "handle", STAINLESS, RGBA_STEEL),
        PartSpec("neck", neck, "other", STAINLESS, RGBA_STEEL),
        PartSpec("bowl", bowl, "functional", shell_fraction * STAINLESS, RGBA_STEEL),
    ]
    for s in specs:
        s.mesh.apply_translation([0, 0, -lowest])
    p_grasp = p0 + (p_rim - p0) * (0.4 * handle_length_m / L) - [0, 0, lowest]
    return assemble("ladle", specs, p_build_humangrasp=p_grasp)


@functools.lru_cache(maxsize=64)
def make_wrench(
    handle_length_m: float = 0.110,
    handle_width_m: float = 0.016,
    thickness_m: float = 0.006,
    neck_length_m: float = 0.020,
    jaw_gap_m: float = 0.013,
    jaw_length_m: float = 0.018,
    jaw_width_m: float = 0.009,
) -> ToolModel:
    """An open-end spanner (13 mm) lying flat: flat steel handle, neck, two jaws.

    The jaw opening is kept: each jaw is its own convex part (both role
    functional), so a nut fits between them in the simulator. Defaults:
    148 mm, ~0.12 kg. Parts: handle (handle), neck (other), jaw_upper and
    jaw_lower (functional).
    """
    _positive(
        handle_length_m=handle_length_m, handle_width_m=handle_width_m, thickness_m=thickness_m,
        neck_length_m=neck_length_m, jaw_gap_m=jaw_gap_m, jaw_length_m=jaw_length_m, jaw_width_m=jaw_width_m,
    )
    t = thickness_m
    x_n = handle_length_m
    x_j = x_n + neck_length_m
    y_out = jaw_gap_m / 2 + jaw_width_m
    handle = _slab(
        [[0.004, -handle_width_m / 2], [0, -handle_width_m / 2 + 0.004], [0, handle_width_m / 2 - 0.004],
         [0.004, handle_width_m / 2], [x_n, handle_width_m / 2], [x_n, -handle_width_m / 2]],
        0.0, t, top_inset_m=0.0005,
    )
    neck = _slab([[x_n - 0.001, -handle_width_m / 2], [x_n - 0.001, handle_width_m / 2], [x_j, y_out], [x_j, -y_out]], 0.0, t)
    jaw_hi = _slab([[x_j - 0.001, jaw_gap_m / 2], [x_j + jaw_length_m, jaw_gap_m / 2],
                    [x_j + jaw_length_m - 0.003, y_out - 0.001], [x_j - 0.001, y_out]], 0.0, t)
    jaw_lo = _slab([[x_j - 0.001, -jaw_gap_m / 2], [x_j - 0.001, -y_out],
                    [x_j + jaw_length_m - 0.003, -y_out + 0.001], [x_j + jaw_length_m, -jaw_gap_m / 2]], 0.0, t)
    specs = [
        PartSpec("handle", handle, "handle", STEEL, RGBA_STEEL),
        PartSpec("neck", neck, "other", STEEL, RGBA_STEEL),
        PartSpec("jaw_upper", jaw_hi, "functional", STEEL, RGBA_STEEL),
        PartSpec("jaw_lower", jaw_lo, "functional", STEEL, RGBA_STEEL),
    ]
    return assemble("wrench", specs, p_build_humangrasp=[0.45 * x_n, 0, t / 2])


#: The library: name -> builder with default arguments (each builder is cached).
LIBRARY: dict[str, Callable[[], ToolModel]] = {
    "screwdriver": make_screwdriver,
    "stubby_screwdriver": functools.cache(make_stubby_screwdriver),
    "spoon": make_spoon,
    "metal_spoon": functools.cache(make_metal_spoon),
    "knife": make_knife,
    "hammer": make_hammer,
    "mallet": make_mallet,
    "spatula": make_spatula,
    "chisel": make_chisel,
    "ladle": make_ladle,
    "wrench": make_wrench,
}


def library_names() -> list[str]:
    """Names of the procedural tools, sorted."""
    return sorted(LIBRARY)


def build(name: str) -> ToolModel:
    """The procedural tool called ``name`` with its default dimensions.

    Raises:
        KeyError: ``name`` is not in the library; the message lists the known names.
    """
    try:
        builder = LIBRARY[name]
    except KeyError:
        raise KeyError(f"unknown procedural tool {name!r}; known: {', '.join(library_names())}") from None
    return builder()

"""Procedural tools built from convex pieces (layer 2).

Every part of every tool here is one convex polyhedron, because the simulator
gives each part one convex hull for collision; a part that would be concave in
reality (a spoon bowl, a ladle cup) is modelled by its convex hull and its mass
by a *solid-equivalent* density (the real material density times the fraction
of the hull that is material), stated in each builder's docstring.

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

The building blocks (materials, convex pieces, assembly) are in
:mod:`robot_handover.tools.procedural`, the kitchen utensils (spoons, knife, spatula,
ladle) in :mod:`robot_handover.tools.library_kitchen`; this module holds the workshop
tools and the library, and re-exports those names.
"""

from __future__ import annotations

import functools
from typing import Callable

import numpy as np

from robot_handover.tools.library_kitchen import make_knife, make_ladle, make_metal_spoon, make_spatula, make_spoon
from robot_handover.tools.model import ToolModel
# The building blocks, importable from here as before they got their module.
from robot_handover.tools.procedural import (  # noqa: F401
    PLASTIC, RGBA_BLACK, RGBA_BLUE, RGBA_DARK_STEEL, RGBA_RED, RGBA_STEEL, RGBA_WOOD, RGBA_YELLOW, RUBBER, STAINLESS,
    STEEL, WOOD, PartSpec, _box, _ellipse, _hull, _inset, _ngon_section, _positive, _prism, _section_at, _slab,
    _sloped_end, assemble, combine_mass_properties, part_mass_properties,
)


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
    return assemble(name, specs, p_build_humangrasp=[x_h / 2, 0, z_axis], designated_tasks=("screw",))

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
    return assemble(name, specs, p_build_humangrasp=[0.4 * handle_length_m, 0, hz], designated_tasks=("knock",))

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
    return assemble("mallet", specs, p_build_humangrasp=p_grasp, designated_tasks=("knock",))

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

"""Kitchen utensils of the procedural library (layer 2): wooden and metal spoons, a
knife, a turner and a ladle; conventions in :mod:`robot_handover.tools.library`."""

from __future__ import annotations

import functools

import numpy as np

from robot_handover.tools.model import ToolModel
from robot_handover.tools.procedural import (
    PLASTIC,
    RGBA_BLACK,
    RGBA_STEEL,
    RGBA_WOOD,
    STAINLESS,
    STEEL,
    WOOD,
    PartSpec,
    _ellipse,
    _hull,
    _ngon_section,
    _positive,
    _prism,
    _section_at,
    _slab,
    _sloped_end,
    assemble,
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
    return assemble(name, specs, p_build_humangrasp=[0.45 * handle_length_m, 0, hz], designated_tasks=("stir",))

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
    return assemble("knife", specs, p_build_humangrasp=[x_b / 2, 0, hz], designated_tasks=("cut",))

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
    return assemble("spatula", specs, p_build_humangrasp=[x_n / 2, 0, hz], designated_tasks=("push",))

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
    return assemble("ladle", specs, p_build_humangrasp=p_grasp, designated_tasks=("stir",))

"""Floor, table and light fixtures (lengths in metres, positions in the world frame of
:mod:`robot_handover.sim.world`)."""

from __future__ import annotations

from dataclasses import dataclass

import mujoco

#: MuJoCo's default geom friction (sliding, torsional, rolling).
DEFAULT_FRICTION = (1.0, 0.005, 0.0001)


@dataclass(frozen=True)
class FloorParams:
    """A floor plane.

    Attributes:
        name: geom name.
        half_size_m: (x, y) half sizes of the rendered plane [m]; grid_spacing_m: its grid [m].
        z_m: height of the plane [m] (0 in the common world frame).
        rgba: colour; contype, conaffinity: collision bits (0, 0: seen, never touched).
    """

    name: str = "floor"
    half_size_m: tuple[float, float] = (3.0, 3.0)
    grid_spacing_m: float = 0.1
    z_m: float = 0.0
    rgba: tuple[float, float, float, float] = (0.6, 0.6, 0.62, 1.0)
    contype: int = 1
    conaffinity: int = 1


def add_floor(spec: mujoco.MjSpec, params: FloorParams = FloorParams()) -> mujoco.MjsGeom:
    """Add the floor plane ``params.name`` to the world body; returns its geom."""
    return spec.worldbody.add_geom(
        name=params.name, type=mujoco.mjtGeom.mjGEOM_PLANE,
        size=[params.half_size_m[0], params.half_size_m[1], params.grid_spacing_m], pos=[0.0, 0.0, params.z_m],
        rgba=list(params.rgba), contype=params.contype, conaffinity=params.conaffinity)


@dataclass(frozen=True)
class TableLegs:
    """Four visual legs under a table, from the floor (z = 0) to the top's underside.

    Attributes:
        half_width_m: half side of a leg's square section [m].
        inset_m: distance of a leg's axis from the top's edges [m].
        rgba: colour (the legs never collide).
    """

    half_width_m: float = 0.03
    inset_m: float = 0.05
    rgba: tuple[float, float, float, float] = (0.4, 0.35, 0.3, 1.0)


@dataclass(frozen=True)
class TableParams:
    """A table: a box top (and optional legs).

    Attributes:
        name: the top's geom name.
        half_extents_m: the top's half sizes (x, y) [m]; half_thickness_m: its half height [m].
        center_xy_m: the top's centre (x, y) [m].
        top_z_m: height of the top surface [m].
        rgba, friction (sliding, torsional, rolling), contype, conaffinity: the top's geom.
        legs: the legs, or None.
    """

    half_extents_m: tuple[float, float]
    center_xy_m: tuple[float, float]
    top_z_m: float
    name: str = "table"
    half_thickness_m: float = 0.02
    rgba: tuple[float, float, float, float] = (0.78, 0.72, 0.62, 1.0)
    friction: tuple[float, float, float] = DEFAULT_FRICTION
    contype: int = 1
    conaffinity: int = 1
    legs: TableLegs | None = None


def add_table(spec: mujoco.MjSpec, params: TableParams) -> mujoco.MjsGeom:
    """Add the table top ``params.name`` (its top surface at ``top_z_m``) and its legs, if any,
    to the world body; returns the top's geom."""
    tx, ty = params.half_extents_m
    cx, cy = params.center_xy_m
    hz = params.half_thickness_m
    wb = spec.worldbody
    top = wb.add_geom(name=params.name, type=mujoco.mjtGeom.mjGEOM_BOX, size=[tx, ty, hz],
                      pos=[cx, cy, params.top_z_m - hz], rgba=list(params.rgba), friction=list(params.friction),
                      contype=params.contype, conaffinity=params.conaffinity)
    legs = params.legs
    if legs is not None:
        half_height = (params.top_z_m - 2 * hz) / 2
        for sx in (-1, 1):
            for sy in (-1, 1):
                wb.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=[legs.half_width_m, legs.half_width_m, half_height],
                            pos=[cx + sx * (tx - legs.inset_m), cy + sy * (ty - legs.inset_m), half_height],
                            rgba=list(legs.rgba), contype=0, conaffinity=0)
    return top


@dataclass(frozen=True)
class LightParams:
    """A light.

    Attributes:
        p_world_m: position (3,) [m]; dir_world: direction (3,) it shines along.
        diffuse: diffuse colour (3,).
        name: light name ("" unnamed).
        directional: True for a directional light (sun), False for a spot light.
        castshadow: whether it casts shadows.
    """

    p_world_m: tuple[float, float, float]
    dir_world: tuple[float, float, float] = (0.0, 0.0, -1.0)
    diffuse: tuple[float, float, float] = (0.7, 0.7, 0.7)
    name: str = ""
    directional: bool = False
    castshadow: bool = True


def add_light(spec: mujoco.MjSpec, params: LightParams) -> mujoco.MjsLight:
    """Add the light to the world body; returns it."""
    kind = mujoco.mjtLightType.mjLIGHT_DIRECTIONAL if params.directional else mujoco.mjtLightType.mjLIGHT_SPOT
    return spec.worldbody.add_light(name=params.name, pos=list(params.p_world_m), dir=list(params.dir_world),
                                    diffuse=list(params.diffuse), type=kind, castshadow=params.castshadow)

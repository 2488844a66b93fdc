"""Static task props of paper 000's level III beside the receiver (layer 8).

Level III: the manipulandum's pose changes how the tool must be presented (000 §II-B,
Fig. 3): a slotted screw in the table top needs the screwdriver vertical, the same
screw in a wall needs it horizontal; a xylophone bar struck across its length turns the
striking direction with the bar. Each prop is a static body added to the cell's scene
(:func:`add_props`, called by ``sim.scene.build_scene_spec`` when
``SceneConfig.props`` names it) and has the manipulandum frame of the skills'
demonstration scenes (``sim.demonstrations.scenes``: z the axis that matters, origin at
the top of the screw head / bar; the screw's slot along x), which the episode passes to
the planner as ``T_world_manipulandum`` (:func:`prop_pose`).

Props:

* ``screw_table``: a slotted screw head flush on the table top, axis up.
* ``screw_wall``: a wall panel standing on the table beyond the receiver's side, the
  screw in it with its axis horizontal, pointing out of the wall toward -x.
* ``xylophone_0`` / ``xylophone_90``: a xylophone bar on two felt rails, its length
  along world x / turned 90 deg about the vertical (along world y).

The props collide with the robot and the tool (group 1) but not with the receiver's
hand; they stand clear of the robot's way to the handover location.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
from numpy.typing import NDArray

from robot_handover.geometry import R_to_quat, make_T

Array = NDArray[np.float64]


@dataclass(frozen=True)
class PropSpec:
    """One prop: its manipulandum frame relative to the table top, and its kind.

    Attributes:
        kind: "screw", "wall_screw" or "xylophone".
        R_world_manip: orientation of the manipulandum frame (3, 3) as nested tuples.
        xy_m: (x, y) of the frame's origin [m].
        height_above_table_m: the origin's height above the table top [m].
    """

    kind: str
    R_world_manip: tuple
    xy_m: tuple[float, float]
    height_above_table_m: float


_I = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
_WALL = ((0.0, 0.0, -1.0), (0.0, 1.0, 0.0), (1.0, 0.0, 0.0))  # x_m up, z_m toward -x
_YAW90 = ((0.0, -1.0, 0.0), (1.0, 0.0, 0.0), (0.0, 0.0, 1.0))

#: Screw head 12 mm across, 3 mm proud; wall panel 2 cm thick; bar 200 x 40 x 12 mm on
#: 15 mm rails.
SCREW_HEAD_RADIUS_M = 0.006
SCREW_HEAD_HEIGHT_M = 0.003
WALL_HALF_EXTENTS_M = (0.01, 0.15, 0.15)
BAR_HALF_EXTENTS_M = (0.10, 0.02, 0.006)
RAIL_HEIGHT_M = 0.015

PROPS: dict[str, PropSpec] = {
    "screw_table": PropSpec("screw", _I, (0.80, 0.45), SCREW_HEAD_HEIGHT_M),
    "screw_wall": PropSpec("wall_screw", _WALL, (0.95, 0.45), 0.20),
    "xylophone_0": PropSpec("xylophone", _I, (0.80, 0.50), RAIL_HEIGHT_M + 2 * BAR_HALF_EXTENTS_M[2]),
    "xylophone_90": PropSpec("xylophone", _YAW90, (0.80, 0.50), RAIL_HEIGHT_M + 2 * BAR_HALF_EXTENTS_M[2]),
}

#: The task each prop is the manipulandum of.
PROP_TASK: dict[str, str] = {"screw_table": "screw", "screw_wall": "screw", "xylophone_0": "knock",
                             "xylophone_90": "knock"}


def _spec(name: str) -> PropSpec:
    if name not in PROPS:
        raise KeyError(f"unknown task prop {name!r}; known: {sorted(PROPS)}")
    return PROPS[name]


def prop_pose(name: str, table_height_m: float) -> Array:
    """``T_world_manipulandum`` (4, 4) of prop ``name`` on a table whose top is at
    ``table_height_m`` [m] (the frame the skills use for that manipulandum)."""
    p = _spec(name)
    x, y = p.xy_m
    return make_T(np.asarray(p.R_world_manip, float), [x, y, table_height_m + p.height_above_table_m])


def add_props(spec: mujoco.MjSpec, names: tuple[str, ...], table_height_m: float) -> None:
    """Add the props ``names`` to the scene ``spec`` as static bodies."""
    metal, wood, felt, wall = [0.7, 0.7, 0.72, 1], [0.55, 0.35, 0.2, 1], [0.3, 0.5, 0.3, 1], [0.85, 0.85, 0.8, 1]
    for name in names:
        p = _spec(name)
        T = prop_pose(name, table_height_m)
        body = spec.worldbody.add_body(name=f"prop/{name}", pos=T[:3, 3].tolist(), quat=R_to_quat(T[:3, :3]).tolist())
        body.add_site(name=f"prop/{name}/frame", size=[0.004] * 3, group=4)
        col = dict(contype=1, conaffinity=1)
        if p.kind in ("screw", "wall_screw"):
            # Head below the frame origin (the frame is at the top of the head), slot along x.
            body.add_geom(name=f"prop/{name}/head", type=mujoco.mjtGeom.mjGEOM_CYLINDER,
                          size=[SCREW_HEAD_RADIUS_M, SCREW_HEAD_HEIGHT_M / 2, 0], pos=[0, 0, -SCREW_HEAD_HEIGHT_M / 2],
                          rgba=metal, **col)
            body.add_geom(name=f"prop/{name}/slot", type=mujoco.mjtGeom.mjGEOM_BOX,
                          size=[SCREW_HEAD_RADIUS_M * 0.95, 0.0006, 0.0004], pos=[0, 0, 0.0002],
                          rgba=[0.15, 0.15, 0.15, 1], contype=0, conaffinity=0)
            if p.kind == "wall_screw":
                hx, hy, hz = WALL_HALF_EXTENTS_M
                # The wall's face is the plane z_m = -head height; it stands on the table.
                body.add_geom(name=f"prop/{name}/wall", type=mujoco.mjtGeom.mjGEOM_BOX,
                              size=[hz, hy, hx], pos=[hz - p.height_above_table_m, 0, -SCREW_HEAD_HEIGHT_M - hx],
                              rgba=wall, **col)
        elif p.kind == "xylophone":
            bx, by, bz = BAR_HALF_EXTENTS_M
            body.add_geom(name=f"prop/{name}/bar", type=mujoco.mjtGeom.mjGEOM_BOX, size=[bx, by, bz],
                          pos=[0, 0, -bz], rgba=wood, **col)
            for sx in (-1, 1):
                body.add_geom(name=f"prop/{name}/rail{sx:+d}", type=mujoco.mjtGeom.mjGEOM_BOX,
                              size=[0.008, by + 0.01, RAIL_HEIGHT_M / 2],
                              pos=[sx * 0.7 * bx, 0, -2 * bz - RAIL_HEIGHT_M / 2], rgba=felt, **col)

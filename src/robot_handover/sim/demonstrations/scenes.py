"""MuJoCo demonstration scenes: a weld-driven tool and one manipulandum per task (layer 8).

Every scene has a table top at z = 0 (world z up), a *mocap* body ``target`` that
the scripted demonstrator moves, and the tool as a free body welded to the target
by a soft equality constraint (``solref`` below), so the tool follows the script
but is stopped and deflected by contacts like a held tool. The tool is gravity
compensated (a hand carries its weight).

Collision classes (contype / conaffinity bits):

* tool geoms: contype 1, conaffinity 0 - they touch only the manipulandum;
* manipulandum geoms: contype 2, conaffinity 3 - they touch the tool, each other
  and the environment (the screw: contype 0, conaffinity 1, it touches only the tool);
* environment geoms (table, wall, wooden block under the nail): contype 2,
  conaffinity 2 - they hold the manipulandum but the tool passes through them
  (a demonstrator's hand would not lean on the table; it keeps contacts clean).

Manipulanda (frame ``manip``, z = the axis that matters):

* ``pot``: a static pot (bottom disc + 24 wall staves, inner radius 0.09 m) holding
  free spherical particles (a liquid stand-in); frame at the bottom centre.
* ``block``: a free 6 cm x 6 cm x 4 cm block sliding on the table, goal site 12 cm ahead.
* ``soft_block``: a static block with soft contact (solref 0.02 s) and a target line
  along its x axis on the top face; frame at the top-face centre.
* ``nail``: a static nail (head disc + shank) standing in a wooden block; frame at the
  top of the head, z along the nail.
* ``screw``: a slotted screw on a hinge about its axis (z), in a table (axis up) or
  in a wall (axis horizontal); the slot runs along the screw's x; frame at the top of
  the head.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import mujoco
import numpy as np
from numpy.typing import NDArray

from robot_handover.geometry.transforms import R_to_quat
from robot_handover.tools.model import ToolModel

Array = NDArray[np.float64]

TOOL_BODY = "tool"
TARGET_BODY = "target"
MANIP_BODY = "manip"

#: Weld stiffness/damping of the tool to its mocap target (time constant [s], damping ratio).
WELD_SOLREF = (0.01, 1.0)
#: Pot geometry [m].
POT_INNER_RADIUS_M = 0.09
POT_HEIGHT_M = 0.10
#: Screw head [m]: radius, height, slot width and depth.
SCREW_HEAD_RADIUS_M = 0.008
SCREW_HEAD_HEIGHT_M = 0.004
SCREW_SLOT_WIDTH_M = 0.0024
SCREW_SLOT_DEPTH_M = 0.0025

_TOOL = 'contype="1" conaffinity="0"'
_MANIP = 'contype="2" conaffinity="3"'
_ENV = 'contype="2" conaffinity="2"'
#: A manipulandum that touches only the tool (the screw: its hinge holds it, not the table).
_MANIP_TOOL_ONLY = 'contype="0" conaffinity="1"'
#: Names of the environment geoms (everything else but the tool is manipulandum).
ENV_GEOMS = ("table", "wall", "wood")


@dataclass(frozen=True, eq=False)
class Scene:
    """A compiled demonstration scene.

    Attributes:
        model: the MuJoCo model.
        manipulandum: manipulandum name.
        T_world_manip0: the manipulandum frame at the start (4, 4).
        manip_body_frame_offset: pose of the manip frame in the manip body's frame (4, 4).
        is_container: True for the pot (the tool works inside it).
        manip_geom_ids: ids of the geoms that belong to the manipulandum.
        tool_geom_ids: ids of the tool's geoms.
    """

    model: mujoco.MjModel
    manipulandum: str
    T_world_manip0: Array
    manip_body_frame_offset: Array
    is_container: bool
    manip_geom_ids: frozenset[int]
    tool_geom_ids: frozenset[int]


def _fmt(a: Array) -> str:
    return " ".join(f"{float(x):.6g}" for x in np.ravel(a))


def _pose_attr(T: Array) -> str:
    return f'pos="{_fmt(T[:3, 3])}" quat="{_fmt(R_to_quat(T[:3, :3]))}"'


def _tool_xml(tool: ToolModel) -> tuple[str, str]:
    """(assets, body) XML for the tool as a free, gravity-compensated body of convex parts."""
    assets, geoms = [], []
    for i, part in enumerate(tool.parts):
        v = np.asarray(part.mesh.vertices, dtype=float)
        assets.append(f'<mesh name="tool_part{i}" vertex="{_fmt(v)}"/>')
        geoms.append(
            f'<geom name="tool_{i}_{part.name}" type="mesh" mesh="tool_part{i}" {_TOOL} '
            f'density="1000" friction="0.6 0.02 0.002" condim="4" rgba="0.6 0.5 0.4 1"/>'
        )
    body = (
        f'<body name="{TOOL_BODY}" pos="0 0 0.5" gravcomp="1"><freejoint name="tool_free"/>'
        + "".join(geoms)
        + "</body>"
    )
    return "".join(assets), body


def _pot_xml(T_world_manip: Array, n_particles: int, rng: np.random.Generator) -> str:
    p = T_world_manip[:3, 3]
    r, h, t = POT_INNER_RADIUS_M, POT_HEIGHT_M, 0.006
    parts = [f'<geom name="pot_bottom" type="cylinder" size="{r + t:.4f} 0.004" pos="{_fmt(p + [0, 0, -0.004])}" {_MANIP} rgba=".3 .3 .35 1"/>']
    n = 24
    half_w = (r + t) * np.tan(np.pi / n) + 0.001
    for k in range(n):
        a = 2 * np.pi * k / n
        c = p + [(r + t / 2) * np.cos(a), (r + t / 2) * np.sin(a), h / 2]
        q = R_to_quat(np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]]))
        parts.append(
            f'<geom name="pot_wall{k}" type="box" size="{t / 2:.4f} {half_w:.4f} {h / 2:.4f}" pos="{_fmt(c)}" '
            f'quat="{_fmt(q)}" {_MANIP} rgba=".3 .3 .35 1"/>'
        )
    bodies = []
    rad = 0.012
    for k in range(n_particles):
        rr = (r - rad - 0.005) * np.sqrt(rng.uniform(0.0, 1.0))
        a = rng.uniform(0, 2 * np.pi)
        layer = k // 12
        c = p + [rr * np.cos(a), rr * np.sin(a), rad + 0.001 + layer * 2.1 * rad]
        bodies.append(
            f'<body name="particle{k}" pos="{_fmt(c)}"><freejoint/>'
            f'<geom type="sphere" size="{rad}" density="1000" {_MANIP} friction="0.1 0.005 0.0001" rgba=".2 .4 .9 1"/></body>'
        )
    return "".join(parts) + "".join(bodies)


@dataclass(frozen=True, eq=False)
class _ManipXML:
    """A manipulandum's part of the scene XML.

    Attributes:
        world: geoms and sites in the world body (static parts, the environment around it).
        bodies: bodies of their own (a free block, the screw on its hinge).
        offset: pose of the manip frame in the manip body's frame (4, 4).
        is_container: True for the pot.
    """

    world: list[str]
    bodies: list[str] = field(default_factory=list)
    offset: Array = field(default_factory=lambda: np.eye(4))
    is_container: bool = False


def _pot(T: Array, n_particles: int, rng: np.random.Generator) -> _ManipXML:
    """The static pot holding ``n_particles`` free particles (placed with ``rng``)."""
    return _ManipXML([_pot_xml(T, n_particles, rng)], is_container=True)


def _block(T: Array, n_particles: int, rng: np.random.Generator) -> _ManipXML:
    """The free block sliding on the table (frame at its bottom centre) and its goal site 12 cm ahead."""
    half = np.array([0.03, 0.03, 0.02])
    body_T = T.copy()
    body_T[:3, 3] = T[:3, 3] + T[:3, :3] @ [0, 0, half[2]]
    offset = np.eye(4)
    offset[:3, 3] = [0, 0, -half[2]]
    body = (
        f'<body name="{MANIP_BODY}" {_pose_attr(body_T)}><freejoint/>'
        f'<geom name="block" type="box" size="{_fmt(half)}" density="600" {_MANIP} friction="0.4 0.005 0.0001" rgba=".9 .5 .2 1"/></body>'
    )
    goal = f'<site name="goal" pos="{_fmt(T[:3, 3] + [0.12, 0, 0.001])}" size="0.01" rgba="0 1 0 .5"/>'
    return _ManipXML([goal], [body], offset)


def _soft_block(T: Array, n_particles: int, rng: np.random.Generator) -> _ManipXML:
    """The static soft block (frame at its top-face centre)."""
    half = np.array([0.05, 0.04, 0.025])
    c = T[:3, 3] + T[:3, :3] @ [0, 0, -half[2]]
    return _ManipXML([
        f'<geom name="soft_block" type="box" size="{_fmt(half)}" pos="{_fmt(c)}" quat="{_fmt(R_to_quat(T[:3, :3]))}" '
        f'{_MANIP} solref="0.02 1" solimp="0.5 0.9 0.01" rgba=".95 .9 .6 1"/>'
    ])


def _nail(T: Array, n_particles: int, rng: np.random.Generator) -> _ManipXML:
    """The static nail (frame at the top of its head) in a wooden block."""
    q = _fmt(R_to_quat(T[:3, :3]))
    head = T[:3, 3] + T[:3, :3] @ [0, 0, -0.002]
    shank = T[:3, 3] + T[:3, :3] @ [0, 0, -0.014]
    wood = T[:3, 3] + T[:3, :3] @ [0, 0, -0.044]
    return _ManipXML([
        f'<geom name="nail_head" type="cylinder" size="0.006 0.002" pos="{_fmt(head)}" quat="{q}" {_MANIP} rgba=".5 .5 .55 1"/>',
        f'<geom name="nail_shank" type="cylinder" size="0.0015 0.012" pos="{_fmt(shank)}" quat="{q}" {_MANIP} rgba=".5 .5 .55 1"/>',
        f'<geom name="wood" type="box" size="0.05 0.05 0.02" pos="{_fmt(wood)}" quat="{q}" {_ENV} rgba=".6 .45 .3 1"/>',
    ])


def _screw(T: Array, n_particles: int, rng: np.random.Generator) -> _ManipXML:
    """The slotted screw on its hinge (frame at the top of the head); a wall behind it when
    its axis is horizontal."""
    rh, hh, sw, sd = SCREW_HEAD_RADIUS_M, SCREW_HEAD_HEIGHT_M, SCREW_SLOT_WIDTH_M, SCREW_SLOT_DEPTH_M
    half_side = (2 * rh - sw) / 4  # each head half spans y in [sw/2, rh]
    yc = sw / 2 + half_side
    # The head: a solid base below the slot and two halves beside it (the slot along x).
    g = [
        f'<geom name="screw_base" type="cylinder" size="{rh} {(hh - sd) / 2}" pos="0 0 {-sd - (hh - sd) / 2}" {_MANIP_TOOL_ONLY} rgba=".7 .7 .2 1"/>',
        f'<geom name="screw_half_a" type="box" size="{rh * 0.9} {half_side} {sd / 2}" pos="0 {yc} {-sd / 2}" {_MANIP_TOOL_ONLY} rgba=".7 .7 .2 1"/>',
        f'<geom name="screw_half_b" type="box" size="{rh * 0.9} {half_side} {sd / 2}" pos="0 {-yc} {-sd / 2}" {_MANIP_TOOL_ONLY} rgba=".7 .7 .2 1"/>',
        f'<geom name="screw_shank" type="cylinder" size="0.0025 0.01" pos="0 0 {-hh - 0.01}" {_MANIP_TOOL_ONLY} rgba=".7 .7 .2 1"/>',
    ]
    body = (
        f'<body name="{MANIP_BODY}" {_pose_attr(T)}>'
        f'<joint name="screw_hinge" type="hinge" axis="0 0 1" damping="0.002" frictionloss="0.0005"/>'
        + "".join(g)
        + "</body>"
    )
    world = []
    if abs(T[2, 2]) < 0.7:  # a screw in a wall: add the wall behind the head
        wall_c = T[:3, 3] + T[:3, :3] @ [0, 0, -hh - 0.011]
        world.append(
            f'<geom name="wall" type="box" size="0.3 0.3 0.01" pos="{_fmt(wall_c)}" '
            f'quat="{_fmt(R_to_quat(T[:3, :3]))}" {_ENV} rgba=".85 .85 .8 1"/>'
        )
    return _ManipXML(world, [body])


#: Each manipulandum's XML: (T_world_manip (4, 4), particles in the pot, rng) -> its part.
_MANIPULANDA: dict[str, Callable[[Array, int, np.random.Generator], _ManipXML]] = {
    "pot": _pot, "block": _block, "soft_block": _soft_block, "nail": _nail, "screw": _screw,
}


def _scene_xml(name: str, timestep_s: float, tool_assets: str, tool_body: str, world: list[str], bodies: list[str]) -> str:
    """The whole MJCF document: the world's geoms, the manipulandum's bodies, the mocap
    target and the tool welded to it."""
    return f"""<mujoco model="demo_{name}">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="{timestep_s}" integrator="implicitfast" gravity="0 0 -9.81" cone="elliptic"/>
  <asset>{tool_assets}</asset>
  <worldbody>
    <light pos="0 0 2" dir="0 0 -1"/>
    {''.join(world)}
    {''.join(bodies)}
    <body name="{TARGET_BODY}" mocap="true" pos="0 0 0.5"/>
    {tool_body}
  </worldbody>
  <equality><weld body1="{TARGET_BODY}" body2="{TOOL_BODY}" solref="{WELD_SOLREF[0]} {WELD_SOLREF[1]}" relpose="0 0 0 1 0 0 0"/></equality>
</mujoco>"""


def _geom_ids(model: mujoco.MjModel) -> tuple[frozenset[int], frozenset[int]]:
    """(the tool's geom ids, the manipulandum's: every other geom but the environment's)."""
    tool_bid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, TOOL_BODY)
    tool_geoms = frozenset(int(g) for g in range(model.ngeom) if model.geom_bodyid[g] == tool_bid)
    env = {mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, n) for n in ENV_GEOMS}
    manip_geoms = frozenset(int(g) for g in range(model.ngeom) if g not in tool_geoms and g not in env)
    return tool_geoms, manip_geoms


def build_scene(
    tool: ToolModel,
    manipulandum: str,
    T_world_manip: Array,
    rng: np.random.Generator,
    n_particles: int = 18,
    timestep_s: float = 0.002,
) -> Scene:
    """Compile the scene for ``manipulandum`` at ``T_world_manip`` (4, 4) with ``tool``.

    Args:
        tool: the (source) tool to drive.
        manipulandum: "pot", "block", "soft_block", "nail" or "screw".
        T_world_manip: where the manipulandum frame is (4, 4). For the screw, a z axis
            that is horizontal means a screw in a wall (the wall is added behind it).
        rng: seeded generator (particle placement).
        n_particles: particles in the pot.
        timestep_s: simulation step [s] (the project's control period, 2 ms).
    """
    T = np.asarray(T_world_manip, dtype=float)
    tool_assets, tool_body = _tool_xml(tool)
    if manipulandum not in _MANIPULANDA:
        raise ValueError(f"unknown manipulandum {manipulandum!r}; expected pot, block, soft_block, nail or screw")
    part = _MANIPULANDA[manipulandum](T, n_particles, rng)
    table = f'<geom name="table" type="box" size="1 1 0.02" pos="0 0 -0.02" {_ENV} rgba=".8 .75 .7 1"/>'
    xml = _scene_xml(manipulandum, timestep_s, tool_assets, tool_body, [table, *part.world], part.bodies)
    model = mujoco.MjModel.from_xml_string(xml)
    tool_geoms, manip_geoms = _geom_ids(model)
    return Scene(
        model=model,
        manipulandum=manipulandum,
        T_world_manip0=T,
        manip_body_frame_offset=part.offset,
        is_container=part.is_container,
        manip_geom_ids=manip_geoms,
        tool_geom_ids=tool_geoms,
    )

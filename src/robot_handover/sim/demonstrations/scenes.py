"""MuJoCo demonstration scenes: a weld-driven tool and one manipulandum per task (layer 8).

Every scene is in the common world frame of :mod:`robot_handover.sim.world` (z up, origin on
the floor): a table top at :data:`TABLE_TOP_Z_M` (the handover cell's table height,
``SceneConfig.table_height_m``; the floor, z = 0, is not drawn, nor are table legs or a
robot), on which the scripts place the manipulandum, a *mocap* body ``target`` that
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
from robot_handover.sim.scene import SceneConfig
from robot_handover.sim.world import LightParams, TableParams, add_light, add_table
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

#: Collision bits (contype, conaffinity) of the classes in the module docstring.
_TOOL = {"contype": 1, "conaffinity": 0}
_MANIP = {"contype": 2, "conaffinity": 3}
_ENV = {"contype": 2, "conaffinity": 2}
#: A manipulandum that touches only the tool (the screw: its hinge holds it, not the table).
_MANIP_TOOL_ONLY = {"contype": 0, "conaffinity": 1}
#: Names of the environment geoms (everything else but the tool is manipulandum).
ENV_GEOMS = ("table", "wall", "wood")
#: Height of the table top above the floor [m]: the handover cell's table.
TABLE_TOP_Z_M = SceneConfig().table_height_m
#: The environment's table (its top at :data:`TABLE_TOP_Z_M`) and light (2 m above the top).
_TABLE = TableParams(half_extents_m=(1.0, 1.0), center_xy_m=(0.0, 0.0), top_z_m=TABLE_TOP_Z_M,
                     rgba=(0.8, 0.75, 0.7, 1.0), contype=_ENV["contype"], conaffinity=_ENV["conaffinity"])
_LIGHT = LightParams(p_world_m=(0.0, 0.0, TABLE_TOP_Z_M + 2.0))
#: Where the tool and its target are put when the scene is built, before a script poses
#: them (half a metre above the table top).
_TOOL_START_M = (0.0, 0.0, TABLE_TOP_Z_M + 0.5)
_BOX, _CYLINDER, _SPHERE = mujoco.mjtGeom.mjGEOM_BOX, mujoco.mjtGeom.mjGEOM_CYLINDER, mujoco.mjtGeom.mjGEOM_SPHERE
#: Default size of a site (MuJoCo's) for sites given a radius only.
_SITE_SIZE = 0.005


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


def _g6(a: Array) -> list[float]:
    """The values of ``a`` rounded to 6 significant digits (the scenes' stated precision)."""
    return [float(f"{float(x):.6g}") for x in np.ravel(a)]


def _g6_pos(p: Array) -> list[float]:
    """The position ``p`` (3,) [m, world] with its height above the table top rounded to 6
    significant digits (:func:`_g6`), so a stated position is as precise at any table height."""
    q = np.asarray(p, dtype=float) - [0.0, 0.0, TABLE_TOP_Z_M]
    return [float(x) for x in np.asarray(_g6(q)) + [0.0, 0.0, TABLE_TOP_Z_M]]


def _f4(x: float) -> float:
    """``x`` rounded to 4 decimals [m]."""
    return float(f"{x:.4f}")


def _pose(T: Array) -> dict[str, list[float]]:
    """``pos`` and ``quat`` keyword arguments of the pose ``T`` (4, 4)."""
    return {"pos": _g6_pos(T[:3, 3]), "quat": _g6(R_to_quat(T[:3, :3]))}


def _add_tool(spec: mujoco.MjSpec, tool: ToolModel) -> None:
    """The tool as a free, gravity-compensated body of convex parts (the hull of each part's
    vertices)."""
    for i, part in enumerate(tool.parts):
        spec.add_mesh(name=f"tool_part{i}", uservert=_g6(np.asarray(part.mesh.vertices, dtype=float)))
    body = spec.worldbody.add_body(name=TOOL_BODY, pos=list(_TOOL_START_M), gravcomp=1.0)
    body.add_freejoint(name="tool_free")
    for i, part in enumerate(tool.parts):
        body.add_geom(name=f"tool_{i}_{part.name}", type=mujoco.mjtGeom.mjGEOM_MESH, meshname=f"tool_part{i}",
                      density=1000, friction=[0.6, 0.02, 0.002], condim=4, rgba=[0.6, 0.5, 0.4, 1], **_TOOL)


def _add_pot(spec: mujoco.MjSpec, T_world_manip: Array, n_particles: int, rng: np.random.Generator) -> None:
    """The static pot (bottom disc and 24 wall staves) and its free particles."""
    wb = spec.worldbody
    p = T_world_manip[:3, 3]
    r, h, t = POT_INNER_RADIUS_M, POT_HEIGHT_M, 0.006
    grey = [0.3, 0.3, 0.35, 1]
    wb.add_geom(name="pot_bottom", type=_CYLINDER, size=[_f4(r + t), 0.004, 0], pos=_g6_pos(p + [0, 0, -0.004]),
                rgba=grey, **_MANIP)
    n = 24
    half_w = (r + t) * np.tan(np.pi / n) + 0.001
    for k in range(n):
        a = 2 * np.pi * k / n
        c = p + [(r + t / 2) * np.cos(a), (r + t / 2) * np.sin(a), h / 2]
        q = R_to_quat(np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]]))
        wb.add_geom(name=f"pot_wall{k}", type=_BOX, size=[_f4(t / 2), _f4(half_w), _f4(h / 2)], pos=_g6_pos(c),
                    quat=_g6(q), rgba=grey, **_MANIP)
    rad = 0.012
    for k in range(n_particles):
        rr = (r - rad - 0.005) * np.sqrt(rng.uniform(0.0, 1.0))
        a = rng.uniform(0, 2 * np.pi)
        layer = k // 12
        c = p + [rr * np.cos(a), rr * np.sin(a), rad + 0.001 + layer * 2.1 * rad]
        body = wb.add_body(name=f"particle{k}", pos=_g6_pos(c))
        body.add_freejoint()
        body.add_geom(type=_SPHERE, size=[rad, 0, 0], density=1000, friction=[0.1, 0.005, 0.0001],
                      rgba=[0.2, 0.4, 0.9, 1], **_MANIP)


@dataclass(frozen=True, eq=False)
class _Manip:
    """What a manipulandum's builder tells the scene.

    Attributes:
        offset: pose of the manip frame in the manip body's frame (4, 4).
        is_container: True for the pot.
    """

    offset: Array = field(default_factory=lambda: np.eye(4))
    is_container: bool = False


def _pot(spec: mujoco.MjSpec, T: Array, n_particles: int, rng: np.random.Generator) -> _Manip:
    """The static pot holding ``n_particles`` free particles (placed with ``rng``)."""
    _add_pot(spec, T, n_particles, rng)
    return _Manip(is_container=True)


def _block(spec: mujoco.MjSpec, T: Array, n_particles: int, rng: np.random.Generator) -> _Manip:
    """The free block sliding on the table (frame at its bottom centre) and its goal site 12 cm ahead."""
    half = np.array([0.03, 0.03, 0.02])
    body_T = T.copy()
    body_T[:3, 3] = T[:3, 3] + T[:3, :3] @ [0, 0, half[2]]
    offset = np.eye(4)
    offset[:3, 3] = [0, 0, -half[2]]
    spec.worldbody.add_site(name="goal", pos=_g6_pos(T[:3, 3] + [0.12, 0, 0.001]), size=[0.01, _SITE_SIZE, _SITE_SIZE],
                            rgba=[0, 1, 0, 0.5])
    body = spec.worldbody.add_body(name=MANIP_BODY, **_pose(body_T))
    body.add_freejoint()
    body.add_geom(name="block", type=_BOX, size=_g6(half), density=600, friction=[0.4, 0.005, 0.0001],
                  rgba=[0.9, 0.5, 0.2, 1], **_MANIP)
    return _Manip(offset)


def _soft_block(spec: mujoco.MjSpec, T: Array, n_particles: int, rng: np.random.Generator) -> _Manip:
    """The static soft block (frame at its top-face centre)."""
    half = np.array([0.05, 0.04, 0.025])
    c = T[:3, 3] + T[:3, :3] @ [0, 0, -half[2]]
    spec.worldbody.add_geom(name="soft_block", type=_BOX, size=_g6(half), pos=_g6_pos(c),
                            quat=_g6(R_to_quat(T[:3, :3])),
                            solref=[0.02, 1], solimp=[0.5, 0.9, 0.01, 0.5, 2.0], rgba=[0.95, 0.9, 0.6, 1], **_MANIP)
    return _Manip()


def _nail(spec: mujoco.MjSpec, T: Array, n_particles: int, rng: np.random.Generator) -> _Manip:
    """The static nail (frame at the top of its head) in a wooden block."""
    wb = spec.worldbody
    q = _g6(R_to_quat(T[:3, :3]))
    head = T[:3, 3] + T[:3, :3] @ [0, 0, -0.002]
    shank = T[:3, 3] + T[:3, :3] @ [0, 0, -0.014]
    wood = T[:3, 3] + T[:3, :3] @ [0, 0, -0.044]
    metal = [0.5, 0.5, 0.55, 1]
    wb.add_geom(name="nail_head", type=_CYLINDER, size=[0.006, 0.002, 0], pos=_g6_pos(head), quat=q, rgba=metal,
                **_MANIP)
    wb.add_geom(name="nail_shank", type=_CYLINDER, size=[0.0015, 0.012, 0], pos=_g6_pos(shank), quat=q, rgba=metal,
                **_MANIP)
    wb.add_geom(name="wood", type=_BOX, size=[0.05, 0.05, 0.02], pos=_g6_pos(wood), quat=q, rgba=[0.6, 0.45, 0.3, 1],
                **_ENV)
    return _Manip()


def _screw(spec: mujoco.MjSpec, T: Array, n_particles: int, rng: np.random.Generator) -> _Manip:
    """The slotted screw on its hinge (frame at the top of the head); a wall behind it when
    its axis is horizontal."""
    rh, hh, sw, sd = SCREW_HEAD_RADIUS_M, SCREW_HEAD_HEIGHT_M, SCREW_SLOT_WIDTH_M, SCREW_SLOT_DEPTH_M
    half_side = (2 * rh - sw) / 4  # each head half spans y in [sw/2, rh]
    yc = sw / 2 + half_side
    if abs(T[2, 2]) < 0.7:  # a screw in a wall: add the wall behind the head
        wall_c = T[:3, 3] + T[:3, :3] @ [0, 0, -hh - 0.011]
        spec.worldbody.add_geom(name="wall", type=_BOX, size=[0.3, 0.3, 0.01], pos=_g6_pos(wall_c),
                                quat=_g6(R_to_quat(T[:3, :3])), rgba=[0.85, 0.85, 0.8, 1], **_ENV)
    body = spec.worldbody.add_body(name=MANIP_BODY, **_pose(T))
    body.add_joint(name="screw_hinge", type=mujoco.mjtJoint.mjJNT_HINGE, axis=[0, 0, 1], damping=0.002,
                   frictionloss=0.0005)
    brass = {"rgba": [0.7, 0.7, 0.2, 1], **_MANIP_TOOL_ONLY}
    # The head: a solid base below the slot and two halves beside it (the slot along x).
    body.add_geom(name="screw_base", type=_CYLINDER, size=[rh, (hh - sd) / 2, 0], pos=[0, 0, -sd - (hh - sd) / 2], **brass)
    body.add_geom(name="screw_half_a", type=_BOX, size=[rh * 0.9, half_side, sd / 2], pos=[0, yc, -sd / 2], **brass)
    body.add_geom(name="screw_half_b", type=_BOX, size=[rh * 0.9, half_side, sd / 2], pos=[0, -yc, -sd / 2], **brass)
    body.add_geom(name="screw_shank", type=_CYLINDER, size=[0.0025, 0.01, 0], pos=[0, 0, -hh - 0.01], **brass)
    return _Manip()


#: Each manipulandum's builder: (spec, T_world_manip (4, 4), particles in the pot, rng) -> what it is.
_MANIPULANDA: dict[str, Callable[[mujoco.MjSpec, Array, int, np.random.Generator], _Manip]] = {
    "pot": _pot, "block": _block, "soft_block": _soft_block, "nail": _nail, "screw": _screw,
}


def _scene_spec(name: str, timestep_s: float) -> mujoco.MjSpec:
    """The empty scene: options (implicit-fast, elliptic cones, radians), light and table."""
    spec = mujoco.MjSpec()
    spec.modelname = f"demo_{name}"
    spec.compiler.degree = False
    spec.compiler.autolimits = True
    spec.option.timestep = timestep_s
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.option.gravity = [0, 0, -9.81]
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    add_light(spec, _LIGHT)
    add_table(spec, _TABLE)
    return spec


def _weld(spec: mujoco.MjSpec) -> None:
    """The soft weld holding the tool at the target (relative pose identity)."""
    weld = spec.add_equality(type=mujoco.mjtEq.mjEQ_WELD, objtype=mujoco.mjtObj.mjOBJ_BODY, name1=TARGET_BODY,
                             name2=TOOL_BODY, solref=list(WELD_SOLREF))
    weld.data = [0, 0, 0, 0, 0, 0, 1, 0, 0, 0, 1, 0]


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
    if manipulandum not in _MANIPULANDA:
        raise ValueError(f"unknown manipulandum {manipulandum!r}; expected pot, block, soft_block, nail or screw")
    spec = _scene_spec(manipulandum, timestep_s)
    part = _MANIPULANDA[manipulandum](spec, T, n_particles, rng)
    spec.worldbody.add_body(name=TARGET_BODY, mocap=True, pos=list(_TOOL_START_M))
    _add_tool(spec, tool)
    _weld(spec)
    model = spec.compile()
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

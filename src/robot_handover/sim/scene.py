"""The handover cell as a MuJoCo spec: robot, table, tool, receiver, camera.

World frame: z up, origin on the floor below the robot base; the robot stands on
the table top at (0, 0, table height) facing +x; the table extends in front of it;
the receiver stands on the +y side. All lengths in metres.

Collision groups (contype / conaffinity bits): 1 = robot, table, tool; 2 = the
receiver's hand. The robot's collision geoms also carry conaffinity bit 2, so
the hand touches the robot (and that contact is detected) but passes through the
tool, which it holds through a weld constraint instead (see ``receiver``).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import mujoco
import numpy as np

from robot_handover.robot.description import RobotMount
from robot_handover.sim import receiver as rx
from robot_handover.sim.world import (
    COLLISION_ONLY_GROUP,  # noqa: F401 (re-exported, with MIN_PART_THICKNESS_M and collision_hull)
    MIN_PART_THICKNESS_M,
    CameraParams,
    FloorParams,
    LightParams,
    PropsParams,
    RobotParams,
    TableLegs,
    TableParams,
    ToolBodyParams,
    add_camera,
    add_floor,
    add_light,
    add_table,
    add_task_props,
    add_tool_body,
    collision_hull,
    robot_world,
)
from robot_handover.tools.model import ToolModel

TOOL_BODY = "tool"
HAND_BODY = "receiver/palm"
HAND_WELD = "receiver/grasp"
SCENE_CAMERA = "rgbd"
VIDEO_CAMERA = "overview"
#: A close view of the hand-off region between the robot and the receiver's resting hand.
CLOSE_CAMERA = "handover_close"
HAND_BIT = 2
#: Height of the receiver's upper body (a seated adult's chest, on the torso's axis at
#: ``SceneConfig.receiver_body_xy_m``) above the table top [m].
RECEIVER_CHEST_ABOVE_TABLE_M = 0.45


@dataclass(frozen=True)
class SceneConfig:
    """Layout of the cell.

    Attributes:
        table_height_m: height of the table top above the floor [m].
        table_half_extents_m: table top half sizes (x, y) [m]; the table centre is at
            ``table_center_xy_m``.
        table_center_xy_m: table centre (x, y) [m].
        camera_pos_m: RGB-D camera position [m]; camera_target_m: the point it looks at.
        camera_fovy_deg: vertical field of view [deg] (58 deg ~ a RealSense D435 colour).
        camera_resolution: (width, height) [px].
        receiver_body_xy_m: where the receiver stands (x, y) [m] (torso axis).
        tool_friction: sliding, torsional, rolling friction of the tool's geoms against the
            table (condim 4). Against the pads the pads' own friction applies (they have
            contact priority; see ``robot.description.PAD_TORSIONAL_FRICTION_M``).
        props: static task props of 000's level III beside the receiver, by name
            (:data:`robot_handover.sim.task_props.PROPS`: ``screw_table``, ``screw_wall``,
            ``xylophone_0``, ``xylophone_90``).
        noslip_iterations: MuJoCo's no-slip solver passes after each step (0: off). The
            soft friction of the pads' soft-finger contacts lets a held tool creep about
            the closing axis under its weight's moment, well inside its friction limits: a
            screwdriver turned 1.3 deg/s in the pads (10 mm, 6.5 deg over a 4.5 s carry to a
            person who asks and waits, seed 5000 of the benchmark's people split); with 5
            passes 2 mm, 0.5 deg, for ~5 % more CPU a step (MuJoCo's documentation: the
            no-slip solver removes the slip that soft constraints allow).
    """

    table_height_m: float = 0.75
    table_half_extents_m: tuple[float, float] = (0.55, 0.75)
    table_center_xy_m: tuple[float, float] = (0.45, 0.0)
    camera_pos_m: tuple[float, float, float] = (1.05, 0.0, 1.55)
    camera_target_m: tuple[float, float, float] = (0.48, -0.05, 0.75)
    camera_fovy_deg: float = 58.0
    camera_resolution: tuple[int, int] = (640, 480)
    receiver_body_xy_m: tuple[float, float] = (0.50, 0.95)
    tool_friction: tuple[float, float, float] = (1.0, 0.02, 0.0001)
    timestep_s: float = 0.002
    extra: dict = field(default_factory=dict)
    props: tuple[str, ...] = ()
    noslip_iterations: int = 5


def _add_tool(spec: mujoco.MjSpec, tool: ToolModel, cfg: SceneConfig) -> None:
    """The tool as a free body above the table (:func:`robot_handover.sim.world.add_tool_body`)."""
    add_tool_body(spec, tool, ToolBodyParams(p_world_m=(0.45, -0.2, cfg.table_height_m + 0.1),
                                             friction=tuple(cfg.tool_friction), name=TOOL_BODY))


def _add_receiver(spec: mujoco.MjSpec, cfg: SceneConfig) -> None:
    bx, by = cfg.receiver_body_xy_m
    skin = [0.87, 0.70, 0.58, 1.0]
    torso = spec.worldbody.add_body(name="receiver/torso", pos=[bx, by, cfg.table_height_m + 0.25])
    torso.add_geom(type=mujoco.mjtGeom.mjGEOM_CAPSULE, size=[0.16, 0.35, 0], rgba=[0.25, 0.35, 0.55, 1],
                   contype=HAND_BIT, conaffinity=HAND_BIT)
    torso.add_geom(type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[0.11, 0, 0], pos=[0, 0, 0.62], rgba=skin,
                   contype=HAND_BIT, conaffinity=HAND_BIT)
    hx, hy, hz = rx.PALM_HALF_EXTENTS
    palm = spec.worldbody.add_body(name=HAND_BODY, mocap=True, pos=[bx, by - 0.25, cfg.table_height_m + 0.2])
    palm.add_geom(name="receiver/palm_geom", type=mujoco.mjtGeom.mjGEOM_BOX, size=[hx, hy, hz], rgba=skin,
                  contype=HAND_BIT, conaffinity=HAND_BIT)
    palm.add_site(name="receiver/palm_site", size=[0.004] * 3, group=4)
    for name, length in rx.segment_lengths().items():
        seg = spec.worldbody.add_body(name=f"receiver/{name}", mocap=True, pos=[bx, by - 0.25, cfg.table_height_m + 0.2])
        seg.add_geom(name=f"receiver/{name}_geom", type=mujoco.mjtGeom.mjGEOM_CAPSULE,
                     fromto=[0, 0, 0, length, 0, 0], size=[rx.FINGER_RADIUS, 0, 0], rgba=skin,
                     contype=HAND_BIT, conaffinity=HAND_BIT)
    weld = spec.add_equality(name=HAND_WELD, type=mujoco.mjtEq.mjEQ_WELD, objtype=mujoco.mjtObj.mjOBJ_BODY,
                             name1=HAND_BODY, name2=TOOL_BODY)
    weld.active = False
    # A human grip is compliant (time constant 60 ms, critically damped): it catches the
    # tool without the impulse a rigid constraint would give.
    weld.solref = [0.06, 1.0]
    weld.solimp = [0.9, 0.95, 0.001, 0.5, 2.0]


#: The cell's fixed lights and views: the sun and a fill light; the video overview and the
#: close view of the hand-off region (position, target [m], vertical field of view [deg]).
_LIGHTS = (
    LightParams(name="sun", p_world_m=(0.5, 0.0, 3.0), dir_world=(0, 0, -1), diffuse=(0.7, 0.7, 0.7), directional=True),
    LightParams(name="fill", p_world_m=(1.5, 1.5, 2.0), dir_world=(-0.5, -0.5, -0.6), diffuse=(0.3, 0.3, 0.3)),
)
_VIEWS = (
    CameraParams(VIDEO_CAMERA, (1.55, -1.15, 1.65), (0.45, 0.25, 0.9), fovy_deg=50.0),
    CameraParams(CLOSE_CAMERA, (1.0, 0.12, 1.38), (0.38, 0.55, 1.0), fovy_deg=40.0),
)


def table_params(cfg: SceneConfig) -> TableParams:
    """The cell's table (top at ``cfg.table_height_m``, on four legs) as fixture parameters."""
    return TableParams(half_extents_m=tuple(cfg.table_half_extents_m), center_xy_m=tuple(cfg.table_center_xy_m),
                       top_z_m=cfg.table_height_m, friction=(0.8, 0.005, 0.0001), legs=TableLegs())


def build_scene_spec(tool: ToolModel, cfg: SceneConfig = SceneConfig()) -> mujoco.MjSpec:
    """The whole cell with ``tool`` on the table (its pose is set by the cell at reset)."""
    spec = robot_world(RobotParams(RobotMount((0.0, 0.0, cfg.table_height_m), -np.pi / 2), cfg.timestep_s))
    spec.option.noslip_iterations = int(cfg.noslip_iterations)
    spec.visual.global_.offwidth = max(1280, cfg.camera_resolution[0])
    spec.visual.global_.offheight = max(960, cfg.camera_resolution[1])
    # Robot collision geoms also touch the hand (bit 2).
    for g in spec.geoms:
        if g.contype & 1 and g.group == 3:
            g.conaffinity = 1 | HAND_BIT
    for light in _LIGHTS:
        add_light(spec, light)
    add_floor(spec, FloorParams())
    add_table(spec, table_params(cfg))
    add_camera(spec, CameraParams(SCENE_CAMERA, tuple(cfg.camera_pos_m), tuple(cfg.camera_target_m), fovy_deg=cfg.camera_fovy_deg))
    for view in _VIEWS:
        add_camera(spec, view)
    _add_tool(spec, tool, cfg)
    _add_receiver(spec, cfg)
    if cfg.props:
        add_task_props(spec, PropsParams(tuple(cfg.props), cfg.table_height_m))
    return spec

"""The tool-use cell of paper 004 as a MuJoCo spec: the UR5e + 2F-85 on a table, a
cylindrical object that slides on it, a flat goal disc, the two boxes of Task B's
channel, and the candidate objects lying on the table with their handles up.

World frame: z up, origin at the robot base on the table top (the table top is
``z = 0``), the table in front of the robot along +x (paper 004 §III-A: "x towards
the table in front of the robot, y towards the left arm, z upwards"). This is the frame of
:mod:`robot_handover.sim.world` shifted down to the table top: the cell has no floor, and
the executor, the planners' clouds and the tool-use study all work in this frame, so the
scene keeps it (the fixtures take world positions: the table's ``top_z_m`` is 0 here).

Candidates lie in slots beside the robot (left and right of the task area), their
handles about ``slot_radius_m`` from the base and their sticks pointing away from it,
so every handle is within the arm's reach (§III-B's presentation rules) and no
candidate lies in the task area.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
from numpy.typing import NDArray

from robot_handover.geometry.transforms import R_from_axis_angle, make_T
from robot_handover.robot.description import RobotMount
from robot_handover.sim.tool_use.tools import ProceduralTool
from robot_handover.sim.world import (
    CameraParams,
    LightParams,
    RobotParams,
    TableParams,
    add_camera,
    add_light,
    add_table,
    robot_world,
)

Array = NDArray[np.float64]

OBJECT_BODY = "object"
GOAL_BODY = "goal"
CANDIDATE_PREFIX = "cand"
WALL_PREFIX = "wall"
CAMERA = "overview"
#: The robot's RGB-D camera over the table (paper 004 §III-C segments its cloud).
RGBD_CAMERA = "rgbd"
#: Height of Task B's boxes [m].
CHANNEL_HEIGHT_M = 0.08
#: Colours (RGBA): the yellow object, the black goal disc, Task B's orange (cardboard) boxes,
#: the blue candidates. Their materials are matte (cardboard, painted and printed plastic):
#: a glossy top face under the lamp over the table renders white-washed, and a camera
#: looking down at it would read an orange box as yellow.
OBJECT_RGBA = (0.95, 0.8, 0.1, 1.0)
GOAL_RGBA = (0.1, 0.1, 0.1, 1.0)
WALL_RGBA = (0.85, 0.55, 0.25, 1.0)
CANDIDATE_RGBA = (0.2, 0.4, 0.85, 1.0)


@dataclass(frozen=True)
class ObjectSpec:
    """The object to be moved (paper: a cylinder of 8 cm diameter, 10 cm high; ours is
    the brief's ~6 cm so that it fits the open 2F-85's 85 mm "U").

    Attributes:
        radius_m: cylinder radius [m].
        height_m: cylinder height [m].
        mass_kg: mass [kg] (a small plastic container).
        friction: sliding friction with the table [-]. MuJoCo takes the larger of the two
            geoms' coefficients; table and object both carry it. 0.3 (plastic on a coated
            table top) keeps the object from tipping when pushed at half its height
            (it tips only when mu > radius / contact height = 0.6).
    """

    radius_m: float = 0.03
    height_m: float = 0.08
    mass_kg: float = 0.2
    friction: float = 0.3


@dataclass(frozen=True)
class Channel:
    """Task B's two boxes: the channel runs along +x from ``mouth_x_m``.

    Attributes:
        mouth_x_m: x of the boxes' near faces [m].
        center_y_m: y of the channel's middle [m].
        width_m: ``w_c``, the gap between the boxes [m].
        length_m: the boxes' length along x [m].
        height_m: the boxes' height [m].
        thickness_m: the boxes' thickness along y [m].
    """

    mouth_x_m: float
    center_y_m: float
    width_m: float
    length_m: float = 0.30
    height_m: float = CHANNEL_HEIGHT_M
    thickness_m: float = 0.10


@dataclass(frozen=True)
class ToolUseSceneConfig:
    """Cell settings.

    Attributes:
        table_half_extents_m: table top half sizes (x, y) [m]; the table reaches 1 m
            behind the base so that a long tool in a rear slot lies on it.
        table_center_xy_m: table centre (x, y) [m].
        table_friction: sliding friction of the table top [-] (see ``ObjectSpec.friction``).
        timestep_s: physics and control period [s] (the project's 500 Hz).
        candidate_friction: sliding friction of the candidate objects [-] (3D-printed plastic).
        candidate_density: density of the candidates [kg/m^3] (PLA at ~30 % infill).
        slot_radius_m: distance of the candidates' handles from the robot base [m].
        slot_angles_rad: bearing of each slot from +x [rad]; positive to the left.
        rgbd_p_world_m: position (3,) of the RGB-D camera [m]; it looks straight down at
            ``rgbd_target_world_m`` (3,) [m] with the image's x along world +x.
        rgbd_fovy_deg: its vertical field of view [deg]; rgbd_size_px: (width, height) [px].
            1.5 m above the table, 75° x 1280 x 960 px covers x in [-1.2, 1.9] m and
            y in [-1.15, 1.15] m (every slot, its longest stick, the farthest object and
            goal) at ~2.4 mm per pixel; the depth model's axial noise is ~3.5 mm there
            (Nguyen et al. 2012 at 1.5 m).
    """

    table_half_extents_m: tuple[float, float] = (1.3, 1.2)
    table_center_xy_m: tuple[float, float] = (0.3, 0.0)
    table_friction: float = 0.3
    timestep_s: float = 0.002
    candidate_friction: float = 0.5
    candidate_density: float = 400.0
    slot_radius_m: float = 0.42
    slot_angles_rad: tuple[float, ...] = (1.05, -1.05, 1.48, -1.48, 1.92, -1.92, 2.3, -2.3)
    rgbd_p_world_m: tuple[float, float, float] = (0.35, 0.0, 1.5)
    rgbd_target_world_m: tuple[float, float, float] = (0.35, 0.0, 0.0)
    rgbd_fovy_deg: float = 75.0
    rgbd_size_px: tuple[int, int] = (1280, 960)


def slot_pose(config: ToolUseSceneConfig, slot: int, yaw_jitter_rad: float = 0.0) -> Array:
    """Pose (4, 4) of a candidate's frame (handle foot on the table, x along its stick)
    in slot ``slot``: the stick points radially away from the robot, turned by the jitter."""
    if not 0 <= slot < len(config.slot_angles_rad):
        raise ValueError(f"slot {slot} out of range 0..{len(config.slot_angles_rad) - 1}")
    a = config.slot_angles_rad[slot]
    p = config.slot_radius_m * np.array([np.cos(a), np.sin(a), 0.0])
    return make_T(R_from_axis_angle([0.0, 0.0, 1.0], a + yaw_jitter_rad), p)


def build_tool_use_spec(
    candidates: list[tuple[ProceduralTool, Array]],
    obj: ObjectSpec = ObjectSpec(),
    channel: Channel | None = None,
    p_goal_xy: tuple[float, float] = (0.6, 0.0),
    config: ToolUseSceneConfig = ToolUseSceneConfig(),
) -> mujoco.MjSpec:
    """The cell with the candidates (each with its pose (4, 4) in the world) lying on the table.

    Bodies: ``object`` (free cylinder), ``goal`` (visual disc, no collision),
    ``cand<i>`` (free, one box geom per part), ``wall0``/``wall1`` (static boxes of the channel).
    """
    spec = robot_world(RobotParams(RobotMount((0.0, 0.0, 0.0), -np.pi / 2), config.timestep_s))
    wb = spec.worldbody
    add_table(spec, TableParams(half_extents_m=tuple(config.table_half_extents_m),
                                center_xy_m=tuple(config.table_center_xy_m), top_z_m=0.0, rgba=(0.93, 0.93, 0.9, 1),
                                friction=(config.table_friction, 0.005, 0.0001)))
    add_light(spec, LightParams(p_world_m=(0.5, 0.0, 2.5), dir_world=(0, 0, -1), diffuse=(0.8, 0.8, 0.8)))
    add_camera(spec, CameraParams(CAMERA, (0.55, -1.6, 1.6), (0.55, 0.1, 0.0)))
    add_camera(spec, CameraParams(RGBD_CAMERA, tuple(config.rgbd_p_world_m), tuple(config.rgbd_target_world_m),
                                  fovy_deg=config.rgbd_fovy_deg))
    spec.visual.global_.offwidth = max(int(spec.visual.global_.offwidth), int(config.rgbd_size_px[0]))
    spec.visual.global_.offheight = max(int(spec.visual.global_.offheight), int(config.rgbd_size_px[1]))
    for name, rgba in (("object", OBJECT_RGBA), ("goal", GOAL_RGBA), ("wall", WALL_RGBA), ("candidate", CANDIDATE_RGBA)):
        spec.add_material(name=f"{name}_matte", rgba=list(rgba), specular=0.0, shininess=0.0, reflectance=0.0)
    body = wb.add_body(name=OBJECT_BODY, pos=[0.6, 0.0, obj.height_m / 2])
    body.add_freejoint()
    body.add_geom(type=mujoco.mjtGeom.mjGEOM_CYLINDER, size=[obj.radius_m, obj.height_m / 2, 0], mass=obj.mass_kg,
                  rgba=list(OBJECT_RGBA), material="object_matte", friction=[obj.friction, 0.005, 0.0001], condim=4)
    goal = wb.add_body(name=GOAL_BODY, pos=[p_goal_xy[0], p_goal_xy[1], 0.0005])
    goal.add_geom(type=mujoco.mjtGeom.mjGEOM_CYLINDER, size=[0.025, 0.0005, 0], rgba=list(GOAL_RGBA), material="goal_matte",
                  contype=0, conaffinity=0)
    if channel is not None:
        for i, s in enumerate((-1.0, 1.0)):
            y = channel.center_y_m + s * (channel.width_m / 2 + channel.thickness_m / 2)
            wb.add_geom(name=f"{WALL_PREFIX}{i}", type=mujoco.mjtGeom.mjGEOM_BOX,
                        size=[channel.length_m / 2, channel.thickness_m / 2, channel.height_m / 2],
                        pos=[channel.mouth_x_m + channel.length_m / 2, y, channel.height_m / 2],
                        rgba=list(WALL_RGBA), material="wall_matte", friction=[0.3, 0.005, 0.0001])
    for i, (tool, T) in enumerate(candidates):
        b = wb.add_body(name=f"{CANDIDATE_PREFIX}{i}", pos=list(T[:3, 3] + [0, 0, 0.0005]), quat=list(_quat(T[:3, :3])))
        b.add_freejoint()
        for box in tool.boxes:
            b.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=list(box.half), pos=list(box.center),
                       density=config.candidate_density, rgba=list(CANDIDATE_RGBA), material="candidate_matte",
                       friction=[config.candidate_friction, 0.005, 0.0001], condim=4)
    return spec


def _quat(R: Array) -> Array:
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.asarray(R, float).ravel())
    return q


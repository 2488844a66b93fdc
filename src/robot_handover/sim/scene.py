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
import trimesh

from robot_handover.robot.description import RobotMount, build_robot_spec
from robot_handover.sim import receiver as rx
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


def _look_at_quat(pos: np.ndarray, target: np.ndarray) -> list[float]:
    """MuJoCo camera quaternion looking from ``pos`` at ``target`` (camera -z forward, y up)."""
    from robot_handover.geometry import R_to_quat

    fwd = target - pos
    fwd /= np.linalg.norm(fwd)
    z = -fwd
    x = np.cross(np.array([0.0, 0.0, 1.0]), z)
    if np.linalg.norm(x) < 1e-6:
        x = np.array([1.0, 0.0, 0.0])
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    return R_to_quat(np.column_stack([x, y, z])).tolist()


#: Thinnest collision shape of a tool part [m]: a flatter part (coplanar vertices, whose
#: hull MuJoCo cannot compute) collides as a box this thick around it.
MIN_PART_THICKNESS_M = 0.001


def collision_hull(mesh: trimesh.Trimesh) -> trimesh.Trimesh:
    """The convex collision shape of one tool part: its convex hull, or, when the part is
    flat or degenerate (hull thinner than :data:`MIN_PART_THICKNESS_M`, or none), its
    minimum-volume box grown to that thickness (so a cut face or a sheet builds)."""
    from robot_handover.geometry.bbox import min_volume_obb

    try:
        hull = mesh.convex_hull
        # A slab of thickness t has volume ~ t x area / 2: the hull's mean thickness.
        if len(hull.faces) >= 4 and hull.area > 0 and 2.0 * hull.volume / hull.area >= 0.5 * MIN_PART_THICKNESS_M:
            return hull
    except Exception:  # qhull on a degenerate point set: the box below
        pass
    box = min_volume_obb(np.asarray(mesh.vertices, float))
    ext = np.maximum(np.asarray(box.extents_m, float), MIN_PART_THICKNESS_M)
    return trimesh.creation.box(extents=ext, transform=box.T_world_box)


def _add_tool(spec: mujoco.MjSpec, tool: ToolModel, cfg: SceneConfig) -> None:
    body = spec.worldbody.add_body(name=TOOL_BODY, pos=[0.45, -0.2, cfg.table_height_m + 0.1])
    body.add_freejoint(name="tool_free")
    body.explicitinertial = True
    body.mass = float(tool.mass_kg)
    body.ipos = np.asarray(tool.com_tool_m, float).tolist()
    I = np.asarray(tool.inertia_com_kgm2, float)
    body.fullinertia = [I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2]]
    for i, part in enumerate(tool.parts):
        mesh_name = f"tool_part{i}_{part.name}"
        hull = collision_hull(part.mesh)
        spec.add_mesh(name=mesh_name, uservert=np.asarray(hull.vertices, float).ravel().tolist(),
                      userface=np.asarray(hull.faces, int).ravel().tolist())
        rgba = tool.rgba.get(part.name, (0.8, 0.2, 0.2, 1.0) if part.hazardous else (0.55, 0.45, 0.35, 1.0))
        shown = _part_is_convex(part.mesh)
        body.add_geom(name=f"tool/{part.name}", type=mujoco.mjtGeom.mjGEOM_MESH, meshname=mesh_name,
                      rgba=list(rgba), friction=list(cfg.tool_friction), condim=4, contype=1, conaffinity=1,
                      density=0.0, group=0 if shown else COLLISION_ONLY_GROUP)
        if not shown:
            _add_visual_part(spec, body, part.mesh, f"{mesh_name}_visual", f"tool_visual/{part.name}", rgba)
    body.add_site(name="tool_origin", size=[0.004] * 3, group=4)


#: Geom group of collision shapes that the cameras do not see (MuJoCo renders groups 0-2 by
#: default; the robot's collision geoms are in this group too).
COLLISION_ONLY_GROUP = 3


def _part_is_convex(mesh: trimesh.Trimesh) -> bool:
    """True when a part's collision hull is its own surface (a convex, watertight part), so
    the hull is what a camera sees."""
    try:
        return bool(mesh.is_watertight and mesh.is_convex)
    except Exception:  # a degenerate mesh: rendered as it is, beside its collision box
        return False


def _add_visual_part(spec: mujoco.MjSpec, body: mujoco.MjsBody, mesh: trimesh.Trimesh, mesh_name: str,
                     geom_name: str, rgba) -> None:
    """A non-colliding geom with the part's own surface, so that the camera sees the tool's
    shape rather than its convex collision hull (a non-convex scanned part's hull is up to
    2.4x its volume: the Workshop hammer's head). Shell inertia: a scan need not be closed;
    the body's inertia is given explicitly anyway."""
    spec.add_mesh(name=mesh_name, uservert=np.asarray(mesh.vertices, float).ravel().tolist(),
                  userface=np.asarray(mesh.faces, int).ravel().tolist(),
                  inertia=mujoco.mjtMeshInertia.mjMESH_INERTIA_SHELL)
    body.add_geom(name=geom_name, type=mujoco.mjtGeom.mjGEOM_MESH, meshname=mesh_name, rgba=list(rgba),
                  contype=0, conaffinity=0, density=0.0, group=0)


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


def build_scene_spec(tool: ToolModel, cfg: SceneConfig = SceneConfig()) -> mujoco.MjSpec:
    """The whole cell with ``tool`` on the table (its pose is set by the cell at reset)."""
    spec = build_robot_spec(RobotMount((0.0, 0.0, cfg.table_height_m), -np.pi / 2))
    spec.option.timestep = cfg.timestep_s
    spec.visual.global_.offwidth = max(1280, cfg.camera_resolution[0])
    spec.visual.global_.offheight = max(960, cfg.camera_resolution[1])
    # Robot collision geoms also touch the hand (bit 2).
    for g in spec.geoms:
        if g.contype & 1 and g.group == 3:
            g.conaffinity = 1 | HAND_BIT
    wb = spec.worldbody
    wb.add_light(name="sun", pos=[0.5, 0.0, 3.0], dir=[0, 0, -1], type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL, diffuse=[0.7, 0.7, 0.7])
    wb.add_light(name="fill", pos=[1.5, 1.5, 2.0], dir=[-0.5, -0.5, -0.6], diffuse=[0.3, 0.3, 0.3])
    wb.add_geom(name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[3, 3, 0.1], rgba=[0.6, 0.6, 0.62, 1])
    tx, ty = cfg.table_half_extents_m
    cx, cy = cfg.table_center_xy_m
    wb.add_geom(name="table", type=mujoco.mjtGeom.mjGEOM_BOX, size=[tx, ty, 0.02],
                pos=[cx, cy, cfg.table_height_m - 0.02], rgba=[0.78, 0.72, 0.62, 1], friction=[0.8, 0.005, 0.0001])
    for sx in (-1, 1):
        for sy in (-1, 1):
            wb.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.03, 0.03, (cfg.table_height_m - 0.04) / 2],
                        pos=[cx + sx * (tx - 0.05), cy + sy * (ty - 0.05), (cfg.table_height_m - 0.04) / 2],
                        rgba=[0.4, 0.35, 0.3, 1], contype=0, conaffinity=0)
    cam_pos = np.asarray(cfg.camera_pos_m, float)
    wb.add_camera(name=SCENE_CAMERA, pos=cam_pos.tolist(), quat=_look_at_quat(cam_pos, np.asarray(cfg.camera_target_m, float)),
                  fovy=cfg.camera_fovy_deg)
    ov = np.array([1.55, -1.15, 1.65])
    wb.add_camera(name=VIDEO_CAMERA, pos=ov.tolist(), quat=_look_at_quat(ov, np.array([0.45, 0.25, 0.9])), fovy=50.0)
    close = np.array([1.0, 0.12, 1.38])
    wb.add_camera(name=CLOSE_CAMERA, pos=close.tolist(), quat=_look_at_quat(close, np.array([0.38, 0.55, 1.0])), fovy=40.0)
    _add_tool(spec, tool, cfg)
    _add_receiver(spec, cfg)
    if cfg.props:
        from robot_handover.sim.task_props import add_props

        add_props(spec, tuple(cfg.props), cfg.table_height_m)
    return spec

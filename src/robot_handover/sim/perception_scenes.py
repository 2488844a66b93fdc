"""Small MuJoCo scenes for perception: a table, an RGB-D camera and one tool.

The camera is data (:class:`CameraSpec`: pinhole intrinsics and the pose
``T_world_camera`` in the OpenCV convention x right, y down, z forward). MuJoCo
cameras look along their -z axis with y up, so the MuJoCo camera frame is the
OpenCV one rotated by π about x: ``R_world_cammj = R_world_camcv · diag(1, -1, -1)``.

Depth: :class:`mujoco.Renderer` with depth rendering already linearises the
OpenGL depth buffer to metres along the optical axis (``znear / (1 − d (1 − znear/zfar))``
scaled by the model extent); what reaches the far plane (nothing hit) is reported
as 0 here, as a sensor reports a missing pixel. The realistic sensor model of
:mod:`robot_handover.sim.depth_model` is applied on top.

The tool rests on the table in one of its stable poses (trimesh's quasi-static
analysis of the convex hull), at a random yaw and position in the placement region.

World frame: the common frame of :mod:`robot_handover.sim.world` (z up, the floor the plane
z = 0). The table top is at ``table_top_z``, by default the handover cell's table height
(:data:`TABLE_TOP_Z_M`, ``SceneConfig.table_height_m``); the default camera, the light and
the tool's placements are stated relative to the table top. Perception crops its cloud to a
workspace box in the world: :func:`scene_perception_config` gives the perception settings
whose box lies on this table (the default :class:`~robot_handover.perception.cloud.CloudConfig`
box is stated for a table top at z = 0).
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING

import mujoco
import numpy as np
import trimesh
from numpy.typing import NDArray

from robot_handover.geometry.transforms import R_from_axis_angle, R_to_quat, make_T
from robot_handover.perception.cloud import CloudConfig
from robot_handover.signals import CameraIntrinsics, RGBDFrame
from robot_handover.sim.depth_model import DepthNoiseConfig, apply_depth_model
from robot_handover.sim.scene import SceneConfig
from robot_handover.sim.world import (
    ROLE_RGBA,
    CameraParams,
    FloorParams,
    LightParams,
    TableParams,
    ToolMocapParams,
    add_camera,
    add_floor,
    add_light,
    add_table,
    add_tool_mocap,
    look_at_axes,
)
from robot_handover.tools.model import ToolModel

if TYPE_CHECKING:
    from robot_handover.perception.registration import PerceptionConfig

Array = NDArray[np.float64]

#: MuJoCo camera frame (looks along -z, y up) expressed in the OpenCV camera frame.
R_CV_MJ = np.diag([1.0, -1.0, -1.0])

_ROLE_RGBA = ROLE_RGBA

#: Default height of the table top above the floor [m]: the handover cell's table.
TABLE_TOP_Z_M = SceneConfig().table_height_m


@dataclass(frozen=True, eq=False)
class CameraSpec:
    """An RGB-D camera as data.

    Attributes:
        intrinsics: pinhole intrinsics; fx == fy and the principal point at the image centre
            ((W − 1)/2, (H − 1)/2 in pixel-centre coordinates), which is what a MuJoCo camera
            with a vertical field of view renders.
        T_world_camera: (4, 4) camera pose, OpenCV convention.
    """

    intrinsics: CameraIntrinsics
    T_world_camera: Array

    def __post_init__(self) -> None:
        i = self.intrinsics
        if abs(i.fx - i.fy) > 1e-9 * i.fx:
            raise ValueError(f"MuJoCo cameras have square pixels: need fx == fy, got {i.fx}, {i.fy}")
        if abs(i.cx - (i.width - 1) / 2) > 1e-6 or abs(i.cy - (i.height - 1) / 2) > 1e-6:
            raise ValueError(
                f"principal point must be the image centre ({(i.width - 1) / 2}, {(i.height - 1) / 2}), "
                f"got ({i.cx}, {i.cy})"
            )

    @property
    def fovy_deg(self) -> float:
        """Vertical field of view [deg]."""
        return float(np.rad2deg(2 * np.arctan(self.intrinsics.height / 2 / self.intrinsics.fy)))


def realsense_intrinsics(width: int = 640, height: int = 480, f_px: float = 615.0) -> CameraIntrinsics:
    """Intrinsics like an Intel RealSense D435 colour stream at 640 × 480 (f ≈ 615 px)."""
    return CameraIntrinsics(fx=f_px, fy=f_px, cx=(width - 1) / 2, cy=(height - 1) / 2, width=width, height=height)


def look_at_camera(
    p_world_eye: Array, p_world_target: Array, intrinsics: CameraIntrinsics | None = None
) -> CameraSpec:
    """A camera at ``p_world_eye`` (3,) [m] whose optical axis passes through ``p_world_target``.

    Image rows stay as level as possible (camera x horizontal, y pointing down in the world).
    """
    if np.linalg.norm(np.asarray(p_world_target, float) - np.asarray(p_world_eye, float)) < 1e-9:
        raise ValueError("camera eye and target coincide")
    z, x = look_at_axes(p_world_eye, p_world_target, x_if_vertical=(0.0, -1.0, 0.0))
    y = np.cross(z, x)
    eye = np.asarray(p_world_eye, float)
    return CameraSpec(intrinsics or realsense_intrinsics(), make_T(np.column_stack([x, y, z]), eye))


@dataclass(frozen=True, eq=False)
class PerceptionSceneConfig:
    """A table, a camera and where the tool may be placed.

    Attributes:
        table_half_size_m: (3,) half extents of the table box [m]; its top is at z = table_top_z.
        table_top_z: height of the table top above the floor (z = 0) [m]; default the
            handover cell's table height, :data:`TABLE_TOP_Z_M`.
        table_rgba: table colour (light wood).
        camera: the RGB-D camera; default 0.45 m behind and 0.55 m above the centre of the
            default table top, looking at it (≈ 0.7 m range, the D435's sweet spot).
        placement_half_extent_m: the tool's centre is placed uniformly in ± this box (x, y) [m].
        light_elevation_deg: (min, max) elevation of the random directional light [deg].
        depth_noise: the depth sensor model.
    """

    table_half_size_m: tuple[float, float, float] = (0.4, 0.4, 0.02)
    table_top_z: float = TABLE_TOP_Z_M
    table_rgba: tuple[float, float, float, float] = (0.62, 0.50, 0.36, 1.0)
    camera: CameraSpec = field(
        default_factory=lambda: look_at_camera([-0.45, 0.0, TABLE_TOP_Z_M + 0.55], [0.0, 0.0, TABLE_TOP_Z_M]))
    placement_half_extent_m: tuple[float, float] = (0.12, 0.15)
    light_elevation_deg: tuple[float, float] = (35.0, 85.0)
    depth_noise: DepthNoiseConfig = field(default_factory=DepthNoiseConfig)


def scene_cloud_config(config: PerceptionSceneConfig | None = None, base: CloudConfig | None = None) -> CloudConfig:
    """``base`` (default ``CloudConfig()``) with its workspace box on the table top of the scene
    of ``config`` (default :class:`PerceptionSceneConfig`): the default ``CloudConfig`` box,
    which is stated for a table top at z = 0 (0.8 x 0.8 m around the origin, from 5 cm below
    the top to 30 cm above it), raised by ``table_top_z``."""
    z = (config or PerceptionSceneConfig()).table_top_z
    box = CloudConfig()
    lo, hi = np.asarray(box.workspace_lo_world, float), np.asarray(box.workspace_hi_world, float)
    lo[2] += z
    hi[2] += z
    return replace(base if base is not None else box,
                   workspace_lo_world=tuple(lo.tolist()), workspace_hi_world=tuple(hi.tolist()))


def scene_perception_config(
    config: PerceptionSceneConfig | None = None, base: PerceptionConfig | None = None
) -> PerceptionConfig:
    """Perception settings for the scene of ``config`` (default :class:`PerceptionSceneConfig`):
    ``base`` (default ``PerceptionConfig()``) with the workspace box of
    :func:`scene_cloud_config` (the default box lies on a table top at z = 0, not on this one)."""
    from robot_handover.perception.registration import PerceptionConfig

    base = base if base is not None else PerceptionConfig()
    return replace(base, cloud=scene_cloud_config(config, base.cloud))


def stable_poses(tool: ToolModel, min_probability: float = 0.05) -> tuple[list[Array], Array]:
    """Resting poses of the tool on a plane at z = 0: transforms T_plane_tool and probabilities."""
    mesh = tool.mesh()
    T, p = trimesh.poses.compute_stable_poses(mesh, center_mass=np.asarray(tool.com_tool_m, float), sigma=0.0, n_samples=1)
    keep = [i for i in range(len(p)) if p[i] >= min_probability] or [int(np.argmax(p))]
    probs = np.asarray([p[i] for i in keep], dtype=float)
    return [np.asarray(T[i], dtype=float) for i in keep], probs / probs.sum()


class PerceptionScene:
    """One tool on a table, rendered by an RGB-D camera (offscreen, MUJOCO_GL=egl)."""

    def __init__(self, tool: ToolModel, config: PerceptionSceneConfig | None = None) -> None:
        os.environ.setdefault("MUJOCO_GL", "egl")
        self.tool = tool
        self.config = config or PerceptionSceneConfig()
        self._poses, self._pose_probs = stable_poses(tool)
        self.model = self._build()
        self.data = mujoco.MjData(self.model)
        intr = self.config.camera.intrinsics
        self.renderer = mujoco.Renderer(self.model, height=intr.height, width=intr.width)
        self._light_id = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_LIGHT, "sun")
        self.T_world_tool: Array | None = None
        self.set_tool_pose(None)

    def _build(self) -> mujoco.MjModel:
        cfg = self.config
        cam = cfg.camera
        spec = mujoco.MjSpec()
        spec.visual.global_.offwidth = cam.intrinsics.width
        spec.visual.global_.offheight = cam.intrinsics.height
        spec.visual.headlight.ambient = [0.25, 0.25, 0.25]
        spec.visual.headlight.diffuse = [0.2, 0.2, 0.2]
        spec.visual.map.znear = 0.01
        spec.visual.map.zfar = 5.0
        hx, hy, hz = cfg.table_half_size_m
        add_table(spec, TableParams(half_extents_m=(hx, hy), half_thickness_m=hz, center_xy_m=(0, 0),
                                    top_z_m=cfg.table_top_z, rgba=tuple(cfg.table_rgba), contype=0, conaffinity=0))
        add_floor(spec, FloorParams(z_m=0.0, rgba=(0.3, 0.3, 0.3, 1), contype=0, conaffinity=0))
        add_light(spec, LightParams(name="sun", p_world_m=(0, 0, cfg.table_top_z + 2), dir_world=(0.3, 0.2, -1),
                                    diffuse=(0.6, 0.6, 0.6), directional=True, castshadow=True))
        R_world_cammj = cam.T_world_camera[:3, :3] @ R_CV_MJ
        add_camera(spec, CameraParams("rgbd", tuple(cam.T_world_camera[:3, 3].tolist()),
                                      quat_world_cam=tuple(R_to_quat(R_world_cammj).tolist()), fovy_deg=cam.fovy_deg))
        add_tool_mocap(spec, self.tool,
                       ToolMocapParams(name="tool", role_rgba=_ROLE_RGBA, p_world_m=(0, 0, cfg.table_top_z)))
        return spec.compile()

    # --- scene state -------------------------------------------------------------------

    def sample_tool_pose(self, rng: np.random.Generator) -> Array:
        """A random resting pose T_world_tool (4, 4): stable pose, yaw and position on the table."""
        i = int(rng.choice(len(self._poses), p=self._pose_probs))
        T_plane_tool = self._poses[i].copy()
        # Centre the resting tool's bounding box (in the plane) at the origin before placing it.
        verts = self.tool.mesh().vertices @ T_plane_tool[:3, :3].T + T_plane_tool[:3, 3]
        T_plane_tool[:2, 3] -= 0.5 * (verts[:, :2].min(0) + verts[:, :2].max(0))
        yaw = rng.uniform(-np.pi, np.pi)
        ex, ey = self.config.placement_half_extent_m
        p = np.array([rng.uniform(-ex, ex), rng.uniform(-ey, ey), self.config.table_top_z])
        return make_T(R_from_axis_angle([0, 0, 1], yaw), p) @ T_plane_tool

    def set_tool_pose(self, T_world_tool: Array | None) -> None:
        """Place the tool; None moves it far below the table (a background frame)."""
        if T_world_tool is None:
            self.data.mocap_pos[0] = [0.0, 0.0, self.config.table_top_z - 50.0]
            self.data.mocap_quat[0] = [1.0, 0, 0, 0]
        else:
            T = np.asarray(T_world_tool, float)
            self.data.mocap_pos[0] = T[:3, 3]
            self.data.mocap_quat[0] = R_to_quat(T[:3, :3])
        self.T_world_tool = None if T_world_tool is None else np.asarray(T_world_tool, float).copy()
        mujoco.mj_forward(self.model, self.data)

    def set_lighting(self, rng: np.random.Generator) -> None:
        """A random directional light: azimuth uniform, elevation in the configured range, intensity 0.4–0.8."""
        az = rng.uniform(-np.pi, np.pi)
        el = np.deg2rad(rng.uniform(*self.config.light_elevation_deg))
        d = -np.array([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)])
        self.model.light_dir[self._light_id] = d
        self.model.light_diffuse[self._light_id] = [rng.uniform(0.4, 0.8)] * 3
        mujoco.mj_forward(self.model, self.data)

    # --- rendering ---------------------------------------------------------------------

    def render_perfect(self) -> tuple[NDArray[np.uint8], Array]:
        """RGB (H, W, 3) uint8 and perfect depth (H, W) [m] along the optical axis, 0 where nothing is hit."""
        r = self.renderer
        r.update_scene(self.data, camera="rgbd")
        rgb = r.render().copy()
        r.enable_depth_rendering()
        r.update_scene(self.data, camera="rgbd")
        depth = r.render().astype(float)
        r.disable_depth_rendering()
        zfar = self.model.vis.map.zfar * self.model.stat.extent
        depth[depth >= 0.999 * zfar] = 0.0
        return rgb, depth

    def render(self, t: float = 0.0, noise_seed: int = 0) -> RGBDFrame:
        """One RGB-D frame at time ``t`` [s] with the depth sensor model (seeded)."""
        rgb, depth = self.render_perfect()
        cam = self.config.camera
        noisy = apply_depth_model(depth, cam.intrinsics, self.config.depth_noise, seed=noise_seed)
        return RGBDFrame(t=t, rgb=rgb, depth=noisy, intrinsics=cam.intrinsics, T_world_camera=cam.T_world_camera.copy())

    def close(self) -> None:
        """Release the renderer's GL context."""
        self.renderer.close()

    def __enter__(self) -> "PerceptionScene":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

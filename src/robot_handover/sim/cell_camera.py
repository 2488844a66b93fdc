"""The simulated cell's cameras (:mod:`robot_handover.sim.cell`): the scene camera's RGB-D
frame (with the depth sensor model) and RGB images for videos and snapshots."""

from __future__ import annotations

import mujoco
import numpy as np
from numpy.typing import NDArray

from robot_handover.geometry import make_T
from robot_handover.signals import CameraIntrinsics, RGBDFrame
from robot_handover.sim.scene import SCENE_CAMERA, VIDEO_CAMERA


class CellCamera:
    """The cameras (methods of :class:`~robot_handover.sim.cell.SimCell`, which holds the
    model, the data and the renderers)."""

    def camera_frame(self, camera: str = SCENE_CAMERA) -> RGBDFrame:
        w, h = self.config.scene.camera_resolution
        r = self._renderer(w, h)
        r.disable_depth_rendering()
        r.update_scene(self.data, camera=camera)
        self._fast_flags(r)
        rgb = r.render().copy()
        r.enable_depth_rendering()
        r.update_scene(self.data, camera=camera)
        self._fast_flags(r)
        depth = r.render().astype(float).copy()
        r.disable_depth_rendering()
        cam = self.model.camera(camera)
        fovy = float(self.model.cam_fovy[cam.id])
        fy = 0.5 * h / np.tan(np.deg2rad(fovy) / 2)
        K = CameraIntrinsics(fy, fy, (w - 1) / 2, (h - 1) / 2, w, h)
        T = make_T(self.data.cam_xmat[cam.id].reshape(3, 3) @ np.diag([1.0, -1.0, -1.0]), self.data.cam_xpos[cam.id])
        depth[depth >= 0.99 * self.model.stat.extent * self.model.vis.map.zfar] = 0.0
        if self.config.depth_noise:
            from robot_handover.sim.depth_model import apply_depth_model

            self._frames += 1
            depth = apply_depth_model(depth, K, seed=int(self._seed * 100003 + self._frames))
        return RGBDFrame(self.time(), rgb, depth, K, T)

    def render(self, camera: str = VIDEO_CAMERA, size: tuple[int, int] = (640, 480)) -> NDArray[np.uint8]:
        """An RGB image (H, W, 3) of the scene for videos and snapshots."""
        r = self._renderer(*size)
        r.update_scene(self.data, camera=camera)
        self._fast_flags(r)
        return r.render().copy()

    def _renderer(self, w: int, h: int) -> mujoco.Renderer:
        if (w, h) not in self._renderers:
            self._renderers[(w, h)] = mujoco.Renderer(self.model, height=h, width=w)
        return self._renderers[(w, h)]

    @staticmethod
    def _fast_flags(r: mujoco.Renderer) -> None:
        # Shadows and reflections cost ~10x on a software (Mesa llvmpipe) renderer and add
        # nothing to depth or to a status video.
        r.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = 0
        r.scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = 0

"""Depth to cloud (001 eqs 4–6), the depth sensor model and the rendered perception scene."""

from __future__ import annotations

import os

import numpy as np
import pytest

os.environ.setdefault("MUJOCO_GL", "egl")

from robot_handover.perception.cloud import backproject, frame_to_cloud, pixel_to_world, project  # noqa: E402
from robot_handover.perception.results import REASON_EMPTY_DEPTH, REASON_EMPTY_WORKSPACE  # noqa: E402
from robot_handover.signals import CameraIntrinsics, RGBDFrame  # noqa: E402
from robot_handover.sim.depth_model import DepthNoiseConfig, apply_depth_model, axial_sigma  # noqa: E402
from robot_handover.sim.perception_scenes import look_at_camera, realsense_intrinsics  # noqa: E402

INTR = realsense_intrinsics()


def _frame(depth: np.ndarray, T: np.ndarray | None = None) -> RGBDFrame:
    h, w = depth.shape
    return RGBDFrame(0.0, np.zeros((h, w, 3), np.uint8), depth, INTR, np.eye(4) if T is None else T)


def test_backprojection_follows_eqs_4_to_6() -> None:
    # Pixel (400, 100) at depth 0.8 m: X = (u - cx) Z / fx, Y = (v - cy) Z / fy.
    p = backproject(np.array([400.0]), np.array([100.0]), np.array([0.8]), INTR)[0]
    assert p == pytest.approx([(400 - 319.5) * 0.8 / 615, (100 - 239.5) * 0.8 / 615, 0.8], abs=1e-12)
    uv = project(p[None], INTR)[0]
    assert uv == pytest.approx([400.0, 100.0], abs=1e-9)


def test_empty_and_nan_depth_give_typed_results() -> None:
    for depth in (np.zeros((480, 640)), np.full((480, 640), np.nan)):
        res = frame_to_cloud(_frame(depth))
        assert not res.ok and res.reason == REASON_EMPTY_DEPTH and res.cloud is None


def test_points_outside_the_workspace_are_cropped() -> None:
    # A camera at the origin looking along +z sees a wall 2 m away: outside the default box.
    res = frame_to_cloud(_frame(np.full((480, 640), 2.0)))
    assert not res.ok and res.reason == REASON_EMPTY_WORKSPACE


def test_bad_frame_shape_raises() -> None:
    with pytest.raises(ValueError, match="depth shape"):
        frame_to_cloud(_frame(np.zeros((10, 10))))


def test_pixel_to_world_uses_the_camera_pose() -> None:
    cam = look_at_camera([-0.45, 0.0, 0.55], [0.0, 0.0, 0.0])
    # The principal ray hits the target at the range ‖eye − target‖ along the optical axis.
    rng = float(np.linalg.norm([-0.45, 0.0, 0.55]))
    depth = np.zeros((480, 640))
    depth[239, 319] = depth[240, 320] = depth[239, 320] = depth[240, 319] = rng
    frame = RGBDFrame(0.0, np.zeros((480, 640, 3), np.uint8), depth, cam.intrinsics, cam.T_world_camera)
    p = pixel_to_world(319.5, 239.5, depth, frame)
    assert p == pytest.approx([0.0, 0.0, 0.0], abs=2e-3)  # half a pixel at 0.7 m ≈ 0.6 mm


def test_depth_noise_grows_with_distance_as_modelled() -> None:
    intr = CameraIntrinsics(500.0, 500.0, 63.5, 47.5, 128, 96)
    cfg = DepthNoiseConfig(lateral_px=0.0, lateral_angle_px=0.0, dropout=0.0, quantization_m=0.0)
    stds = []
    for z in (0.6, 1.5):
        noisy = apply_depth_model(np.full((96, 128), z), intr, cfg, seed=1)
        inner = noisy[2:-2, 2:-2]
        stds.append(float(np.std(inner[inner > 0] - z)))
        # Fronto-parallel plane: θ = 0, σ = a + b (z − 0.4)² (Nguyen et al. 2012).
        assert stds[-1] == pytest.approx(float(axial_sigma(np.array(z), np.array(0.0), cfg)), rel=0.1)
    assert stds[1] > 1.5 * stds[0]


def test_depth_model_is_seeded_and_drops_edges_and_grazing_pixels() -> None:
    intr = CameraIntrinsics(500.0, 500.0, 63.5, 47.5, 128, 96)
    depth = np.full((96, 128), 1.0)
    depth[:, 64:] = 0.7  # a 30 cm step: a depth edge down the middle
    cfg = DepthNoiseConfig(edge_dropout=1.0, dropout=0.0, lateral_px=0.0, lateral_angle_px=0.0)
    a = apply_depth_model(depth, intr, cfg, seed=3)
    b = apply_depth_model(depth, intr, cfg, seed=3)
    assert np.array_equal(a, b)
    assert np.all(a[5:-5, 62:66] == 0)  # both sides of the edge, dilated by one pixel
    assert np.mean(a[5:-5, 10:50] == 0) < 0.01
    # A plane seen at ~84° incidence: z grows steeply along v.
    vv = np.arange(96, dtype=float)[:, None] * np.ones((1, 128))
    grazing = 1.0 + 0.05 * vv  # dz/dv = 5 cm per pixel vs ~2 mm lateral pixel size
    g = apply_depth_model(grazing, intr, DepthNoiseConfig(edge_dropout=0.0, edge_jump_m=1.0), seed=0)
    assert np.mean(g[3:-3, 3:-3] == 0) > 0.95


def test_rendered_table_is_at_its_height_in_metres() -> None:
    from robot_handover.sim.perception_scenes import PerceptionScene, scene_cloud_config
    from perception_helpers import box_tool

    with PerceptionScene(box_tool()) as scene:
        scene.set_tool_pose(None)
        rgb, depth = scene.render_perfect()
        frame = RGBDFrame(0.0, rgb, depth, scene.config.camera.intrinsics, scene.config.camera.T_world_camera)
    res = frame_to_cloud(frame, scene_cloud_config(scene.config))
    assert res.ok
    z = res.cloud.points_world[:, 2]
    assert np.median(np.abs(z - scene.config.table_top_z)) < 3e-4  # the table top at its height
    assert len(z) > 0.5 * 640 * 480

"""Affordance keypoints of an unknown object from its cluster alone (001 §IV)."""

from __future__ import annotations

import os

import numpy as np
import pytest

os.environ.setdefault("MUJOCO_GL", "egl")

from robot_handover.geometry.transforms import T_inv, transform_points  # noqa: E402
from robot_handover.perception.keypoints import (  # noqa: E402
    EndProfile,
    GeometricKeypointDetector,
    KeypointConfig,
    choose_handle_end,
    detect_affordances,
    grasp_angle,
)
from robot_handover.perception.results import REASON_CLUSTER_TOO_SMALL, PointCloud  # noqa: E402
from robot_handover.perception.segmentation import make_candidate, prepare_background, segment_objects  # noqa: E402
from robot_handover.perception.symmetry import surface_distance  # noqa: E402
from robot_handover.sim.perception_scenes import PerceptionScene, scene_perception_config  # noqa: E402
from robot_handover.tools.model import ToolModel  # noqa: E402
from robot_handover.tools.registry import get_tool  # noqa: E402

PLANE = np.array([0.0, 0.0, 1.0, 0.0])  # the table z = 0


def test_grasp_angle_is_measured_from_world_y_about_z() -> None:
    g = np.zeros(3)
    assert grasp_angle(g, [0.0, 1.0, 0.3]) == pytest.approx(0.0)
    assert grasp_angle(g, [-1.0, 0.0, 0.0]) == pytest.approx(np.pi / 2)
    assert grasp_angle(g, [1.0, 0.0, 0.0]) == pytest.approx(-np.pi / 2)
    assert np.isnan(grasp_angle(g, [0.0, 0.0, 1.0]))


def test_handle_end_rules() -> None:
    cfg = KeypointConfig()
    # Screwdriver: the 7 mm shaft (held 17 mm above the table) is never the handle.
    assert choose_handle_end(EndProfile(0.028, 0.028, 0.025), EndProfile(0.007, 0.017, 0.005), cfg) == 0
    # Knife: as wide, the flat, low blade is the working end.
    assert choose_handle_end(EndProfile(0.030, 0.002, 0.002), EndProfile(0.022, 0.016, 0.015), cfg) == 1
    # Hammer, spoon, spatula: the smaller cross-section is the handle ...
    assert choose_handle_end(EndProfile(0.095, 0.024, 0.02), EndProfile(0.032, 0.024, 0.02), cfg) == 1
    assert choose_handle_end(EndProfile(0.013, 0.003, 0.003), EndProfile(0.034, 0.007, 0.006), cfg) == 0
    # ... also when the hammer lies on its side (the head stands 9.5 cm tall).
    assert choose_handle_end(EndProfile(0.018, 0.095, 0.09), EndProfile(0.016, 0.040, 0.038), cfg) == 1


def test_handle_end_rules_for_thin_handles_and_blades_on_edge() -> None:
    """Profiles measured in rendered scenes (w, top height, thickness [m])."""
    cfg = KeypointConfig()
    # A spoon on its side: the 5 mm wide handle is no shaft, the bowl stands 26 mm tall.
    assert choose_handle_end(EndProfile(0.009, 0.033, 0.026), EndProfile(0.005, 0.015, 0.010), cfg) == 1
    # An Allen key: the long arm on the table, the short arm standing up or lying across.
    assert choose_handle_end(EndProfile(0.008, 0.048, 0.042), EndProfile(0.007, 0.011, 0.005), cfg) == 1
    assert choose_handle_end(EndProfile(0.009, 0.012, 0.007), EndProfile(0.040, 0.012, 0.007), cfg) == 0
    # A knife on its back, the blade up (taller than the handle): the round end is the handle.
    assert choose_handle_end(EndProfile(0.011, 0.026, 0.021), EndProfile(0.013, 0.023, 0.015), cfg) == 1
    # A slim screwdriver: its 11 mm handle still beats the 6 mm shaft (rule 1).
    assert choose_handle_end(EndProfile(0.006, 0.010, 0.005), EndProfile(0.011, 0.016, 0.009), cfg) == 1
    # A stubby screwdriver's handle shows only its upper part (t/w 0.45), w and h alike: a handle.
    assert choose_handle_end(EndProfile(0.031, 0.036, 0.014), EndProfile(0.005, 0.022, 0.004), cfg) == 0
    assert EndProfile(0.031, 0.036, 0.014).aspect == pytest.approx(14 / 31)


def _synthetic_hammer(yaw: float) -> tuple[PointCloud, np.ndarray]:
    """Top surface of a 25 cm handle (2.5 cm wide, 2.5 cm high) and a 10 cm-wide head at +x."""
    xs, ys = np.meshgrid(np.arange(-0.125, 0.125, 0.002), np.arange(-0.05, 0.05, 0.002))
    x, y = xs.ravel(), ys.ravel()
    handle = (x < 0.095) & (np.abs(y) < 0.0125)
    head = x >= 0.095
    keep = handle | head
    pts = np.column_stack([x, y, np.where(head, 0.03, 0.025)])[keep]
    c, s = np.cos(yaw), np.sin(yaw)
    R = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])
    pts = pts @ R.T + [0.1, -0.05, 0.0]
    pix = np.column_stack([np.arange(len(pts)) % 640, np.arange(len(pts)) // 640])
    return PointCloud(pts, pix, np.zeros((len(pts), 3), np.uint8)), R[:, 0]


@pytest.mark.parametrize("yaw", [0.0, 1.0, 2.5, -2.0])
def test_synthetic_hammer_keypoints_box_and_angle(yaw: float) -> None:
    cloud, x_dir = _synthetic_hammer(yaw)
    res = detect_affordances(make_candidate(cloud), PLANE)
    assert res.ok and res.source == "geometric"
    # The handle keypoint is on the handle side, the danger keypoint in the head (x > 9.5 cm).
    s = lambda p: (p - np.array([0.1, -0.05, 0.0])) @ x_dir  # noqa: E731
    assert s(res.handle_world) < 0.0 and s(res.danger_world) > 0.09
    assert s(res.handle_world) < s(res.grasp_world) < s(res.danger_world)
    # Box model: x from the handle toward the danger end, z the table normal, 25 cm long.
    assert res.box.R_world_box[:, 0] @ x_dir == pytest.approx(1.0, abs=0.02)
    assert res.box.R_world_box[:, 2] == pytest.approx([0, 0, 1.0])
    assert res.box.size_m[0] == pytest.approx(0.25, abs=0.01)
    # α: δ = danger − grasp runs along x_dir; α rotates world Y onto it about Z.
    a = res.alpha_rad
    assert np.array([-np.sin(a), np.cos(a)]) @ x_dir[:2] == pytest.approx(1.0, abs=0.01)
    assert res.beta_m == pytest.approx(0.085)
    # 2D keypoints are mean pixels of the parts (eq 3): inside the cluster's pixel range.
    assert np.all(res.handle_px >= cloud.pixels.min(0)) and np.all(res.handle_px <= cloud.pixels.max(0))


def test_too_small_cluster_is_reported() -> None:
    cloud, _ = _synthetic_hammer(0.0)
    small = cloud.subset(np.arange(20))
    res = GeometricKeypointDetector().detect(make_candidate(small), PLANE)
    assert not res.ok and res.reason.startswith(REASON_CLUSTER_TOO_SMALL)


def _on_handle(tool: ToolModel, p_tool: np.ndarray, tol: float = 0.02) -> bool:
    d = [surface_distance(ToolModel(tool.name, (part,), 1.0, np.zeros(3), np.eye(3)), p_tool[None])[0] for part in tool.parts]
    j = int(np.argmin(d))
    return tool.parts[j].role == "handle" and d[j] <= tol


def test_handle_keypoint_lies_on_the_handle_in_rendered_scenes() -> None:
    """The issue's target (≥ 90 % of scenes) on a small sample: 4 tools x 4 scenes."""
    hits, total = 0, 0
    cfg = scene_perception_config()
    for name in ("hammer", "spatula", "screwdriver", "spoon"):
        tool = get_tool(name)
        rng = np.random.default_rng(11)
        with PerceptionScene(tool) as scene:
            scene.set_tool_pose(None)
            bg = prepare_background(scene.render(noise_seed=5), cfg.cloud, cfg.segmentation)
            for i in range(4):
                T = scene.sample_tool_pose(rng)
                scene.set_tool_pose(T)
                frame = scene.render(noise_seed=i)
                seg = segment_objects(frame, bg, cfg.cloud, cfg.segmentation)
                res = detect_affordances(seg.candidates[0], seg.plane_world, frame)
                hits += bool(res.ok and _on_handle(tool, transform_points(T_inv(T), res.handle_world)))
                total += 1
    assert hits >= 0.9 * total, f"{hits}/{total}"

"""Segmentation and pose of a known tool from one rendered 640 x 480 frame (000 §II-B, 004 §III-C)."""

from __future__ import annotations

import os

import numpy as np
import pytest

os.environ.setdefault("MUJOCO_GL", "egl")

from robot_handover.geometry.transforms import R_from_axis_angle, make_T  # noqa: E402
from robot_handover.perception.registration import (  # noqa: E402
    PerceptionConfig,
    fit_metrics,
    free_space_violation,
    model_surface,
    perceive_tool,
)
from robot_handover.perception.results import (  # noqa: E402
    REASON_EMPTY_DEPTH,
    REASON_NO_OBJECT,
    REASON_POSE_UNRELIABLE,
    REASON_TOUCHING,
)
from robot_handover.perception.segmentation import prepare_background, segment_objects  # noqa: E402
from robot_handover.perception.symmetry import pose_error, tool_symmetries  # noqa: E402
from robot_handover.signals import RGBDFrame  # noqa: E402
from robot_handover.sim.perception_scenes import TABLE_TOP_Z_M, PerceptionScene, scene_perception_config  # noqa: E402
from robot_handover.tools.registry import get_tool  # noqa: E402
from perception_helpers import box_tool, two_boxes_touching  # noqa: E402

#: Perception settings with the workspace box on the perception scene's table top.
CFG = scene_perception_config()


def _scenes(tool, n: int, seed: int):
    rng = np.random.default_rng(seed)
    with PerceptionScene(tool) as scene:
        scene.set_tool_pose(None)
        background = scene.render(noise_seed=1000 + seed)
        out = []
        for i in range(n):
            T = scene.sample_tool_pose(rng)
            scene.set_tool_pose(T)
            scene.set_lighting(rng)
            out.append((T, scene.render(t=float(i), noise_seed=seed * 100 + i)))
    return background, out


@pytest.fixture(scope="module")
def hammer_scenes():
    tool = get_tool("hammer")
    return tool, *_scenes(tool, 4, seed=1)


def test_table_plane_and_one_candidate(hammer_scenes) -> None:
    tool, bg, scenes = hammer_scenes
    background = prepare_background(bg, CFG.cloud, CFG.segmentation)
    T, frame = scenes[0]
    seg = segment_objects(frame, background, CFG.cloud, CFG.segmentation)
    assert seg.ok and len(seg.candidates) == 1
    n = seg.plane_world[:3]
    assert np.degrees(np.arccos(n[2])) < 0.5  # the table normal is the world's +z
    # The table top is at its height: the plane n . p + d = 0 with d = -table_top_z.
    assert abs(seg.plane_world[3] + TABLE_TOP_Z_M) < 1.5e-3
    # The cluster spans the tool's length (seen from above).
    L = np.ptp(tool.mesh().vertices[:, 0])
    assert seg.candidates[0].extent_m[0] == pytest.approx(L, rel=0.1)


@pytest.mark.parametrize("name", ["hammer", "knife", "screwdriver", "metal_spoon"])
def test_pose_of_a_known_tool_meets_the_targets(name: str, hammer_scenes) -> None:
    if name == "hammer":
        tool, bg, scenes = hammer_scenes
    else:
        tool = get_tool(name)
        bg, scenes = _scenes(tool, 4, seed=2)
    background = prepare_background(bg, CFG.cloud, CFG.segmentation)
    syms = tool_symmetries(tool)
    errs = []
    for T, frame in scenes:
        res = perceive_tool(frame, tool, background, CFG)
        dt, dr = pose_error(res.T_world_tool, T, syms)
        if res.ok:
            # Accepted poses are within the 95th-percentile bounds.
            assert dt < 0.015 and np.degrees(dr) < 10.0, (name, dt, np.degrees(dr), res.reason)
        errs.append((dt, np.degrees(dr), res.ok))
        assert set(res.timings_s) >= {"cloud", "segmentation", "registration", "total"}
    e = np.array(errs)
    assert e[:, 2].sum() >= 3  # at least 3 of 4 accepted
    assert np.median(e[:, 0]) <= 0.005 and np.median(e[:, 1]) <= 3.0


def test_gates_reject_a_wrong_pose(hammer_scenes) -> None:
    tool, bg, scenes = hammer_scenes
    T, frame = scenes[1]
    seg = segment_objects(frame, prepare_background(bg, CFG.cloud, CFG.segmentation), CFG.cloud, CFG.segmentation)
    mc = model_surface(tool)
    pts = seg.candidates[0].cloud.points_world
    fit_true, rmse_true = fit_metrics(pts, T, mc, 0.004)
    assert fit_true > 0.93 and rmse_true < 0.0025
    # The true pose turned by 180° about the vertical: the fitness gate (0.93) rejects it.
    T_bad = make_T(R_from_axis_angle([0, 0, 1], np.pi) @ T[:3, :3], T[:3, 3])
    fit_bad, _ = fit_metrics(pts, T_bad, mc, 0.004)
    assert fit_bad < PerceptionConfig().registration.min_fitness
    # Moved 5 cm toward the camera, the model sits where the camera saw free space.
    assert free_space_violation(T, mc, frame, 0.008) < 0.08
    T_up = T.copy()
    T_up[:3, 3] += 0.05 * frame.T_world_camera[:3, 2] * -1  # 5 cm toward the camera
    assert free_space_violation(T_up, mc, frame, 0.008) > 0.5


def test_wrong_model_is_reported_unreliable(hammer_scenes) -> None:
    _, bg, scenes = hammer_scenes
    res = perceive_tool(scenes[2][1], get_tool("spatula"), prepare_background(bg, CFG.cloud, CFG.segmentation), CFG)
    assert not res.ok
    assert res.reason.startswith((REASON_POSE_UNRELIABLE, REASON_TOUCHING))


def test_bad_frames_give_typed_results(hammer_scenes) -> None:
    tool, bg, scenes = hammer_scenes
    frame = scenes[0][1]
    empty = RGBDFrame(0.0, frame.rgb, np.full(frame.depth.shape, np.nan), frame.intrinsics, frame.T_world_camera)
    res = perceive_tool(empty, tool, bg, CFG)
    assert not res.ok and res.reason == REASON_EMPTY_DEPTH
    # The background itself: the tool is not in view.
    res = perceive_tool(bg, tool, bg, CFG)
    assert not res.ok and res.reason == REASON_NO_OBJECT


def test_two_touching_objects_are_reported() -> None:
    bg, scenes = _scenes(two_boxes_touching(), 1, seed=3)
    res = perceive_tool(scenes[0][1], box_tool(), bg, CFG)
    assert not res.ok and res.reason.startswith(REASON_TOUCHING), res.reason

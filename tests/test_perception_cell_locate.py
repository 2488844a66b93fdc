"""Locating the tool in the handover cell's own RGB-D frames (the demo scenario's camera and
sensor model), and the pieces that make it work for scanned and short tools."""

from __future__ import annotations

import os
from dataclasses import replace

import numpy as np
import pytest

os.environ.setdefault("MUJOCO_GL", "egl")

from robot_handover.eval import parts_registry as parts  # noqa: E402
from robot_handover.eval.scenarios import default_config, resolve  # noqa: E402
from robot_handover.geometry.transforms import make_T  # noqa: E402
from robot_handover.perception.cloud import project  # noqa: E402
from robot_handover.perception.registration import (  # noqa: E402
    FreeSpaceCheck,
    NearestDepth,
    _end_aligned,
    _subset_model,
    free_space_violation,
    model_surface,
    perceive_tool,
)
from robot_handover.perception.segmentation import median_depth, prepare_background  # noqa: E402
from robot_handover.perception.symmetry import pose_error, tool_symmetries  # noqa: E402
from robot_handover.planning.tool_prep import prepare_tool  # noqa: E402
from robot_handover.sim.cell import make_cell  # noqa: E402
from robot_handover.sim.truth import background_frame  # noqa: E402
from robot_handover.tools.loaders import default_workshop_root  # noqa: E402
from perception_helpers import box_tool  # noqa: E402

HAS_WORKSHOP = (default_workshop_root() / "hammer" / "mesh.ply").is_file()


def _demo_scene(tool_name: str, seed: int) -> dict:
    """The demo cell's first frame of ``tool_name`` at ``seed``, its background, the true
    T_world_tool and the perception configuration the episode uses."""
    cfg = replace(default_config("demo"), tool=tool_name, seed=seed)
    tool = prepare_tool(cfg.tool)
    cfg = resolve(cfg, tool)
    cell = make_cell(tool, replace(cfg.cell, hand=cfg.hand), parts.make_receiver(cfg.receiver, cfg), seed=seed)
    try:
        config = parts.make_locator(cfg.perception, cfg).config
        background = prepare_background(background_frame(cell), config.cloud, config.segmentation)
        frame = cell.camera_frame()
        geoms = {cell.model.geom(g).name: (int(cell.model.geom_contype[g]), int(cell.model.geom_group[g]))
                 for g in range(cell.model.ngeom)}
        return {"tool": tool, "frame": frame, "background": background, "T_world_tool_true": cell.truth_T_world_tool(),
                "config": config, "geoms": geoms}
    finally:
        cell.close()


@pytest.fixture(scope="module")
def workshop_hammer() -> dict:
    if not HAS_WORKSHOP:
        pytest.skip(f"Workshop Tools data set not found at {default_workshop_root()} (set HANDOVER_WORKSHOP_TOOLS)")
    return _demo_scene("workshop:hammer", 0)


def _errors(res, scene: dict) -> tuple[float, float]:
    dt, dr = pose_error(res.T_world_tool, scene["T_world_tool_true"], tool_symmetries(scene["tool"]))
    return dt, float(np.degrees(dr))


def test_cell_renders_a_scanned_part_as_its_mesh(workshop_hammer) -> None:
    geoms = workshop_hammer["geoms"]
    # The hull collides but is not rendered (group 3); the mesh is rendered and does not collide.
    assert geoms["tool/head"] == (1, 3)
    assert geoms["tool_visual/head"] == (0, 0)


def test_workshop_hammer_located_in_the_cell(workshop_hammer) -> None:
    s = workshop_hammer
    res = perceive_tool(s["frame"], s["tool"], s["background"], s["config"])
    dt, dr = _errors(res, s)
    assert res.ok, res.reason
    assert res.fitness >= 0.97
    assert dt < 0.003 and dr < 2.0, (dt, dr)


def test_stubby_screwdriver_seen_without_its_shaft_is_not_flipped() -> None:
    # Seed 202: the 6 mm shaft leaves a few pixels; the handle alone fits either way round,
    # and the reversed pose (175 deg, 35 mm) used to pass the gates at fitness 0.96.
    s = _demo_scene("stubby_screwdriver", 202)
    res = perceive_tool(s["frame"], s["tool"], s["background"], s["config"])
    dt, dr = _errors(res, s)
    assert res.ok, res.reason
    # Up to ~10 deg about the axis: the hexagonal handle's roll shows only in its tip.
    assert dt < 0.004 and dr < 15.0, (dt, dr)


def test_median_depth_ignores_missing_pixels_and_a_mixed_one() -> None:
    d = np.full((5, 5), 1.0, np.float32)
    d[2, 2] = 0.95  # a pixel that read its neighbour's (nearer) depth
    d[1, 1] = 0.0  # missing
    d[3, 3] = np.nan  # missing
    z = median_depth(d, np.array([2, 0]), np.array([2, 0]), 1)
    assert z == pytest.approx([1.0, 1.0])
    # A window with an even number of valid depths takes the mean of the middle two.
    e = np.array([[1.0, 2.0, 0.0], [0.0, 1.0, 0.0], [0.0, 2.0, 0.0]], np.float32)
    assert median_depth(e, np.array([1]), np.array([1]), 1)[0] == pytest.approx(1.5)


def test_end_aligned_starts_only_for_a_short_view() -> None:
    mc = model_surface(box_tool(length=0.15), n=1500)
    T = make_T(np.eye(3), np.zeros(3))
    half = mc.points[mc.points[:, 0] > 0.0]  # the view shows half of the 150 mm length
    starts = _end_aligned(T, half, mc, 0.01)
    assert len(starts) == 2
    shifts = sorted(float(S[0, 3]) for S in starts)
    assert shifts == pytest.approx([-0.0375, 0.0375], abs=0.002)
    assert _end_aligned(T, mc.points, mc, 0.01) == []


def test_batched_free_space_matches_the_gate(workshop_hammer) -> None:
    s = workshop_hammer
    mc = model_surface(s["tool"], s["config"].registration.model_points, s["config"].registration.seed)
    frame = s["frame"]
    T_world_tool = s["T_world_tool_true"]
    # The region around the tool's projection (the cluster's pixels in the pipeline).
    T_cam_tool = np.linalg.inv(frame.T_world_camera) @ T_world_tool
    uv = np.rint(project(mc.points @ T_cam_tool[:3, :3].T + T_cam_tool[:3, 3], frame.intrinsics)).astype(np.int64)
    near = NearestDepth.around(frame, uv)
    raised = T_world_tool.copy()
    raised[2, 3] += 0.03  # floating 3 cm above the table: in front of what the camera saw
    batched = FreeSpaceCheck(frame, near, 0.008, 300).violations(np.stack([T_world_tool, raised]), mc)
    gate = [free_space_violation(T, _subset_model(mc, 300), frame, 0.008, nearest=near) for T in (T_world_tool, raised)]
    assert batched == pytest.approx(gate, abs=0.02)
    assert batched[0] < 0.05 and batched[1] > 0.5


class _Frames:
    """A camera source that returns one recorded frame."""

    def __init__(self, frame) -> None:
        self.frame = frame

    def camera_frame(self):
        return self.frame


def test_a_located_pose_comes_with_its_error_bound_and_its_equivalent_frames() -> None:
    # Seed 404: the stubby's hexagonal handle is located turned by 62 deg about its axis (a
    # sixth of a turn the camera cannot see); one of the poses the locator reports as
    # equivalent (the located pose turned by the handle's symmetries) is the true frame.
    from robot_handover.geometry import angle_between_rotations
    from robot_handover.perception.locator import RGBDToolLocator

    s = _demo_scene("stubby_screwdriver", 404)
    est = RGBDToolLocator(s["background"], s["config"]).locate(_Frames(s["frame"]), s["tool"])
    assert est.ok, est.reason
    assert est.error_bound_m == pytest.approx(s["config"].axial_error_bound_m)
    assert len(est.T_world_tool_equivalents) == 5
    T_true = s["T_world_tool_true"]

    def raw_deg(T) -> float:
        return float(np.degrees(angle_between_rotations(T[:3, :3], T_true[:3, :3])))

    assert raw_deg(est.T_world_tool) > 30.0
    assert min(raw_deg(T) for T in est.T_world_tool_equivalents) < 5.0
    syms = tool_symmetries(s["tool"])
    dt, dr = pose_error(est.T_world_tool, T_true, syms)
    for T in est.T_world_tool_equivalents:  # the same surface: the same error modulo the symmetry
        dt_k, dr_k = pose_error(T, T_true, syms)
        assert dt_k == pytest.approx(dt, abs=1e-6) and dr_k == pytest.approx(dr, abs=1e-6)

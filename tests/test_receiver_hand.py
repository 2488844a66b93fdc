"""The receiver's hand as the planner sees it (planning/receiver_hand.py) against the cell:
one source of hand geometry, the same palm placement, and a hand-to-robot gap that bounds
MuJoCo's own distance from below; the way check's wrist-singularity test; the safe
grasp keypoint of a tool with only a handle and a functional part."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from robot_handover.geometry import R_from_axis_angle
from robot_handover.kinematics.ik import DampedLeastSquaresIK
from robot_handover.planning import receiver_hand as rh
from robot_handover.planning.handle_inference import tool_with_inferred_parts
from robot_handover.planning.presentation import (
    _PAD_BODY_OFFSET_M,
    PresentationConfig,
    check_way,
    spheres_to_robot,
)
from robot_handover.planning.strategies import functional_centre_tool, neck_centre_tool
from robot_handover.sim import cell as sim_cell
from robot_handover.sim import receiver as rx
from robot_handover.sim.cell import SimCell
from robot_handover.tools import get_tool


@pytest.fixture(scope="module")
def cell():
    c = SimCell(get_tool("stubby_screwdriver"))
    c.reset(0)
    yield c
    c.close()


def test_one_source_for_the_hand_geometry():
    assert rx.hand_chain_local is rh.hand_chain_local
    assert rx.PALM_HALF_EXTENTS is rh.PALM_HALF_EXTENTS and rx.FINGER_RADIUS == rh.FINGER_RADIUS
    assert sim_cell.HandleGeometry is rh.HandleGeometry
    assert sim_cell.PALM_CLEAR_OF_END_M == rh.PALM_CLEAR_OF_END_M == pytest.approx(0.045)


def test_planner_palm_placement_is_the_cells(cell):
    """The palm target and orientation the planner computes for a tool pose equal the
    cell's own (the cell calls the same functions with its receiver's body point)."""
    T = cell.truth_T_world_tool()
    h = rh.HandleGeometry.of(cell.tool)
    R = rh.palm_orientation(T, h, cell.p_world_receiver_body)
    np.testing.assert_allclose(R, cell._palm_orientation(T), atol=1e-12)
    np.testing.assert_allclose(rh.palm_grasp_target(T, h, R), cell.truth_palm_grasp_target(), atol=1e-12)
    # the palm sits against the handle: its centre is one handle radius plus the palm's half
    # thickness (13 mm) and the 2 mm gap from the handle's axis (handle radius 10-20 mm)
    c = T[:3, :3] @ h.center + T[:3, 3]
    p = rh.palm_grasp_target(T, h, R)
    d_axis = np.linalg.norm(np.cross(p - c, T[:3, :3] @ h.axis))
    assert 0.013 + 0.002 + 0.008 < d_axis < 0.013 + 0.002 + 0.022
    assert np.allclose(R.T @ R, np.eye(3), atol=1e-12) and np.linalg.det(R) == pytest.approx(1.0)


def test_hand_spheres_cover_the_hand_proxy():
    """Every keypoint of the finger chain is a sphere centre; the spheres' union lies
    inside the capsules and the palm box (no sphere reaches beyond the proxy's volume)."""
    for curl in (0.0, rh.CURL_CLOSED):
        C, r = rh.hand_spheres_local(curl)
        kp, _ = rh.hand_chain_local(curl)
        for k in (8, 12, 16, 20, 4):  # finger and thumb tips
            assert np.min(np.linalg.norm(C - kp[k], axis=1)) < 1e-9
        hx, hy, hz = rh.PALM_HALF_EXTENTS
        palm = r == 0.5 * hz
        rp = r[palm]
        assert np.all(np.abs(C[palm, 0]) + rp <= hx + 1e-12) and np.all(np.abs(C[palm, 1]) + rp <= hy + 1e-12)
        assert np.all(np.abs(C[palm, 2]) + rp <= hz + 1e-12)
        assert np.all(r[~palm] == rh.FINGER_RADIUS)


def _exact_gap(cell: SimCell) -> float:
    mujoco.mj_forward(cell.model, cell.data)
    return cell._robot_receiver_distance()


def test_hand_gap_bounds_the_cells_distance_from_below(cell):
    """Hand poses near the gripper: the planner's gap (spheres against capsules, mesh hulls'
    face planes, boxes) never exceeds MuJoCo's exact distance between the cell's hand and
    robot geoms by more than the spheres' under-coverage (2.7 mm), and is tight to within
    the bounding boxes' slack (25 mm) where a mesh's hull faces the hand."""
    kin = cell.kinematics()
    ik = DampedLeastSquaresIK(kin)
    q = cell.joint_state().q
    m, d = cell.model, cell.data
    pads = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, n) for n in ("gripper/right_pad", "gripper/left_pad")]
    width = float(np.linalg.norm(d.xpos[pads[0]] - d.xpos[pads[1]])) - _PAD_BODY_OFFSET_M
    T_tcp = cell.truth_T_world_tcp()
    rng = np.random.default_rng(3)
    checked = 0
    for _ in range(12):
        u = rng.normal(size=3)
        u /= np.linalg.norm(u)
        R = R_from_axis_angle(rng.normal(size=3), float(rng.uniform(0, np.pi)))
        p = T_tcp[:3, 3] - 0.08 * T_tcp[:3, 2] + float(rng.uniform(0.09, 0.16)) * u
        cell.R_world_palm, cell.p_world_palm, cell.curl = R, p, 0.0
        cell._set_hand_mocap()
        exact = _exact_gap(cell)
        if exact >= 0.1:
            continue
        C, r = rh.hand_spheres_local(0.0)
        gap, _ = spheres_to_robot(ik, q, width, C @ R.T + p, r, 0.05)
        assert gap <= exact + 0.0027, (gap, exact)
        assert gap >= exact - 0.025, (gap, exact)
        checked += 1
    assert checked >= 4


def test_way_through_the_wrist_singularity_is_refused(cell):
    """A way whose end configuration has the wrist (q5) on the other side of its
    singularity: the tracker passes q5 = 0 between two samples, which the check refuses."""
    ik = DampedLeastSquaresIK(cell.kinematics())
    q0 = np.array([-1.6, -1.6, 1.6, -1.6, 0.25, 0.0])
    q1 = q0.copy()
    q1[4] = -0.25
    T1 = ik.fk(q1)
    cfg = PresentationConfig()
    way = [(T1, 2.0, "move")]
    ok, why, _ = check_way(ik, q0, way, np.full(6, np.pi), cfg)
    assert not ok and "singularity" in why, why
    # the same distance without the crossing passes
    q2 = q0.copy()
    q2[4] = 0.5
    ok2, why2, _ = check_way(ik, q0, [(ik.fk(q2), 2.0, "move")], np.full(6, np.pi), cfg)
    assert ok2, why2


def test_safe_grasp_keypoint_next_to_an_inferred_handle():
    """A tool with only inferred handle and functional parts: the grasp keypoint is on the
    functional side within 10 mm beyond the handle's end, and apart from the danger
    keypoint (so that 001's angle alpha is defined)."""
    tool, _ = tool_with_inferred_parts(get_tool("stubby_screwdriver"))
    assert not tool.parts_with_role("other")
    h = rh.HandleGeometry.of(tool)
    p = neck_centre_tool(tool, 0.01)
    danger = functional_centre_tool(tool)
    t_end = float(np.max((h.vertices - h.center) @ h.axis))
    t = float((p - h.center) @ h.axis)
    assert t_end - 1e-6 <= t <= t_end + 0.01 + 1e-6
    assert np.linalg.norm(danger - p) > 0.01


def test_planner_withdrawal_and_opening_match_the_cell(cell):
    """The retreat check assumes the receiver model's first withdrawal and the gripper's
    full opening."""
    cfg = PresentationConfig()
    assert cfg.hand_clear_lift_m == rx.ReachGraspPullConfig().lift_m
    assert cfg.hand_clear_pull_m == rx.ReachGraspPullConfig().pull_m
    assert cfg.gripper_open_width_m == pytest.approx(cell.kinematics().gripper_max_opening_m, abs=0.002)

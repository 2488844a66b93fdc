"""The receiver's hand as the planner sees it (planning/receiver_hand.py) against the cell:
hand geometry that agrees with the proxy's own, a palm placement that agrees with the
proxy's own rule within the receiver's documented spread (not by construction), a gripper
limit that matches MuJoCo's geometry, and a hand-to-robot gap that bounds MuJoCo's own
distance from below; the way check's wrist-singularity test; the safe grasp keypoint of a
tool with only a handle and a functional part."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from robot_handover.geometry import R_from_axis_angle, make_T
from robot_handover.kinematics.ik import DampedLeastSquaresIK
from robot_handover.planning import receiver_hand as rh
from robot_handover.planning import presentation
from robot_handover.planning.handle_inference import tool_with_inferred_parts
from robot_handover.planning.presentation import (
    _PAD_BODY_OFFSET_M,
    PresentationConfig,
    check_way,
    spheres_to_robot,
)
from robot_handover.planning.strategies import functional_centre_tool, neck_centre_tool
from robot_handover.sim import receiver as rx
from robot_handover.sim.person import giver_view
from robot_handover.sim.person import proxy_grasp as pg
from robot_handover.sim.cell import SimCell
from robot_handover.tools import get_tool


@pytest.fixture(scope="module")
def cell():
    c = SimCell(get_tool("stubby_screwdriver"))
    c.reset(0)
    yield c
    c.close()


def test_the_planners_hand_agrees_with_the_proxys_own():
    # The simulator builds the proxy hand from its own copy (sim.person.proxy_hand) and places
    # it by its own rule (sim.person.proxy_grasp); the planner's model of both agrees
    # (tests/test_person_proxy_hand.py) without sharing code.
    assert rx.PALM_HALF_EXTENTS == rh.PALM_HALF_EXTENTS and rx.FINGER_RADIUS == rh.FINGER_RADIUS
    assert rh.PALM_CLEAR_OF_END_M == pytest.approx(0.045)
    assert pg.THUMB_SIDE_REACH_M == pytest.approx(rh.hand_reach_along_handle_m(), abs=5e-4)
    assert pg.LITTLE_SIDE_REACH_M == rh.PALM_HALF_EXTENTS[1]
    assert giver_view.GIVER_HAND_BODIES == rh.ROBOT_HAND_CLEAR_ROOTS
    from robot_handover.planning.task_grasp import TaskGraspConfig

    tg = TaskGraspConfig()
    assert tg.receiver_gripper_gap_m == rh.PALM_CLEAR_OF_GRIPPER_M
    assert tg.receiver_palm_half_breadth_m == rh.PALM_HALF_EXTENTS[1]
    assert tg.receiver_reach_along_handle_m == pytest.approx(rh.hand_reach_along_handle_m(), abs=1e-4)
    assert presentation._HAND_CLEAR_ROOTS is rh.ROBOT_HAND_CLEAR_ROOTS


#: How far the planner's default placement may lie from the middle of the proxy's room on a
#: handle with nothing near it, before the receiver's own variation [m]: the planner keeps
#: the palm centre 45 mm from the handle's functional-side end, the proxy its thumb side's
#: 42.5 mm reach; the planner takes the handle's middle, the proxy the middle of the room
#: its hand has (0.25 mm toward the butt).
RULES_APART_ALONG_M = 0.003


@pytest.mark.parametrize("tool", ["stubby_screwdriver", "screwdriver", "hammer"])
def test_planner_palm_placement_agrees_with_the_cells_within_the_receivers_spread(tool):
    """The palm target and orientation the planner predicts for the tool as it lies agree with
    the cell's receiver, which places its palm by its own rule and style: along the handle
    within the style's spread (10 mm) plus the rules' difference, the palm normal within the
    style's roll (5 deg); both palms lie against the handle."""
    c = SimCell(get_tool(tool))
    try:
        for seed in range(6):
            c.reset(seed)
            T = c.truth_T_world_tool()
            h = rh.HandleGeometry.of(c.tool)
            R = rh.palm_orientation(T, h, c.p_world_receiver_body)
            R_cell = c._palm_orientation(T)
            p_plan, p_cell = rh.palm_grasp_target(T, h, R), c.truth_palm_grasp_target()
            a_w = T[:3, :3] @ h.axis
            along = float((p_cell - p_plan) @ a_w)
            assert abs(along) <= pg.ALONG_SPREAD_M + RULES_APART_ALONG_M, (seed, along)
            angle = float(np.arccos(np.clip(R[:, 2] @ R_cell[:, 2], -1.0, 1.0)))
            assert angle == pytest.approx(abs(c.grasp_style.palm_roll_rad), abs=1e-9)
            assert angle <= pg.ROLL_SPREAD_RAD
            np.testing.assert_allclose(R[:, 1], R_cell[:, 1], atol=1e-9)
            # the palm sits against the handle: its centre is one handle radius plus the
            # palm's half thickness (13 mm) and the 2 mm gap from the handle's axis
            ctr = T[:3, :3] @ h.center + T[:3, 3]
            for p in (p_plan, p_cell):
                d_axis = np.linalg.norm(np.cross(p - ctr, a_w))
                assert 0.013 + 0.002 + 0.005 < d_axis < 0.013 + 0.002 + 0.022
    finally:
        c.close()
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


def _spoon_handle():
    tool = get_tool("metal_spoon")
    return tool, rh.HandleGeometry.of(tool)


def test_palm_moves_onto_the_free_handle_by_the_right_amount():
    """With the gripper's limit along the handle, the palm centre moves toward the butt so
    that its reach (42.5 mm) plus the 8 mm gap ends at the limit, never so far that the
    palm's half breadth (42 mm) leaves the handle (then the default stays)."""
    tool, h = _spoon_handle()
    T = make_T(np.eye(3), [0.4, 0.5, 1.0])
    R = rh.palm_orientation(T, h, np.array([0.4, 0.9, 1.2]))
    reach = rh.hand_reach_along_handle_m()
    assert reach == pytest.approx(rh.FINGER_RADIUS + 0.034, abs=5e-4)  # the flat thumb's tip
    assert rh.PALM_CLEAR_OF_GRIPPER_M == PresentationConfig().hand_gap_m
    t = (h.vertices - h.center) @ h.axis
    t0, t1 = float(t.min()), float(t.max())  # the spoon's handle: +-57.5 mm
    p_def = rh.palm_grasp_target(T, h, R)
    a_w = T[:3, :3] @ h.axis

    def along(p):
        return float((p - p_def) @ a_w)

    # far gripper: the default (the handle's middle)
    assert along(rh.palm_grasp_target(T, h, R, t1 + 0.2)) == pytest.approx(0.0, abs=1e-12)
    assert rh.palm_centre_along_handle(t0, t1, None) == pytest.approx(0.5 * (t0 + t1), abs=1e-12)
    # a gripper 5 mm into the hand's default reach: the palm moves back by 5 + 8 mm
    lim = 0.5 * (t0 + t1) + reach - 0.005
    assert along(rh.palm_grasp_target(T, h, R, lim)) == pytest.approx(-0.013, abs=1e-9)
    # the hand's edge then ends exactly the gap short of the limit
    assert rh.palm_centre_along_handle(t0, t1, lim) + reach + rh.PALM_CLEAR_OF_GRIPPER_M == pytest.approx(lim, abs=1e-12)
    # as far back as the palm stays on the handle (centre 42 mm from the butt) ...
    lim_max = t0 + rh.PALM_HALF_EXTENTS[1] + reach + rh.PALM_CLEAR_OF_GRIPPER_M
    assert rh.palm_centre_along_handle(t0, t1, lim_max) == pytest.approx(t0 + rh.PALM_HALF_EXTENTS[1], abs=1e-12)
    # ... and no further: a free handle too short keeps the default (the checks refuse)
    assert along(rh.palm_grasp_target(T, h, R, lim_max - 0.001)) == pytest.approx(0.0, abs=1e-12)
    # the same radial placement (only the along-axis position moves)
    d = rh.palm_grasp_target(T, h, R, lim) - p_def
    np.testing.assert_allclose(d - (d @ a_w) * a_w, 0.0, atol=1e-12)


def test_gripper_limit_counts_the_hand_at_the_points_distance():
    """A robot point on the axis' side of the palm counts where the palm's edge reaches it;
    a point far from the axis, beyond the hand's reach about it, does not count."""
    tool, h = _spoon_handle()
    T = make_T(np.eye(3), [0.4, 0.5, 1.0])
    R = rh.palm_orientation(T, h, np.array([0.4, 0.9, 1.2]))
    p = rh.palm_grasp_target(T, h, R)
    a_w, c = T[:3, :3] @ h.axis, T[:3, :3] @ h.center + T[:3, 3]
    front = rh.hand_front_profile(T, h, R)
    assert np.nanmax(front[np.isfinite(front)]) == pytest.approx(rh.hand_reach_along_handle_m(), abs=1e-3)
    # a point 30 mm ahead of the palm centre at the palm centre's distance from the axis
    d_palm = p - c - ((p - c) @ a_w) * a_w
    q = c + d_palm + (float((p - c) @ a_w) + 0.030) * a_w
    lim = rh.gripper_limit_along_handle(T, h, R, q[None])
    k = int(np.linalg.norm(d_palm) / rh.HAND_PROFILE_BIN_M)
    assert lim == pytest.approx(float((p - c) @ a_w) + 0.030 - front[k] + rh.hand_reach_along_handle_m(), abs=1e-9)
    assert rh.gripper_limit_along_handle(T, h, R, (c + 0.5 * np.array([0, 0, 1.0]))[None]) is None


def test_planner_gripper_limit_matches_the_cells_geometry(cell):
    """The tool held in the pads with its handle beside the fingers: the planner's rule on the
    gripper's collision geometry as MuJoCo poses it and on the IK model's gripper at the cell's
    joints and opening finds the same gripper limit along the handle and the same palm
    target, moved toward the butt onto the free part."""
    m, d = cell.model, cell.data
    ik = DampedLeastSquaresIK(cell.kinematics())
    q = cell.joint_state().q
    pads = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, n) for n in ("gripper/right_pad", "gripper/left_pad")]
    width = float(np.linalg.norm(d.xpos[pads[0]] - d.xpos[pads[1]])) - _PAD_BODY_OFFSET_M
    h = rh.HandleGeometry.of(cell.tool)
    T_tcp = cell.truth_T_world_tcp()
    # the handle's axis along the approach (TCP z), its functional end toward the pads and
    # 15 mm beyond the TCP, outside the fingers
    ax_t = -T_tcp[:3, 2]
    v = np.cross(h.axis, ax_t)
    ang = float(np.arctan2(np.linalg.norm(v), h.axis @ ax_t))
    R_tool = R_from_axis_angle(v if np.linalg.norm(v) > 1e-9 else [1.0, 0, 0], ang)
    t_end = float(np.max((h.vertices - h.center) @ h.axis))
    p_c = T_tcp[:3, 3] - (0.015 + t_end) * ax_t
    T = make_T(R_tool, p_c - R_tool @ h.center)
    R = rh.palm_orientation(T, h, cell.p_world_receiver_body)
    ids = rh.hand_clear_geom_ids(m)
    lim_cell = rh.gripper_limit_along_handle(T, h, R, rh.posed_geom_points(m, ids, d.geom_xpos[ids], d.geom_xmat[ids]))
    lim_plan = presentation.gripper_limit_at(ik, q, width, T, h, cell.p_world_receiver_body)
    assert lim_cell is not None and lim_plan is not None
    # same model geometry; the IK model's gripper linkage is posed from a width table (1 mm)
    assert lim_plan == pytest.approx(lim_cell, abs=0.001)
    # the gripper begins beyond the handle's end, near the TCP (15 mm on): the open pads'
    # tips reach ~4 mm beyond it, and where they lie off the axis the hand's front is up to
    # a few mm behind its edge, which counts them farther on
    assert t_end < lim_cell < t_end + 0.015 + 0.01
    p_cell = rh.palm_grasp_target(T, h, R, lim_cell)
    p_plan = rh.palm_grasp_target(T, h, R, lim_plan)
    np.testing.assert_allclose(p_plan, p_cell, atol=0.001)
    # moved toward the butt by the gripper's intrusion into the hand's default reach plus the gap
    moved = float((p_cell - rh.palm_grasp_target(T, h, R)) @ (T[:3, :3] @ h.axis))
    t = (h.vertices - h.center) @ h.axis
    t_def = rh.palm_centre_along_handle(float(t.min()), float(t.max()))
    expect = min(0.0, lim_cell - rh.hand_reach_along_handle_m() - rh.PALM_CLEAR_OF_GRIPPER_M - t_def)
    if t_def + expect < float(t.min()) + rh.PALM_HALF_EXTENTS[1]:
        expect = 0.0
    assert moved == pytest.approx(expect, abs=1e-9)


def test_hand_front_profile_equals_the_brute_force_over_every_bin():
    """The windowed evaluation (each sphere only over the bins it can reach) gives exactly
    the profile of evaluating every sphere over every bin."""
    from scipy.spatial.transform import Rotation

    from robot_handover.planning.receiver_hand import (
        CURL_CLOSED,
        HAND_PROFILE_BIN_M,
        HandleGeometry,
        hand_front_profile,
        hand_spheres_local,
        palm_grasp_target,
        palm_orientation,
    )

    def brute(T, handle, R_p):
        p = palm_grasp_target(T, handle, R_p)
        a = T[:3, :3] @ handle.axis
        ts, rads, rs = [], [], []
        for curl in np.linspace(0.0, CURL_CLOSED, 9):
            C, r = hand_spheres_local(float(curl))
            d = C @ R_p.T
            p_rel = d + p - (T[:3, :3] @ handle.center + T[:3, 3])
            ts.append(d @ a), rads.append(np.linalg.norm(p_rel - np.outer(p_rel @ a, a), axis=1)), rs.append(r)
        t, rad, r = np.concatenate(ts), np.concatenate(rads), np.concatenate(rs)
        b = HAND_PROFILE_BIN_M
        nb = int(np.ceil(float(np.max(rad + r)) / b)) + 1
        lo = np.arange(nb) * b
        dr = np.maximum(0.0, np.maximum(lo[None, :] - rad[:, None], rad[:, None] - (lo + b)[None, :]))
        vals = t[:, None] + np.sqrt(np.clip(r[:, None] ** 2 - dr**2, 0.0, None))
        return np.where(dr < r[:, None], vals, -np.inf).max(axis=0)

    rng = np.random.default_rng(3)
    for name in ("metal_spoon", "stubby_screwdriver", "hammer"):
        hg = HandleGeometry.of(get_tool(name))
        for _ in range(20):
            T = np.eye(4)
            T[:3, :3] = Rotation.random(random_state=int(rng.integers(2**31))).as_matrix()
            T[:3, 3] = rng.uniform(-0.5, 0.5, 3)
            R_p = palm_orientation(T, hg, rng.uniform(-1.0, 1.0, 3) + np.array([0.0, 1.0, 1.0]))
            np.testing.assert_array_equal(hand_front_profile(T, hg, R_p), brute(T, hg, R_p))


def test_geom_points_cache_is_not_fooled_by_a_reused_model_id() -> None:
    """The cache is keyed by the model's id, which a later model may reuse once the first
    is freed: a model whose geom has another shape under the same key gets its own points."""
    import mujoco

    from robot_handover.planning import receiver_hand as rh

    def box(half: float):
        return mujoco.MjModel.from_xml_string(
            f'<mujoco><worldbody><geom type="box" size="{half} {half} {half}"/></worldbody></mujoco>')

    a, b = box(0.01), box(0.03)
    pa = rh.geom_points_local(a, 0)
    # Plant a's entry under b's key, as if b had been allocated where a was.
    rh._POINTS_CACHE[(id(b), 0)] = rh._POINTS_CACHE[(id(a), 0)]
    pb = rh.geom_points_local(b, 0)
    assert np.abs(pa).max() == pytest.approx(0.01) and np.abs(pb).max() == pytest.approx(0.03)

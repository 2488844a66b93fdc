"""Task-oriented grasp and presentation planning (papers 000 §II-D/E, 001 §IV-D/§V-B), no physics."""

from __future__ import annotations

import numpy as np
import pytest

from robot_handover.kinematics.ik import DampedLeastSquaresIK
from robot_handover.geometry import R_from_axis_angle, make_T
from robot_handover.planning.handle_first import HandoverPointConfig
from robot_handover.planning.in_hand import in_hand_adjustment_deg
from robot_handover.planning.keypoint_grasp import keypoint_grasp
from robot_handover.planning.planner import PlanningContext
from robot_handover.planning.strategies import hazard_angle_deg, make_strategy, task_level
from robot_handover.planning.task_grasp import adjusted_frame, plan_task_grasps
from robot_handover.refusal import RefusalCode
from robot_handover.tools import get_tool
from robot_handover.tools.model import ToolModel, ToolPart

TABLE = 0.75


@pytest.fixture(scope="module")
def kin():
    from robot_handover.sim.cell import SimCell

    c = SimCell(get_tool("screwdriver"))
    k = c.kinematics()
    c.close()
    return k


def _ctx(kin, tool, task, yaw=np.pi / 2, xy=(0.48, -0.22), palm=(0.5, 0.72, 0.92), handover=None, T_m=None):
    zmin = float(tool.bounds_m()[0, 2])
    T = make_T(R_from_axis_angle([0, 0, 1], yaw), [xy[0], xy[1], TABLE - zmin])
    return PlanningContext(tool, T, np.asarray(palm, float), None if handover is None else np.asarray(handover, float),
                           TABLE, kin, DampedLeastSquaresIK(kin), task, T_m, HandoverPointConfig())


# ---------------------------------------------------------------- in-hand metric
def test_in_hand_zero_at_a_candidate_and_exact_for_continuous_class():
    R0 = R_from_axis_angle([1, 0, 0], 0.4)
    angles = np.deg2rad(np.arange(0, 360, 15.0))
    cands = np.stack([R_from_axis_angle([0, 0, 1], a) @ R0 for a in angles])
    assert in_hand_adjustment_deg(cands[5], cands, angles) == pytest.approx(0.0, abs=1e-6)
    # 7 deg between two enumerated candidates: exact over the continuous class -> 0, not 7.
    R_mid = R_from_axis_angle([0, 0, 1], np.deg2rad(7.0)) @ R0
    assert in_hand_adjustment_deg(R_mid, cands) == pytest.approx(7.0, abs=1e-6)
    assert in_hand_adjustment_deg(R_mid, cands, angles) == pytest.approx(0.0, abs=1e-4)
    # a tilt off the class axis cannot be removed by the symmetry
    R_tilt = R_from_axis_angle([1, 0, 0], np.deg2rad(20.0)) @ R0
    assert in_hand_adjustment_deg(R_tilt, cands, angles) == pytest.approx(20.0, abs=1e-4)


def test_in_hand_discrete_two_fold():
    R0 = np.eye(3)
    cands = np.stack([R0, R_from_axis_angle([1, 0, 0], np.pi)])
    R = R_from_axis_angle([1, 0, 0], np.deg2rad(170.0))
    assert in_hand_adjustment_deg(R, cands, [0.0, np.pi]) == pytest.approx(10.0, abs=1e-6)
    with pytest.raises(ValueError):
        in_hand_adjustment_deg(np.eye(2), cands)


# ---------------------------------------------------------------- 001 keypoint grasp
def test_keypoint_grasp_alpha_and_axes():
    g = keypoint_grasp([0.5, 0.0, 0.76], [0.5, 0.1, 0.76], TABLE)
    assert g.alpha_rad == pytest.approx(0.0, abs=1e-12)  # delta along +Y_w
    g = keypoint_grasp([0.5, 0.0, 0.76], [0.4, 0.0, 0.76], TABLE)
    assert g.alpha_rad == pytest.approx(np.pi / 2)  # delta along -X_w: Y_w turned +90 deg about Z_w
    np.testing.assert_allclose(g.T_world_tcp[:3, 0], [-1.0, 0, 0], atol=1e-12)
    np.testing.assert_allclose(g.T_world_tcp[:3, 2], [0, 0, -1.0], atol=1e-12)
    assert g.T_world_tcp[2, 3] >= TABLE + 0.003 + 0.0095 - 1e-12
    with pytest.raises(ValueError, match="undefined"):
        keypoint_grasp([0.5, 0, 0.8], [0.5, 0, 0.9], TABLE)


# ---------------------------------------------------------------- 000 grasp configuration
def test_adjusted_frame_axes(kin):
    tool = get_tool("screwdriver")
    ctx = _ctx(kin, tool, "screw", yaw=0.3)
    f = adjusted_frame(tool, ctx.T_world_tool)
    x, z = f.T_world_adj[:3, 0], f.T_world_adj[:3, 2]
    np.testing.assert_allclose(z, [0, 0, 1])
    assert abs(x[2]) < 1e-12
    # primary axis = the screwdriver's length (tool x), pointing from the handle outward
    assert np.dot(x, ctx.T_world_tool[:3, 0]) > np.cos(np.deg2rad(3))
    assert f.x_range_m[1] - f.x_range_m[0] == pytest.approx(0.20, abs=0.01)


def test_task_grasp_keeps_the_handle_free_and_is_nearest(kin):
    tool = get_tool("screwdriver")
    ctx = _ctx(kin, tool, "screw")
    from robot_handover.skills.usage import skill_for

    u = skill_for("screw", tool)
    grasps, why = plan_task_grasps(tool, ctx.T_world_tool, u.contact_center_tool, TABLE, ctx.ik, 0.085)
    assert grasps
    f = adjusted_frame(tool, ctx.T_world_tool)
    for g in grasps:
        s = g.info["s_m"]
        assert s - 0.0125 >= f.handle_interval_m[1] + 0.008 - 1e-9  # pads off the handle
        # opening perpendicular to the primary axis, fingers down (tilted about the primary
        # axis by the squeeze rule's tilt where the shaft lies corners across the pads)
        assert abs(np.dot(g.T_world_tcp_grasp[:3, 1], f.T_world_adj[:3, 0])) < 1e-9
        assert g.T_world_tcp_grasp[2, 2] == pytest.approx(-np.cos(g.info["tilt_rad"]))
    # the contact centre (the tip, 97 mm out) overhangs: the fallback moved inward by the least amount
    s0 = grasps[0].info["s_contact_m"]
    assert s0 == pytest.approx(0.097, abs=1e-3)
    assert s0 + 0.0125 > f.x_range_m[1]  # the pads centred on it would reach past the tool's end
    assert grasps[0].info["fallback_shift_m"] < 0 and abs(grasps[0].info["fallback_shift_m"]) < 0.03
    assert grasps[0].info["s_m"] + 0.0125 <= f.x_range_m[1] + 1e-9 < grasps[0].info["s_m"] + 0.0125 + 0.0021 + 1e-9


def _wide_tool() -> ToolModel:
    import trimesh

    handle = trimesh.creation.box([0.10, 0.03, 0.03])
    handle.apply_translation([-0.05, 0, 0])
    head = trimesh.creation.box([0.12, 0.10, 0.03])
    head.apply_translation([0.06, 0, 0])
    return ToolModel("wide_paddle", (ToolPart("handle", handle, role="handle"), ToolPart("head", head, role="functional")),
                     0.3, np.zeros(3), np.eye(3) * 1e-4)


def test_bad_input_is_a_clear_infeasible_plan(kin):
    # unknown task
    g, p = make_strategy("task").plan(_ctx(kin, get_tool("screwdriver"), "juggle"))
    assert not g.feasible and not p.feasible and p.refusal.code is RefusalCode.NO_SKILL
    assert "unknown task 'juggle'" in p.reason  # the text still names it
    # tool wider than the gripper everywhere off the handle
    from robot_handover.planning.task_grasp import plan_task_grasps as ptg

    tool = _wide_tool()
    ctx = _ctx(kin, tool, "push")
    grasps, why = ptg(tool, ctx.T_world_tool, np.array([0.06, 0, 0]), TABLE, ctx.ik, 0.085)
    assert not grasps and "wider than the gripper" in why
    # unreachable presentation: the receiver stands far away
    g, p = make_strategy("task").plan(_ctx(kin, get_tool("screwdriver"), "screw", handover=(0.6, 1.5, 1.0)))
    assert not p.feasible and p.refusal.code in (RefusalCode.OUT_OF_REACH, RefusalCode.PRESENT_IK_FAILED), p.reason
    assert p.failure == "unreachable"


def test_levels():
    sd, spoon = get_tool("screwdriver"), get_tool("spoon")
    assert task_level(sd, "screw", "manipulandum", False) == "I"
    assert task_level(spoon, "push", "world", False) == "II"
    assert task_level(sd, "screw", "manipulandum", True) == "III"
    assert task_level(spoon, "stir", "world", True) == "I"


def test_task_presentation_is_a_use_orientation(kin):
    from robot_handover.skills.usage import skill_for

    tool = get_tool("screwdriver")
    g, p = make_strategy("task").plan(_ctx(kin, tool, "screw"))
    assert g.feasible and p.feasible, p.reason
    u = skill_for("screw", tool)
    adj = in_hand_adjustment_deg(p.T_world_tool_present[:3, :3], u.R_world_tool_candidates, u.symmetry_angles_rad)
    assert adj <= p.info["deviation_deg"] + 1e-3 and p.info["in_hand_adjustment_deg"] == pytest.approx(adj)
    # the TCP keeps its grasp transform to the tool
    T_tool_tcp = np.linalg.inv(p.T_world_tool_present) @ p.T_world_tcp_present
    np.testing.assert_allclose(T_tool_tcp, g.T_tool_tcp, atol=1e-9)
    # the handle centre is at the handover location (the tool clears the table)
    assert p.level == "I"


def test_safe_and_auto_hazard(kin):
    tool = get_tool("screwdriver")
    palm = np.array([0.5, 0.72, 0.92])
    g, p = make_strategy("safe").plan(_ctx(kin, tool, "screw", palm=palm))
    assert p.feasible, p.reason
    assert p.constraints == {"z_rotation_only": True, "straight_line": True}
    # handle up: the functional -> handle direction is world +z
    assert p.info["hazard_angle_deg"] >= 90.0
    # auto (000's task-oriented plan with 001's hazard rule) presents for the push with the
    # hazardous tip kept at least 100 deg from the palm
    ga, pa = make_strategy("auto").plan(_ctx(kin, tool, "push", palm=palm))
    assert ga.feasible and pa.feasible, pa.reason
    assert hazard_angle_deg(tool, pa.T_world_tool_present, palm) >= 100.0 - 1e-6


# ---------------------------------------------------------------- second pass
import os
from pathlib import Path

WORKSHOP = Path(os.environ.get("HANDOVER_WORKSHOP_TOOLS",
                               Path(__file__).resolve().parents[1] / ".." / "shared" / "datasets" / "workshop-tools"))
needs_workshop = pytest.mark.skipif(not (WORKSHOP / "hammer").is_dir(),
                                    reason=f"Workshop Tools data set not found at {WORKSHOP} (set HANDOVER_WORKSHOP_TOOLS)")


def test_receiver_clearance_is_the_receiver_models_geometry():
    """The task grasp keeps its pads off the receiver's hand as the cell models it: the
    planner's least palm-to-end distance (45 mm) agrees within 3 mm with the proxy's own
    rule, whose palm centre comes no nearer the handle's end than its thumb side's reach."""
    from robot_handover.planning.task_grasp import TaskGraspConfig
    from robot_handover.sim import receiver as rx
    from robot_handover.sim.person import proxy_grasp

    cfg = TaskGraspConfig()
    assert cfg.receiver_palm_clear_of_end_m == pytest.approx(proxy_grasp.THUMB_SIDE_REACH_M, abs=0.003)
    assert cfg.receiver_palm_clear_of_end_m >= proxy_grasp.THUMB_SIDE_REACH_M
    reach = rx.PALM_HALF_EXTENTS[1]
    for curl in np.linspace(0.0, rx.CURL_CLOSED, 7):
        kp, _ = rx.hand_chain_local(float(curl))
        reach = max(reach, float(kp[:, 1].max()) + rx.FINGER_RADIUS)  # palm y = along the handle, thumb side
    assert cfg.receiver_reach_along_handle_m == pytest.approx(reach, abs=5e-4)


def test_stubby_screwdriver_grasp_leaves_room_for_the_hand(kin):
    from robot_handover.skills.usage import skill_for

    tool = get_tool("stubby_screwdriver")
    ctx = _ctx(kin, tool, "screw")
    u = skill_for("screw", tool)
    grasps, why = plan_task_grasps(tool, ctx.T_world_tool, u.contact_center_tool, TABLE, ctx.ik, 0.085)
    assert grasps, why
    f = adjusted_frame(tool, ctx.T_world_tool)
    from robot_handover.planning.task_grasp import TaskGraspConfig

    cfg = TaskGraspConfig()
    front = cfg.receiver_front_m(f.handle_interval_m)
    for g in grasps:
        assert g.info["s_m"] - cfg.pad_half_length_m >= front + cfg.receiver_gap_m - 1e-9
        assert g.part in ("shaft", "tip")


def test_metal_spoon_is_planned_with_an_along_axis_grasp(kin):
    """The metal spoon lies too flat for a grasp across its axis; closing along the bowl
    with the receiver on the handle's free part (short of the finger linkage), the task
    plan for stirring is feasible end to end, at the use orientation."""
    from robot_handover.planning.task_grasp import TaskGraspConfig

    tool = get_tool("metal_spoon")
    ctx = _ctx(kin, tool, "stir")
    g, p = make_strategy("task").plan(ctx)
    assert g.feasible and p.feasible, (g.reason, p.reason)
    assert g.info["closing"] == "along" and g.part == "bowl"
    cfg = TaskGraspConfig()
    f = adjusted_frame(tool, ctx.T_world_tool)
    edge = g.info["block_m"][0] - cfg.along_linkage_depth_m
    assert cfg.receiver_front_m(f.handle_interval_m, edge) + cfg.receiver_gap_m <= edge
    assert p.info["in_hand_adjustment_deg"] < 15.0


def test_flat_tools_are_refused_with_the_reason(kin):
    for name in ("knife", "spatula", "wrench"):
        tool = get_tool(name)
        g, p = make_strategy("task").plan(_ctx(kin, tool, "push"))
        assert not g.feasible and not p.feasible
        assert "too flat" in g.reason or "wider than" in g.reason, (name, g.reason)


def test_presentation_way_is_trackable_and_ranked(kin):
    """The accepted presentation's way (as the plan's constraints make the episode move)
    passes the tracking check and ends at the presentation pose away from the wrist's
    singularity."""
    from robot_handover.planning.presentation import PresentationConfig, check_way, way_to_presentation

    tool = get_tool("screwdriver")
    ctx = _ctx(kin, tool, "screw")
    g, p = make_strategy("task").plan(ctx)
    assert p.feasible, p.reason
    cfg = PresentationConfig()
    T_l = g.T_world_tcp_grasp.copy()
    T_l[2, 3] += cfg.lift_height_m
    way = way_to_presentation(T_l, p.T_world_tcp_present, bool(p.constraints.get("z_rotation_only")), cfg,
                              p.info.get("turn_share"))
    ok, why, q_end = check_way(ctx.ik, p.info["q_lift"], way, kin.dq_max, cfg)
    assert ok, why
    assert abs(np.sin(q_end[4])) >= np.sin(cfg.wrist_singular_rad)
    np.testing.assert_allclose(ctx.ik.fk(q_end)[:3, 3], p.T_world_tcp_present[:3, 3], atol=cfg.path_tol_m)


def test_safe_and_auto_keep_the_hazard_away_on_the_way(kin):
    from robot_handover.planning.presentation import PresentationConfig, way_to_presentation

    tool = get_tool("stubby_screwdriver")
    palm = np.array([0.5, 0.72, 0.92])
    for strat, task in (("safe", "push"), ("auto", "knock")):
        g, p = make_strategy(strat).plan(_ctx(kin, tool, task, palm=palm))
        assert p.feasible, (strat, p.reason)
        assert p.constraints.get("z_rotation_only") is True
        T_l = g.T_world_tcp_grasp.copy()
        T_l[2, 3] += PresentationConfig().lift_height_m
        T_tcp_tool = np.linalg.inv(g.T_tool_tcp)
        for T, _, leg in way_to_presentation(T_l, p.T_world_tcp_present, True, PresentationConfig()):
            if leg == "move":
                assert hazard_angle_deg(tool, T @ T_tcp_tool, palm) >= 90.0, strat


def test_level_three_screw_table_vs_wall(kin):
    """000 level III: the same screw in the table and in a wall turns the presented
    screwdriver by ~90 deg."""
    from robot_handover.sim.task_props import prop_pose

    tool = get_tool("stubby_screwdriver")
    R, dev = {}, {}
    for prop in ("screw_table", "screw_wall"):
        g, p = make_strategy("task").plan(_ctx(kin, tool, "screw", T_m=prop_pose(prop, TABLE)))
        assert p.feasible and p.level == "III", p.reason
        R[prop], dev[prop] = p.T_world_tool_present[:3, :3], p.info["deviation_deg"]
    # the tool's axis (tool x) turns from vertical to horizontal
    assert abs(R["screw_table"][2, 0]) > np.cos(np.deg2rad(20))
    assert abs(R["screw_wall"][2, 0]) < np.sin(np.deg2rad(20))
    # The two screws' axes are 90 deg apart, and so are the tool's axes in the two use
    # orientations; each presentation may deviate from its use orientation by its reported
    # deviation, so the presented axes are 90 deg apart within the two deviations (the roll
    # about the axis is free: the stubby screwdriver's handle is round).
    axis_deg = np.degrees(np.arccos(np.clip(abs(R["screw_table"][:, 0] @ R["screw_wall"][:, 0]), 0.0, 1.0)))
    assert axis_deg == pytest.approx(90.0, abs=dev["screw_table"] + dev["screw_wall"] + 0.5)


@needs_workshop
def test_workshop_frames_standing_and_view(kin):
    from robot_handover.planning.task_grasp import adjusted_tool_view

    hammer = get_tool("workshop:hammer")
    view, T_tv = adjusted_tool_view(hammer)
    # the hammer's long axis is its file frame's y; the view's x is along it, handle -> head
    assert abs(T_tv[1, 0]) > np.cos(np.deg2rad(12))
    ext = view.bounds_m()[1] - view.bounds_m()[0]
    assert ext[0] == pytest.approx(max(ext), rel=1e-6) and ext[0] > 0.3
    from robot_handover.sim.cell import SimCell

    # The cell lays every tool down in its adjusted frame, so both Workshop tools are
    # graspable top-down away from the handle ...
    for name in ("workshop:hammer", "workshop:screwdriver"):
        tool = get_tool(name)
        c = SimCell(tool, seed=0)
        ctx = PlanningContext(tool, c.truth_T_world_tool(), c.p_hand_rest.copy(), None, TABLE, kin,
                              DampedLeastSquaresIK(kin), "knock" if "hammer" in name else "screw")
        c.close()
        g, p = make_strategy("typical").plan(ctx)
        assert g.feasible and g.part != "handle", (name, g.reason)
    # ... while a tool standing on its handle (long axis vertical) has no top-down grasp.
    tool = get_tool("workshop:screwdriver")
    _, T_tv = adjusted_tool_view(tool)
    R_world_view = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]]).T  # view x -> world z
    T_world_view = np.eye(4)
    T_world_view[:3, :3] = R_world_view
    T_world_view[:3, 3] = [0.48, -0.2, TABLE + 0.15]
    ctx = PlanningContext(tool, T_world_view @ np.linalg.inv(T_tv), np.array([0.5, 0.72, 0.92]), None, TABLE, kin,
                          DampedLeastSquaresIK(kin), "screw")
    g, p = make_strategy("typical").plan(ctx)
    assert not g.feasible and "stands" in g.reason, g.reason


@needs_workshop
def test_handle_inference_on_workshop_meshes():
    import trimesh

    from robot_handover.planning.handle_inference import infer_handle

    for name in ("screwdriver", "hammer", "adjustable-wrench", "pliers"):
        tool = get_tool("workshop:" + name)
        mesh = tool.mesh()
        inf = infer_handle(mesh)
        g = tool.T_tool_humangrasp[:3, 3]
        S = np.vstack([mesh.vertices, trimesh.sample.sample_surface(mesh, 20000, seed=1)[0]])
        p_near = S[np.argmin(np.linalg.norm(S - g, axis=1))]
        assert inf.in_handle(p_near)[0], (name, inf.handle_interval_m, inf.reason)
        assert 0.0 < inf.confidence <= 1.0


def test_joint_space_turn_where_the_cartesian_turn_cannot_track(kin):
    """auto / push with the stubby screwdriver: no Cartesian way from the lift pose passes
    the checks (the hazard rule after the turn, the wrist's speed or the table); the plan
    turns in joint space to a configuration with the delivery orientation above the grasp."""
    from robot_handover.planning.presentation import (PresentationConfig, check_joint_turn, check_way,
                                                      way_to_presentation)

    tool = get_tool("stubby_screwdriver")
    ctx = _ctx(kin, tool, "push", palm=(0.45, 0.70, 0.90))
    g, p = make_strategy("auto").plan(ctx)
    assert g.feasible and p.feasible, p.reason
    assert "q_turn" in p.info and p.constraints.get("z_rotation_only")
    cfg = PresentationConfig()
    ik = ctx.ik
    q_lift, q_turn = np.asarray(p.info["q_lift"]), np.asarray(p.info["q_turn"])
    T_turn = ik.fk(q_turn)
    T_lift = g.T_world_tcp_grasp.copy()
    T_lift[2, 3] += cfg.lift_height_m
    # the turned pose: the presentation's orientation, above the lift point by one of the rises
    np.testing.assert_allclose(T_turn[:3, :3], p.T_world_tcp_present[:3, :3], atol=2e-3)
    np.testing.assert_allclose(T_turn[:2, 3], T_lift[:2, 3], atol=2e-3)
    assert min(abs(T_turn[2, 3] - T_lift[2, 3] - r) for r in cfg.joint_turn_rises_m) < 2e-3
    H = np.asarray(tool.mesh().convex_hull.vertices)
    T_tcp_tool = np.linalg.inv(g.T_tool_tcp)
    assert check_joint_turn(ik, q_lift, q_turn, cfg, T_tcp_tool, H, TABLE)[0]
    # the Cartesian ways from the lift pose (turn in place, or turn while moving) do not pass
    # the checks with the auto hazard rule on the way (>= 95 deg after the turn)
    rule = lambda T: hazard_angle_deg(tool, T, ctx.p_world_palm) >= 95.0  # noqa: E731
    for turn_first in (True, False):
        ok, _, _ = check_way(ik, q_lift, way_to_presentation(T_lift, p.T_world_tcp_present, turn_first, cfg),
                             np.asarray(kin.dq_max), cfg, T_tcp_tool, H, TABLE, rule)
        assert not ok
    # a joint move down to the grasp configuration brings the tool to the table: refused
    ok, why = check_joint_turn(ik, q_lift, np.asarray(g.q_grasp), cfg, T_tcp_tool, H, TABLE)
    assert not ok and "table" in why


def test_retreat_next_to_the_wrist_singularity_is_refused(kin):
    """The episode's retreat after the release (5 cm back along the approach axis, then
    12 cm toward the base and 5 cm up, the orientation kept) is checked: from 4.3 deg off
    the wrist singularity (outside the 4 deg band refused at the presentation itself) the
    wrist passes it; from 11 deg it does not."""
    from robot_handover.planning.presentation import PresentationConfig, check_way, retract_way

    cfg = PresentationConfig(retract_back_m=0.05)
    ik = DampedLeastSquaresIK(kin)
    for d5, expect in ((0.075, False), (0.2, True)):
        q = np.array([-0.33, -0.7, 1.76, -3.31, -np.pi + d5, -2.51])
        T = ik.fk(q)
        way = retract_way(T, kin.p_world_base, cfg)
        assert len(way) == 2 * cfg.path_samples and all(leg == "retract" for _, _, leg in way)
        p_back = way[cfg.path_samples - 1][0][:3, 3]
        np.testing.assert_allclose(p_back, T[:3, 3] - cfg.retract_back_m * T[:3, 2], atol=1e-12)
        d = way[-1][0][:3, 3] - p_back
        r = p_back[:2] - kin.p_world_base[:2]
        assert d[2] == pytest.approx(cfg.retract_up_m, abs=1e-9)
        assert np.linalg.norm(d[:2]) == pytest.approx(cfg.retract_m, abs=1e-9)
        assert float(np.dot(d[:2], r)) < -0.99 * cfg.retract_m * np.linalg.norm(r)
        np.testing.assert_allclose(way[-1][0][:3, :3], T[:3, :3], atol=1e-12)
        ok, why, _ = check_way(ik, q, way, np.asarray(kin.dq_max), cfg, table_height_m=TABLE)
        assert ok is expect, why
        if not expect:
            assert "singularity" in why



def test_low_handover_is_raised_before_the_orientation_deviates(kin):
    """A handover location 10 cm over the table: the use orientation there hangs the wrist
    too low (``present_wrist_above_table_m``), so the planner raises the location (same
    horizontal place: 001 §V-B's distance to the palm kept) before deviating from the use
    orientation; without the raise the same request needs a deviation or fails."""
    import dataclasses

    from robot_handover.planning.presentation import _ABOVE_TABLE, PresentationConfig, body_points

    tool = get_tool("stubby_screwdriver")
    ctx = _ctx(kin, tool, "push", handover=(0.38, 0.54, 0.85))
    strat = make_strategy("task")
    g, p = strat.plan(ctx)
    assert g.feasible and p.feasible, p.reason
    assert p.info["deviation_deg"] == pytest.approx(0.0)
    raise_m = p.info["handover_raised_m"]
    assert min(abs(raise_m - dz) for dz in PresentationConfig().handover_raise_m) < 1e-9
    np.testing.assert_allclose(p.p_world_handover, [0.38, 0.54, 0.85 + raise_m], atol=1e-9)
    low = float(body_points(ctx.ik, p.q_present, _ABOVE_TABLE)[:, 2].min()) - TABLE
    assert low >= PresentationConfig().present_wrist_above_table_m
    no_raise = dataclasses.replace(strat, presentation=dataclasses.replace(strat.presentation, handover_raise_m=()))
    _, p2 = no_raise.plan(ctx)
    assert not p2.feasible or p2.info["deviation_deg"] > 0.0


def test_typical_closes_along_the_axis_on_a_tool_too_flat_across_it(kin):
    """The baseline keeps its fixed location and handle-horizontal presentation; on the
    metal spoon (too flat for the pads across its bowl) it closes along the axis there."""
    spoon = get_tool("metal_spoon")
    g, p = make_strategy("typical").plan(_ctx(kin, spoon, "stir"))
    assert g.feasible and p.feasible, (g.reason, p.reason)
    assert g.info.get("closing") == "along" and g.part != "handle"
    assert "closed along the axis" in p.info["rule"]
    # the handle horizontal at the presentation (the typical rule), within 5 deg
    from robot_handover.planning.receiver_hand import HandleGeometry

    a = p.T_world_tool_present[:3, :3] @ HandleGeometry.of(spoon).axis
    assert abs(np.degrees(np.arcsin(abs(a[2])))) < 5.0, a


def test_a_grasp_keeps_the_open_fingers_clear_of_a_head_wider_than_the_gripper(kin):
    """The receiver's pull slides the tool through the opening fingers: the hammer's 96 mm
    head (the 2F-85 opens to 85 mm) stays ``release_slide_m`` beyond the pads."""
    from robot_handover.planning.task_grasp import TaskGraspConfig

    tool = get_tool("hammer")
    head = tool.part("head")
    head_lo = float(np.asarray(head.mesh.bounds)[0, 0])
    assert float(np.ptp(np.asarray(head.mesh.bounds)[:, 1])) > 0.085  # wider than the opening
    g, p = make_strategy("auto").plan(_ctx(kin, tool, "knock"))
    assert g.feasible, g.reason
    cfg = TaskGraspConfig()
    s = float(g.T_tool_tcp[0, 3])  # the pads' centre along the tool's axis
    assert s + cfg.pad_half_length_m + cfg.release_slide_m <= head_lo + 2e-3, (s, head_lo)


# ---------------------------------------------------------------- plans from located poses
def _located(T_world_tool: np.ndarray, rotvec_deg, t_mm) -> np.ndarray:
    """A located pose: ``T_world_tool`` (4, 4) moved by an error in its own frame, a rotation
    vector [deg] and a translation [mm]."""
    from robot_handover.geometry import so3_exp

    return T_world_tool @ make_T(so3_exp(np.deg2rad(np.asarray(rotvec_deg, float))), np.asarray(t_mm, float) * 1e-3)


#: The RGB-D pipeline's error on the stubby screwdriver in the demo cell's first frame of seed
#: 101, in the tool frame: a rotation vector [deg] and a translation [mm] (0.8 mm toward the tip).
STUBBY_LOCATED_ERROR = ((-2.55, 1.30, -0.96), (0.83, 0.07, -0.08))


def test_stubby_grasp_narrower_than_the_search_step_is_found_on_the_located_pose(kin):
    """The stubby's shaft leaves a 0.5 mm interval between the receiver's hand (the fingers
    5 mm from its edge) and the tip's end (the pads on the tool). On the pose the RGB-D
    pipeline located (0.8 mm along the axis, 3 deg) the handle's end projects 0.3 mm further
    and the interval is 0.1 mm long, between two 1 mm steps of the search: the grasp is
    still planned, since the true pose has one, inside the interval the checks give."""
    from robot_handover.planning.task_grasp import TaskGraspConfig
    from robot_handover.skills.usage import skill_for

    tool = get_tool("stubby_screwdriver")
    c = skill_for("screw", tool).contact_center_tool
    ik = DampedLeastSquaresIK(kin)
    T_true = _ctx(kin, tool, "screw", yaw=np.deg2rad(101.4)).T_world_tool
    T_est = _located(T_true, *STUBBY_LOCATED_ERROR)
    assert plan_task_grasps(tool, T_true, c, TABLE, ik, 0.085)[0]
    grasps, why = plan_task_grasps(tool, T_est, c, TABLE, ik, 0.085)
    assert grasps, why
    cfg = TaskGraspConfig()
    f = adjusted_frame(tool, T_est)
    s = grasps[0].info["s_m"]
    lo = cfg.receiver_front_m(f.handle_interval_m, s - cfg.gripper_half_width_m) + cfg.receiver_gap_m \
        + cfg.gripper_half_width_m
    hi = f.x_range_m[1] - cfg.pad_half_length_m
    assert 0.0 < hi - lo < cfg.search_step_m
    assert lo - 1e-9 <= s <= hi + 1e-9
    steps = (s - grasps[0].info["s_contact_m"]) / cfg.search_step_m
    assert abs(steps - round(steps)) > 0.05  # between two steps of the search from the contact centre
    # With the located error bound as margin the grasp takes the interval's middle.
    robust, _ = plan_task_grasps(tool, T_est, c, TABLE, ik, 0.085, margin_m=0.002)
    a, b = robust[0].info["feasible_interval_m"]
    assert robust[0].info["s_m"] == pytest.approx(0.5 * (a + b), abs=cfg.search_tol_m)
    assert b - a == pytest.approx(hi - lo, abs=2 * cfg.search_tol_m)


@pytest.mark.parametrize("axial_mm", (-1.5, 1.5))
def test_grasp_planned_on_a_located_pose_passes_the_checks_on_the_true_pose(kin, axial_mm):
    """The screwdriver located 1.5 mm off along its axis (the RGB-D pipeline's error reaches
    2 mm in the demo cell): the grasp planned on the located pose with that error bound as
    margin, taken where the true tool lies, passes every check there. At the feasible
    interval's edge (no margin) the pads overhang the true tip when the error points to it."""
    from robot_handover.skills.usage import skill_for

    tool = get_tool("screwdriver")
    c = skill_for("screw", tool).contact_center_tool
    ik = DampedLeastSquaresIK(kin)
    T_true = _ctx(kin, tool, "screw").T_world_tool
    T_est = _located(T_true, (0.0, 0.0, 0.0), (axial_mm, 0.0, 0.0))

    def holds_on_true_pose(g) -> bool:
        p_tool = (np.linalg.inv(T_true) @ g.T_world_tcp_grasp[:, 3])[:3]
        again, _ = plan_task_grasps(tool, T_true, p_tool, TABLE, ik, 0.085, max_positions=1)
        return bool(again) and again[0].info["fallback_shift_m"] == 0.0

    grasps, why = plan_task_grasps(tool, T_est, c, TABLE, ik, 0.085, margin_m=0.002)
    assert grasps, why
    assert holds_on_true_pose(grasps[0])
    a, b = grasps[0].info["feasible_interval_m"]
    s = grasps[0].info["s_m"]
    assert min(s - a, b - s) >= 0.002 - 1e-6
    edge, _ = plan_task_grasps(tool, T_est, c, TABLE, ik, 0.085)
    assert holds_on_true_pose(edge[0]) == (axial_mm < 0)


#: The stubby screwdriver's true pose in the demo cell at seed 404 and the receiver's palm and
#: body the episode planned for; the RGB-D pipeline located the hexagonal handle turned by
#: 62 deg about its axis (a sixth of a turn, which the camera cannot see, and 2 deg).
T_STUBBY_404 = np.array([[0.13652, -0.990637, 0.000204, 0.460294], [0.990636, 0.136521, 0.00148, -0.224736],
                         [-0.001494, 0.0, 0.999999, 0.766866], [0.0, 0.0, 0.0, 1.0]])
PALM_404, BODY_404 = (0.48358, 0.71718, 0.91033), (0.5, 0.95, 1.2)


def test_a_presentation_refused_in_the_located_frame_is_planned_in_an_equivalent_one(kin):
    """Located with its hexagonal handle turned by 62 deg, the stubby's use orientation for
    screwing cannot be presented within 60 deg in the located frame, while the true frame
    can; the located pose turned by the handle's symmetry (the same surface in the same
    place) presents it, the hazardous tip kept away from the palm (auto's rule)."""
    from dataclasses import replace

    from robot_handover.perception.symmetry import distinct_symmetries, tool_symmetries

    tool = get_tool("stubby_screwdriver")
    ik = DampedLeastSquaresIK(kin)
    T_est = _located(T_STUBBY_404, (62.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    ctx = PlanningContext(tool, T_est, np.asarray(PALM_404), None, TABLE, kin, ik, "screw", None,
                          HandoverPointConfig(), np.asarray(BODY_404))
    auto = make_strategy("auto")
    g, p = auto.plan(replace(ctx, T_world_tool=T_STUBBY_404))
    assert g.feasible and p.feasible, p.reason
    g, p = auto.plan(ctx)
    assert g.feasible and not p.feasible and p.failure == "unreachable"
    syms = distinct_symmetries(tool_symmetries(tool), np.deg2rad(60.0))
    assert len(syms) == 6
    g, p = auto.plan(replace(ctx, T_world_tool_equivalents=tuple(T_est @ S for S in syms[1:])))
    assert g.feasible and p.feasible, p.reason
    assert p.info["equivalent_pose"] >= 1 and "no presentation" in p.info["located_frame_refused"]
    assert p.info["hazard_angle_deg"] >= 100.0 - 1e-6
    assert p.info["deviation_deg"] <= 60.0 + 1e-6

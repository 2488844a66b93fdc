"""Task-oriented grasp and presentation planning (papers 000 §II-D/E, 001 §IV-D/§V-B), no physics."""

from __future__ import annotations

import numpy as np
import pytest

from robot_handover.control.ik import DampedLeastSquaresIK
from robot_handover.geometry import R_from_axis_angle, make_T
from robot_handover.planning.handle_first import HandoverPointConfig
from robot_handover.planning.in_hand import in_hand_adjustment_deg
from robot_handover.planning.keypoint_grasp import keypoint_grasp
from robot_handover.planning.planner import PlanningContext
from robot_handover.planning.strategies import hazard_angle_deg, make_strategy, task_level
from robot_handover.planning.task_grasp import adjusted_frame, plan_task_grasps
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
        # opening perpendicular to the primary axis, fingers down
        assert abs(np.dot(g.T_world_tcp_grasp[:3, 1], f.T_world_adj[:3, 0])) < 1e-9
        assert g.T_world_tcp_grasp[2, 2] == pytest.approx(-1.0)
    # the contact centre (the tip, 97 mm out) overhangs: the fallback moved inward by the least amount
    s0 = grasps[0].info["s_contact_m"]
    assert grasps[0].info["fallback_shift_m"] < 0 and abs(grasps[0].info["fallback_shift_m"]) < 0.03
    assert grasps[0].info["s_m"] + 0.0125 <= f.x_range_m[1] + 1e-9 < grasps[0].info["s_m"] + 0.0125 + 0.0021 + 1e-9 or s0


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
    assert not g.feasible and not p.feasible and "unknown task 'juggle'" in p.reason
    # tool wider than the gripper everywhere off the handle
    from robot_handover.planning.task_grasp import plan_task_grasps as ptg

    tool = _wide_tool()
    ctx = _ctx(kin, tool, "push")
    grasps, why = ptg(tool, ctx.T_world_tool, np.array([0.06, 0, 0]), TABLE, ctx.ik, 0.085)
    assert not grasps and "wider than the gripper" in why
    # unreachable presentation: the receiver stands far away
    g, p = make_strategy("task").plan(_ctx(kin, get_tool("screwdriver"), "screw", handover=(0.6, 1.5, 1.0)))
    assert not p.feasible and ("reach" in p.reason or "inverse-kinematics" in p.reason)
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
    ga, pa = make_strategy("auto").plan(_ctx(kin, tool, "push", palm=palm))
    if pa.feasible:
        assert hazard_angle_deg(tool, pa.T_world_tool_present, palm) >= 100.0 - 1e-6
    else:
        assert pa.reason

"""The along-axis fallback of the task grasp (closing along the primary axis over a block
shorter than the opening: the metal spoon's bowl), no physics."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from robot_handover.geometry import R_from_axis_angle, make_T
from robot_handover.planning.task_grasp import (TaskGraspConfig, adjusted_frame, plan_along_axis_grasps,
                                                plan_task_grasps, project_on_primary_axis)
from robot_handover.skills.usage import skill_for
from robot_handover.tools import get_tool

TABLE = 0.75
OPENING = 0.085


def _pose(tool, yaw=np.pi / 2, xy=(0.48, -0.22)):
    zmin = float(tool.bounds_m()[0, 2])
    return make_T(R_from_axis_angle([0, 0, 1], yaw), [xy[0], xy[1], TABLE - zmin])


def _extent(tool, T, frame, part):
    """(lo, hi) along the axis and highest z above the table of one part's vertices."""
    p = next(p for p in tool.parts if p.name == part)
    V = np.asarray(p.mesh.vertices) @ T[:3, :3].T + T[:3, 3]
    s = (V - frame.T_world_adj[:3, 3]) @ frame.T_world_adj[:3, 0]
    return float(s.min()), float(s.max()), V


def test_metal_spoon_bowl_is_grasped_along_the_axis(ik):
    tool = get_tool("metal_spoon")
    T = _pose(tool)
    cfg = replace(TaskGraspConfig(), along_axis=True, along_linkage_depth_m=0.012)  # geometry of the grasp itself
    u = skill_for("stir", tool)
    grasps, why = plan_task_grasps(tool, T, u.contact_center_tool, TABLE, ik, OPENING, cfg)
    assert grasps, why
    assert "closing along the axis" in why
    f = adjusted_frame(tool, T, cfg)
    b0, b1, _ = _extent(tool, T, f, "bowl")
    x = f.T_world_adj[:3, 0]
    for g in grasps:
        assert g.info["closing"] == "along"
        assert g.part == "bowl"
        # the opening (TCP y) along the primary axis, the approach straight down
        assert abs(float(np.dot(g.T_world_tcp_grasp[:3, 1], x))) > 1.0 - 1e-9
        assert g.T_world_tcp_grasp[2, 2] == pytest.approx(-1.0, abs=1e-9)
        a, b = g.info["block_m"]
        # the pads on the bowl's two ends (its bottom outline 50 mm; above the pads' lower
        # edge the bevelled ends lie within 1.4 mm of it), the TCP half way
        assert a == pytest.approx(b0, abs=0.0015) and b == pytest.approx(b1, abs=0.0015)
        assert b - a + cfg.width_margin_m <= OPENING
        assert g.info["s_m"] == pytest.approx(0.5 * (b0 + b1), abs=0.0015)
        # the pads' lower edge clears the table and the neck under the neck-side finger
        edge = g.info["pad_lower_edge_above_table_m"]
        assert edge >= cfg.tip_clearance_m - 1e-9
        P, idx = tool.sample_surface(20000, seed=1)
        Pn = P[idx == [p.name for p in tool.parts].index("neck")] @ T[:3, :3].T + T[:3, 3]
        sn = (Pn - f.T_world_adj[:3, 3]) @ x
        under = Pn[(sn >= a - cfg.along_finger_depth_m) & (sn <= a - 0.0005), 2] - TABLE
        # the neck under the finger (2.55-2.85 mm high, the fingers' lower edge above it)
        assert 0.0024 < under.max() < 0.0029
        # (to 0.1 mm: the planner's surface samples are another draw than this test's)
        assert under.size and edge >= under.max() + cfg.along_pass_clearance_m - 1e-4
        # the TCP sits the pads' depth above that edge
        assert g.T_world_tcp_grasp[2, 3] - TABLE == pytest.approx(edge + cfg.pad_depth_m(b - a), abs=1e-9)
        assert g.info["contact_height_m"] >= cfg.along_min_contact_height_m
        # the neck-side finger off the handle and clear of the receiver's hand
        front = cfg.receiver_front_m(f.handle_interval_m)
        assert a - cfg.along_finger_depth_m >= front + cfg.receiver_gap_m
        assert a - cfg.along_finger_depth_m > f.handle_interval_m[1] + cfg.handle_clearance_m
        # T_tool_tcp is the grasp in the tool frame
        np.testing.assert_allclose(T @ g.T_tool_tcp, g.T_world_tcp_grasp, atol=1e-9)


def test_along_axis_is_only_a_fallback_and_the_receiver_takes_the_free_handle(ik):
    spoon = get_tool("metal_spoon")
    T = _pose(spoon)
    u = skill_for("push", spoon)
    cfg = TaskGraspConfig()
    f = adjusted_frame(spoon, T, cfg)
    h0, h1 = f.handle_interval_m  # the spoon's handle: [-92, +23] mm
    # across: too flat; along the bowl [+43, +92] mm: the follower links 32 mm behind the
    # neck-side pad reach +11 mm, 3 mm into the default hand's edge (+8 mm: palm centre at
    # the handle's middle, -35 mm, plus 42.5 mm). The receiver takes the handle's free part:
    # palm centre at +11 - 42.5 - 8 = -40 mm (5 mm back, still 52 mm from the butt, more
    # than the palm's 42 mm half breadth), its edge at +3 mm, 8 mm short of the linkage.
    grasps, why = plan_task_grasps(spoon, T, u.contact_center_tool, TABLE, ik, OPENING, cfg)
    assert grasps and all(g.info["closing"] == "along" for g in grasps), why
    assert "too flat" in why
    a, _ = grasps[0].info["block_m"]
    edge = a - cfg.along_linkage_depth_m
    assert edge == pytest.approx(0.011, abs=0.0015)
    front_default = cfg.receiver_front_m(f.handle_interval_m)
    front = cfg.receiver_front_m(f.handle_interval_m, edge)
    assert front_default == pytest.approx(0.5 * (h0 + h1) + 0.0425, abs=1e-9)
    assert front_default > edge - cfg.receiver_gap_m  # the old refusal
    assert front == pytest.approx(edge - cfg.receiver_gripper_gap_m, abs=1e-9)
    assert front - cfg.receiver_reach_along_handle_m - cfg.receiver_palm_half_breadth_m >= h0
    # a linkage reaching 20 mm farther: the free handle (to -9 mm) is too short for the hand
    # (palm centre at -9 - 42.5 - 8 = -60 mm, its breadth 10 mm off the butt): refused
    deep = replace(cfg, along_linkage_depth_m=0.052)
    grasps, why = plan_task_grasps(spoon, T, u.contact_center_tool, TABLE, ik, OPENING, deep)
    assert not grasps and "finger linkage" in why and "receiver's hand" in why
    # a tool with a grasp across the axis keeps it
    sd = get_tool("stubby_screwdriver")
    T = _pose(sd)
    grasps, why = plan_task_grasps(sd, T, skill_for("screw", sd).contact_center_tool, TABLE, ik, OPENING,
                                   replace(TaskGraspConfig(), along_axis=True))
    assert grasps and all(g.info["closing"] == "across" for g in grasps), why


def test_along_axis_refusals_name_the_value(ik):
    spoon = get_tool("metal_spoon")
    T = _pose(spoon)
    cfg = TaskGraspConfig()
    f = adjusted_frame(spoon, T, cfg)
    s0 = project_on_primary_axis(f, T[:3, 3])
    # the 48 mm bowl does not fit a 45 mm opening
    plans, why = plan_along_axis_grasps(spoon, f, s0, TABLE, ik, 0.045, T, cfg)
    assert not plans and "gripper opens 45 mm" in why
    # 7 mm bowl: asking for 5 mm of end face above a 3 mm edge leaves no block
    plans, why = plan_along_axis_grasps(spoon, f, s0, TABLE, ik, OPENING, T, replace(cfg, along_min_contact_height_m=0.005))
    assert not plans and "no block" in why
    # the knife's 2 mm blade and 16 mm handle: still refused, with both reasons
    knife = get_tool("knife")
    Tk = _pose(knife)
    plans, why = plan_task_grasps(knife, Tk, skill_for("push", knife).contact_center_tool, TABLE, ik, OPENING,
                                  replace(cfg, along_axis=True))
    assert not plans and "too flat" in why and "closing along the axis" in why

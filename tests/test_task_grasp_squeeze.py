"""Squeeze of the section between the pads (Goldberg's diameter function) and the task
grasp's settled tool-in-gripper transform, no physics."""

from __future__ import annotations

import numpy as np
import pytest

from robot_handover.geometry import R_from_axis_angle, make_T, so3_log
from robot_handover.kinematics.ik import DampedLeastSquaresIK
from robot_handover.planning.squeeze import diameter, squeeze
from robot_handover.planning.task_grasp import TaskGraspConfig, adjusted_frame, pad_section, plan_task_grasps
from robot_handover.tools import get_tool

TABLE = 0.75


def _hexagon(r: float, phase_deg: float = 0.0) -> np.ndarray:
    th = np.deg2rad(phase_deg + np.arange(0, 360, 60.0))
    return r * np.column_stack([np.cos(th), np.sin(th)])


def test_diameter_of_a_hexagon_corners_and_flats():
    H = _hexagon(0.0035)
    d = diameter(H, np.deg2rad([0.0, 30.0, 60.0, 90.0]))
    # across corners 2R, across flats 2R cos 30
    np.testing.assert_allclose(d, [0.007, 0.007 * np.cos(np.pi / 6), 0.007, 0.007 * np.cos(np.pi / 6)], atol=1e-12)
    with pytest.raises(ValueError, match="at least one"):
        diameter(np.zeros((0, 2)), [0.0])


def test_squeeze_turns_a_hexagon_to_its_flats_toward_the_bias():
    H = _hexagon(0.0035)
    up, down = squeeze(H, 0.0, 1.0), squeeze(H, 0.0, -1.0)
    assert up.at_maximum and down.at_maximum
    assert np.degrees(up.turn_rad) == pytest.approx(-30.0, abs=0.3)
    assert np.degrees(down.turn_rad) == pytest.approx(30.0, abs=0.3)
    assert up.width_m == pytest.approx(0.007 * np.cos(np.pi / 6), abs=1e-6)
    # a tilted start is on a slope: the shape, not the bias, sets the direction
    r = squeeze(H, np.deg2rad(10.0), -1.0)
    assert not r.at_maximum and np.degrees(r.turn_rad) == pytest.approx(-20.0, abs=0.3)
    # at the flats it stays
    assert squeeze(H, np.deg2rad(30.0)).turn_rad == pytest.approx(0.0, abs=1e-12)


def test_squeeze_keeps_a_rectangle_and_a_circle():
    R = np.array([[-0.018, 0.0], [0.018, 0.0], [0.018, 0.007], [-0.018, 0.007]])
    assert squeeze(R, 0.0).turn_rad == 0.0  # a V-shaped minimum of d
    t = np.linspace(0, 2 * np.pi, 720, endpoint=False)
    C = 0.003 * np.column_stack([np.cos(t), np.sin(t)])
    assert abs(np.degrees(squeeze(C, 0.3).turn_rad)) < 0.5


@pytest.fixture(scope="module")
def kin():
    from robot_handover.sim.cell import SimCell

    c = SimCell(get_tool("screwdriver"))
    k = c.kinematics()
    c.close()
    return k


def _pose(tool, yaw=np.pi / 2, xy=(0.48, -0.22)):
    zmin = float(tool.bounds_m()[0, 2])
    return make_T(R_from_axis_angle([0, 0, 1], yaw), [xy[0], xy[1], TABLE - zmin])


def test_stubby_shaft_grasp_is_tilted_and_its_tool_in_gripper_is_the_settled_one(kin):
    """The stubby screwdriver's hexagonal shaft lies corners across the pads (a maximum of
    d): the gripper tilts by roll_tilt_rad about the primary axis and T_tool_tcp is the
    grasp turned by the squeeze's 30 deg - tilt (measured in the cell: the tool ends 0.1 deg
    from it after the lift)."""
    from robot_handover.skills.usage import skill_for

    tool = get_tool("stubby_screwdriver")
    T = _pose(tool)
    cfg = TaskGraspConfig()
    grasps, why = plan_task_grasps(tool, T, skill_for("screw", tool).contact_center_tool, TABLE,
                                   DampedLeastSquaresIK(kin), 0.085)
    assert grasps, why
    f = adjusted_frame(tool, T)
    x_adj = f.T_world_adj[:3, 0]
    for g in grasps:
        assert g.info["tilt_rad"] == pytest.approx(cfg.roll_tilt_rad)
        assert np.degrees(g.info["roll_turn_rad"]) == pytest.approx(-(30.0 - np.degrees(cfg.roll_tilt_rad)), abs=0.5)
        # the grasp's fingers: tilted about the primary axis, still perpendicular to it
        assert abs(np.dot(g.T_world_tcp_grasp[:3, 1], x_adj)) < 1e-9
        assert np.degrees(np.arccos(-g.T_world_tcp_grasp[2, 2])) == pytest.approx(np.degrees(cfg.roll_tilt_rad), abs=1e-6)
        # settled transform = the grasp's, turned about the tool's primary axis only
        T_grasp_rel = np.linalg.inv(T) @ g.T_world_tcp_grasp
        w = so3_log(g.T_tool_tcp[:3, :3].T @ T_grasp_rel[:3, :3])
        x_tool = T[:3, :3].T @ x_adj
        assert np.degrees(np.linalg.norm(w)) == pytest.approx(abs(np.degrees(g.info["roll_turn_rad"])), abs=0.5)
        assert abs(abs(np.dot(w / np.linalg.norm(w), x_tool)) - 1.0) < 1e-6
        # the shaft's axis stays between the pads: the TCP's distance to the axis is unchanged
        np.testing.assert_allclose(np.linalg.norm(np.cross(g.T_tool_tcp[:3, 3] - T_grasp_rel[:3, 3], x_tool)), 0.0,
                                   atol=1e-4)
        # the tilted pads clear the table
        depth = cfg.pad_depth_m(g.width_m)
        low = g.T_world_tcp_grasp[2, 3] - depth * np.cos(cfg.roll_tilt_rad) - (0.5 * g.width_m + cfg.pad_thickness_m) * np.sin(cfg.roll_tilt_rad)
        assert low >= TABLE + cfg.tip_clearance_m - 1e-9


def test_pad_section_of_the_stubby_shaft_is_its_hexagon(kin):
    tool = get_tool("stubby_screwdriver")
    T = _pose(tool)
    f = adjusted_frame(tool, T)
    s = 0.027
    H = pad_section(tool, f, T, s - 0.0125, s + 0.0125, -1.0, 1.0)
    d = diameter(H, np.deg2rad([0.0, 30.0]))
    # 6 mm across flats (make_stubby_screwdriver), 6.93 mm across corners
    assert d[0] == pytest.approx(0.006 / np.cos(np.pi / 6), abs=2e-4)
    assert d[1] == pytest.approx(0.006, abs=2e-4)


def test_untilted_maximum_leaves_the_transform_unsettled(kin):
    """With no tilt the roll's direction is chance: the plan says so and keeps the grasp's
    own transform."""
    from robot_handover.skills.usage import skill_for

    tool = get_tool("stubby_screwdriver")
    T = _pose(tool)
    grasps, why = plan_task_grasps(tool, T, skill_for("screw", tool).contact_center_tool, TABLE,
                                   DampedLeastSquaresIK(kin), 0.085, TaskGraspConfig(roll_tilt_rad=0.0))
    assert grasps, why
    for g in grasps:
        assert g.info["roll_at_maximum"] and not g.info["roll_predicted"]
        np.testing.assert_allclose(g.T_tool_tcp, np.linalg.inv(T) @ g.T_world_tcp_grasp, atol=1e-12)

"""The lift and the turn into the delivery orientation as one motion: the speed profile,
the turn's start clear of the table, its timing within the joints' speed limits, and the
whole chain's commanded joint speeds within the UR5e's limits."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from robot_handover.episode.lift_turn import (
    RAMP_SHARE,
    TURN_RAMP_SHARE,
    earliest_turn_start_s,
    lift_turn_pose,
    lowest_point_m,
    s_curve,
    turn_duration_s,
)
from robot_handover.geometry import R_from_axis_angle, angle_between_rotations, make_T

TABLE = 0.75
R_DOWN = np.diag([1.0, -1.0, -1.0])  # the TCP pointing down
#: A 30 cm bar along the TCP's x, its far end 25 cm out, lying on the table under the TCP.
HULL = np.array([[x, y, z] for x in (-0.05, 0.25) for y in (-0.01, 0.01) for z in (-0.01, 0.01)])
T_START = make_T(R_DOWN, [0.5, 0.0, TABLE + 0.011])
T_TCP_TOOL = np.eye(4)


@given(st.floats(0.0, 1.0), st.sampled_from([RAMP_SHARE, TURN_RAMP_SHARE, 0.5]))
@settings(max_examples=60, deadline=None)
def test_s_curve_is_monotone_from_0_to_1_with_bounded_speed(s: float, r: float) -> None:
    h = 1e-4
    assert s_curve(0.0, r) == 0.0 and s_curve(1.0, r) == pytest.approx(1.0, abs=1e-12)
    a, b = s_curve(max(s - h, 0.0), r), s_curve(min(s + h, 1.0), r)
    assert b >= a - 1e-12
    # the cruise speed 1 / (1 - r) is the peak: the turn never exceeds its peak speed
    assert (b - a) / max(min(s + h, 1.0) - max(s - h, 0.0), 1e-12) <= 1.0 / (1.0 - r) + 1e-6


def test_s_curve_refuses_a_ramp_share_outside_its_range() -> None:
    for r in (0.0, 0.6, -0.1):
        with pytest.raises(ValueError, match="ramp_share"):
            s_curve(0.5, r)


def test_turn_duration_keeps_the_peak_speed() -> None:
    T = turn_duration_s(2.4, 3.0)
    n = 2001
    ts = np.linspace(0.0, T, n)
    angle = np.array([2.4 * s_curve(t / T, TURN_RAMP_SHARE) for t in ts])
    peak = float(np.max(np.diff(angle) / np.diff(ts)))
    assert peak == pytest.approx(3.0, rel=1e-2)
    assert T < 1.875 * 2.4 / 3.0  # faster than the minimum-jerk turn at the same peak
    assert turn_duration_s(0.01, 3.0) == pytest.approx(0.4)
    with pytest.raises(ValueError, match="peak_rad_s"):
        turn_duration_s(1.0, 0.0)


def test_a_turn_that_would_swing_the_tool_into_the_table_waits_for_the_lift() -> None:
    """Tilting the bar's far end down by 60 deg about the TCP needs ~22 cm of height: the
    turn starts only once the lift has gained enough, and the tool stays 1 cm clear."""
    R_goal = R_from_axis_angle([0.0, 1.0, 0.0], math.radians(60.0)) @ R_DOWN
    lift_m, lift_s, turn_s = 0.30, 1.0, 0.8
    # the bar's far end goes down: check the sign of the test's own geometry first
    T_end = lift_turn_pose(T_START, lift_m, R_goal, 10.0, lift_s, 0.0, turn_s)
    assert lowest_point_m(T_end, T_TCP_TOOL, HULL) < T_end[2, 3] - 0.15
    t0 = earliest_turn_start_s(T_START, lift_m, R_goal, lift_s, turn_s, T_TCP_TOOL, HULL, TABLE, 0.01)
    assert 0.0 < t0 < lift_s
    for t in np.linspace(t0, t0 + turn_s + lift_s, 200):
        T = lift_turn_pose(T_START, lift_m, R_goal, float(t), lift_s, t0, turn_s)
        assert lowest_point_m(T, T_TCP_TOOL, HULL) >= TABLE + 0.01 - 1e-9
    # a turn about the vertical keeps the bar level: it may start at once
    R_yaw = R_from_axis_angle([0.0, 0.0, 1.0], math.radians(90.0)) @ R_DOWN
    assert earliest_turn_start_s(T_START, 0.12, R_yaw, 0.6, 0.8, T_TCP_TOOL, HULL, TABLE, 0.0) == 0.0


def test_a_turn_that_no_start_during_the_lift_clears_is_left_for_after_the_lift() -> None:
    """The same 60 deg tilt with a 5 cm lift: the bar's far end (25 cm out) would reach
    ~17 cm below the TCP, into the table, whenever the turn starts; no start is returned
    (the lift then runs alone, before the planner's checked turn), where the old rule
    returned the end of the lift unchecked."""
    R_goal = R_from_axis_angle([0.0, 1.0, 0.0], math.radians(60.0)) @ R_DOWN
    assert earliest_turn_start_s(T_START, 0.05, R_goal, 0.5, 0.8, T_TCP_TOOL, HULL, TABLE, 0.01) is None
    T_top = lift_turn_pose(T_START, 0.05, R_goal, 10.0, 0.5, 0.5, 0.8)
    assert lowest_point_m(T_top, T_TCP_TOOL, HULL) < TABLE  # the geometry behind it
    # with a lift high enough the turn after the lift itself is returned when nothing earlier clears
    t0 = earliest_turn_start_s(T_START, 0.25, R_goal, 0.5, 0.8, T_TCP_TOOL, HULL, TABLE, 0.01)
    assert t0 is not None and 0.0 < t0 <= 0.5


def test_the_combined_motion_ends_at_the_lift_in_the_goal_orientation() -> None:
    R_goal = R_from_axis_angle([1.0, 0.0, 0.0], 1.0) @ R_DOWN
    T = lift_turn_pose(T_START, 0.12, R_goal, 2.0, 0.6, 0.3, 1.2)
    np.testing.assert_allclose(T[:3, 3], T_START[:3, 3] + [0.0, 0.0, 0.12], atol=1e-12)
    assert angle_between_rotations(T[:3, :3], R_goal) < 1e-9


def test_the_joint_space_lift_and_turn_reaches_the_planned_turn_within_the_speed_caps() -> None:
    from robot_handover.episode.lift_turn import joint_lift_turn_q, joint_turn_duration_s

    q_grasp = np.array([-1.0, -1.5, 1.8, -1.9, -1.57, 0.3])
    q_lift = q_grasp + np.array([0.0, -0.05, -0.08, 0.13, 0.0, 0.0])
    q_turn = q_lift + np.array([0.2, -0.1, 0.3, -1.6, 0.4, 2.2])
    cap = np.full(6, 2.0)
    turn_s = joint_turn_duration_s(q_lift, q_turn, cap)
    assert turn_s == pytest.approx(2.2 / 2.0 / (1.0 - TURN_RAMP_SHARE))
    np.testing.assert_allclose(joint_lift_turn_q(q_grasp, q_lift, q_turn, 0.0, 0.5, 0.2, turn_s), q_grasp)
    np.testing.assert_allclose(joint_lift_turn_q(q_grasp, q_lift, q_turn, 9.0, 0.5, 0.2, turn_s), q_turn, atol=1e-12)
    ts = np.linspace(0.2, 0.2 + turn_s, 2001)
    turn_only = np.array([joint_lift_turn_q(q_lift, q_lift, q_turn, t, 0.5, 0.2, turn_s) for t in ts])
    speed = np.abs(np.diff(turn_only, axis=0)) / np.diff(ts)[:, None]
    assert np.all(speed <= cap * (1.0 + 1e-2))


def test_nearest_equivalent_q_takes_each_joint_the_shorter_way_round_within_its_limits() -> None:
    """The same arm pose by the shortest joint motion: the wrist's -3.75 rad becomes +2.53
    rad; a joint whose shorter way would leave its range keeps its value."""
    from robot_handover.episode.lift_turn import nearest_equivalent_q
    from robot_handover.robot.description import kinematic_model

    kin = kinematic_model()
    q_ref = np.array([-2.13, -1.45, 1.95, -2.07, -1.57, -2.05])
    q = q_ref + np.array([-0.48, 0.14, 0.08, 0.5, 0.94, -3.75])
    out = nearest_equivalent_q(q, q_ref, kin.q_min, kin.q_max)
    assert out[5] - q_ref[5] == pytest.approx(-3.75 + 2 * np.pi)
    assert np.allclose(out[:5], q[:5])
    assert np.all(out >= kin.q_min - 1e-9) and np.all(out <= kin.q_max + 1e-9)
    # Forward kinematics repeats every turn: the same TCP pose.
    from robot_handover.kinematics.ik import DampedLeastSquaresIK

    ik = DampedLeastSquaresIK(kin)
    assert np.allclose(ik.fk(out), ik.fk(q), atol=1e-9)
    lim = np.array([-1.0, -1.0, -1.0, -1.0, -1.0, -2 * np.pi]), np.array([1.0, 1.0, 1.0, 1.0, 1.0, -1.0])
    kept = nearest_equivalent_q(np.array([0, 0, 0, 0, 0, -5.0]), np.array([0, 0, 0, 0, 0, -1.5]), *lim)
    assert kept[5] == pytest.approx(-5.0)

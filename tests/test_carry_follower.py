"""The carry's follower: it tracks a moving target without the braking lag, keeps to the
speed cap and the acceleration bound, and stops on a held target without turning back."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from robot_handover.control.carry_follower import CarryFollower

DT = 0.002
A = 2.5


def _run(follower: CarryFollower, p0, target_at, v_at, cap: float, T: float):
    p = np.asarray(p0, float)
    P, V = [p], [follower.v.copy()]
    for k in range(int(round(T / DT))):
        t = (k + 1) * DT
        p = follower.step(p, target_at(t), v_at(t), cap, DT)
        P.append(p)
        V.append(follower.v.copy())
    return np.array(P), np.array(V)


def test_a_steadily_moving_target_is_tracked_with_its_speed_not_a_braking_distance_behind() -> None:
    """At 0.6 m/s the old brake-to-arrive law lagged by v^2 / (2 a) = 72 mm; the follower
    with the look-ahead is within a few ticks of it once it has caught up."""
    v = np.array([0.6, 0.0, 0.0])
    f = CarryFollower(A)
    P, V = _run(f, np.zeros(3), lambda t: v * t, lambda t: v, cap=1.0, T=1.5)
    lag = v[0] * 1.5 - P[-1, 0]
    assert abs(lag) < 4 * v[0] * DT
    assert V[-1, 0] == pytest.approx(0.6, abs=0.01)


def test_the_speed_cap_and_the_acceleration_bound_hold() -> None:
    v = np.array([0.0, 1.2, 0.0])
    f = CarryFollower(A)
    P, V = _run(f, np.zeros(3), lambda t: v * t, lambda t: v, cap=0.5, T=1.0)
    speed = np.linalg.norm(V, axis=1)
    assert speed.max() <= 0.5 + 1e-9
    accel = np.linalg.norm(np.diff(V, axis=0), axis=1) / DT
    assert accel.max() <= A * (1 + 1e-9)


def test_a_target_that_holds_at_once_is_braked_to_within_the_braking_distance_and_not_turned_back() -> None:
    """The transport holds (a lost hand): its target stops dead; the follower brakes at
    the bound, travels at most v^2 / (2 a) further, and never moves back toward the start."""
    v = np.array([0.7, 0.0, 0.0])
    f = CarryFollower(A)
    t_hold = 1.0
    target = lambda t: v * min(t, t_hold)  # noqa: E731
    vel = lambda t: v if t < t_hold else np.zeros(3)  # noqa: E731
    P, V = _run(f, np.zeros(3), target, vel, cap=1.0, T=2.0)
    k_hold = int(round(t_hold / DT))
    x_hold = P[k_hold, 0]
    v_hold = V[k_hold, 0]
    assert P[-1, 0] - x_hold <= v_hold ** 2 / (2 * A) + 2 * v_hold * DT
    assert np.all(np.diff(P[k_hold:, 0]) >= -1e-12)
    assert np.linalg.norm(V[-1]) < 1e-6


def test_it_arrives_at_a_still_goal_and_stops_there() -> None:
    goal = np.array([0.3, -0.2, 0.1])
    f = CarryFollower(A)
    P, V = _run(f, np.zeros(3), lambda t: goal, lambda t: np.zeros(3), cap=0.8, T=2.0)
    assert np.linalg.norm(P[-1] - goal) < 1e-3
    assert np.linalg.norm(V[-1]) < 1e-3


@settings(max_examples=40, deadline=None)
@given(st.floats(0.05, 1.0), st.floats(0.1, 1.5), st.floats(0.5, 5.0))
def test_property_never_faster_than_the_cap_nor_above_the_acceleration(v_target: float, cap: float, a: float) -> None:
    v = np.array([v_target, 0.3 * v_target, 0.0])
    f = CarryFollower(a)
    _, V = _run(f, np.zeros(3), lambda t: v * t, lambda t: v, cap=cap, T=0.6)
    assert np.linalg.norm(V, axis=1).max() <= cap + 1e-9
    assert (np.linalg.norm(np.diff(V, axis=0), axis=1) / DT).max() <= a * (1 + 1e-9)


@pytest.mark.parametrize("bad", [0.0, -1.0, float("nan"), float("inf")])
def test_a_bad_acceleration_is_refused_with_the_value(bad: float) -> None:
    with pytest.raises(ValueError, match="accel_m_s2"):
        CarryFollower(bad)


def test_a_target_resuming_behind_the_follower_is_waited_for_not_backed_up_to() -> None:
    """After a hold the transport resumes from where it held, behind a follower that braked
    past it: the follower waits for it to come level, then tracks it again."""
    v = np.array([0.7, 0.0, 0.0])
    f = CarryFollower(A)
    t_hold, t_resume = 1.0, 1.5

    def target(t: float) -> np.ndarray:
        if t < t_hold:
            return v * t
        if t < t_resume:
            return v * t_hold
        return v * (t_hold + (t - t_resume))

    def vel(t: float) -> np.ndarray:
        return np.zeros(3) if t_hold <= t < t_resume else v

    P, _ = _run(f, np.zeros(3), target, vel, cap=1.0, T=3.0)
    assert np.all(np.diff(P[:, 0]) >= -1e-12)
    assert abs(P[-1, 0] - target(3.0)[0]) < 4 * v[0] * DT


def test_a_desired_motion_that_reverses_is_followed() -> None:
    v = np.array([0.4, 0.0, 0.0])
    f = CarryFollower(A)
    target = lambda t: v * t if t < 0.8 else v * (1.6 - t)  # noqa: E731
    vel = lambda t: v if t < 0.8 else -v  # noqa: E731
    P, _ = _run(f, np.zeros(3), target, vel, cap=1.0, T=1.6)
    assert abs(P[-1, 0]) < 0.02

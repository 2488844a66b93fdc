"""ISO/TS 15066's power-and-force limit and speed-and-separation distance as the speed cap
near the receiver: the standard's numbers, the round trip of eq (1), monotonicity."""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings, strategies as st

from robot_handover.control.speed_separation import (BODY_REGIONS, SpeedSeparationConfig, pfl_max_relative_speed_m_s,
                                                     robot_effective_mass_kg, ssm_max_speed_m_s)
from robot_handover.errors import ConfigError


def test_the_hand_contact_speed_follows_annex_a():
    # m_R = 20.6/2 + 1.5 = 11.8 kg; mu = (1/0.6 + 1/11.8)^-1 = 0.571 kg; v = 140 / sqrt(mu 75 000) = 0.677 m/s.
    m_R = robot_effective_mass_kg(20.6, 1.5)
    assert m_R == pytest.approx(11.8)
    v = pfl_max_relative_speed_m_s(BODY_REGIONS["hand"], m_R)
    assert v == pytest.approx(0.677, abs=0.002)
    assert pfl_max_relative_speed_m_s(BODY_REGIONS["hand"], m_R, transient=True) == pytest.approx(2 * v)
    # The energy at that speed, mu v^2 / 2, equals the spring's at the force limit, F^2 / (2k).
    mu = 1.0 / (1.0 / 0.6 + 1.0 / m_R)
    assert 0.5 * mu * v * v == pytest.approx(140.0**2 / (2 * 75_000.0), rel=1e-9)


def test_no_transient_contact_with_the_face():
    assert pfl_max_relative_speed_m_s(BODY_REGIONS["face"], 11.8) == 0.0


@settings(max_examples=60, deadline=None)
@given(d=st.floats(0.15, 2.0), v_h=st.floats(0.0, 1.6), t_r=st.floats(0.02, 0.3), a=st.floats(0.5, 10.0))
def test_the_ssm_speed_makes_the_protective_distance_equal_the_separation(d, v_h, t_r, a):
    c = 0.1
    v = ssm_max_speed_m_s(d, v_h, t_r, a, c)
    if v == 0.0:
        assert v_h * t_r + c >= d
        return
    s_p = v_h * (t_r + v / a) + v * t_r + v * v / (2 * a) + c
    assert s_p == pytest.approx(d, rel=1e-9, abs=1e-12)


def test_the_cap_rises_with_separation_and_falls_with_the_hands_approach():
    rule = SpeedSeparationConfig()
    caps = [rule.limit_m_s(d) for d in (0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.8)]
    assert all(b >= a for a, b in zip(caps, caps[1:]))
    assert caps[0] == pytest.approx(rule.contact_speed_m_s)  # at contact range: the PFL speed
    assert caps[-1] == pytest.approx(rule.max_speed_m_s)
    assert rule.limit_m_s(0.05, 0.4) == pytest.approx(rule.contact_speed_m_s - 0.4)
    assert rule.limit_m_s(0.05, 5.0) == rule.min_speed_m_s  # a hand rushing in: creep


@pytest.mark.parametrize("kwargs, match", [
    (dict(region="elbow"), "unknown body region 'elbow'"),
    (dict(payload_kg=-1.0), "payload -1.0"),
    (dict(min_speed_m_s=2.0), "min_speed_m_s"),
    (dict(stop_decel_m_s2=0.0), "stop_decel_m_s2"),
])
def test_bad_settings_are_refused_with_the_value(kwargs, match):
    with pytest.raises(ConfigError, match=match):
        SpeedSeparationConfig(**kwargs)


def test_ssm_refuses_a_negative_reaction_time():
    with pytest.raises(ConfigError, match="reaction_s"):
        ssm_max_speed_m_s(1.0, 0.0, -0.1, 2.0, 0.1)
    assert math.isfinite(ssm_max_speed_m_s(1.0, 0.0, 0.1, 2.0, 0.1))


@given(st.floats(0.0, 1.0), st.floats(0.0, 1.0), st.floats(0.0, 2.0))
@settings(max_examples=80, deadline=None)
def test_the_gap_rule_stops_at_no_gap_and_grows_with_the_gap(gap, more, v_h):
    """The cap for the robot's own parts: the separation distance of eq (1) with no intrusion
    term held at the gap (a round trip), 0 at no gap (no creep, no contact allowance), never
    falling as the gap grows, and no higher than the handle rule's cap at the same distance
    once that rule's intrusion term is counted."""
    c = SpeedSeparationConfig()
    v = c.gap_limit_m_s(gap, v_h)
    assert c.gap_limit_m_s(0.0, v_h) == 0.0
    assert c.gap_limit_m_s(gap + more, v_h) >= v - 1e-12
    if 0.0 < v < c.max_speed_m_s:
        a, T = c.stop_decel_m_s2, c.reaction_s
        assert v_h * (T + v / a) + v * T + v * v / (2 * a) == pytest.approx(gap, abs=1e-9)
    assert v <= c.limit_m_s(gap + c.intrusion_m, v_h) + 1e-12


def test_the_gap_rule_is_slower_than_the_contact_allowance_at_contact_range():
    c = SpeedSeparationConfig()
    # 1 cm from the hand, the hand still: the handle may close in at the hand's PFL speed...
    assert c.limit_m_s(0.01, 0.0) == pytest.approx(c.contact_speed_m_s)
    # ... the gripper only as fast as it can stop within the centimetre (~0.09 m/s)
    v = c.gap_limit_m_s(0.01, 0.0)
    assert 0.05 < v < 0.12

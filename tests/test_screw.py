"""Exponential coordinates and screws (geometry/screw.py): round trips to numerical tolerance."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from robot_handover.geometry.screw import (
    apply_screw,
    relative_screw,
    screw_from_transform,
    screw_similarity,
    se3_exp,
    se3_log,
    swing_twist_angle,
)
from robot_handover.geometry.transforms import R_from_axis_angle, assert_T_close, make_T, so3_exp

vec = st.lists(st.floats(-1.0, 1.0, allow_nan=False), min_size=3, max_size=3)


def _T(w, p):
    return make_T(so3_exp(np.asarray(w) * 2.9), np.asarray(p) * 0.5)


@settings(max_examples=60, deadline=None)
@given(vec, vec)
def test_exp_log_round_trip(w, p):
    T = _T(w, p)
    # Matrix entries, not the arccos-based angle (whose resolution near 0 is ~1e-8 rad).
    np.testing.assert_allclose(se3_exp(se3_log(T)), T, atol=1e-9)


@settings(max_examples=60, deadline=None)
@given(vec, vec, vec, vec)
def test_segment_to_screw_and_back(w0, p0, w1, p1):
    """segment (T0 -> T1) -> screw (S, theta) -> segment: T0 exp([S] theta) == T1."""
    T0, T1 = _T(w0, p0), _T(w1, p1)
    sc = relative_screw(T0, T1)
    assert sc.theta >= 0
    if not sc.is_translation:
        assert np.linalg.norm(sc.omega) == pytest.approx(1.0, abs=1e-12)
        assert sc.theta <= np.pi + 1e-12
    np.testing.assert_allclose(apply_screw(T0, sc.S, sc.theta), T1, atol=1e-9)


def test_pure_rotation_about_offset_axis():
    """A 90 deg turn about the z axis through q = (1, 0, 0): pitch 0, axis point q."""
    q = np.array([1.0, 0.0, 0.0])
    R = R_from_axis_angle([0, 0, 1], np.pi / 2)
    T = make_T(R, q - R @ q)
    sc = screw_from_transform(T)
    assert sc.theta == pytest.approx(np.pi / 2, abs=1e-12)
    np.testing.assert_allclose(sc.omega, [0, 0, 1], atol=1e-12)
    np.testing.assert_allclose(sc.point_on_axis, q, atol=1e-12)
    assert sc.pitch_m_per_rad == pytest.approx(0.0, abs=1e-12)


def test_pure_translation_and_near_pi():
    sc = screw_from_transform(make_T(np.eye(3), [0.0, 0.3, 0.4]))
    assert sc.is_translation and sc.theta == pytest.approx(0.5)
    np.testing.assert_allclose(sc.S[3:], [0, 0.6, 0.8], atol=1e-12)
    T = make_T(R_from_axis_angle([1, 1, 0], np.pi - 1e-8), [0.1, 0.2, 0.3])
    assert_T_close(se3_exp(se3_log(T)), T, atol_m=1e-7, atol_rad=1e-7)


def test_similarity_and_twist():
    S = np.array([0, 0, 1.0, 0, 0, 0])
    assert screw_similarity(S, S) == pytest.approx(1.0)
    # Same direction, axis 5 cm away: similarity e^-1.
    S_off = np.array([0, 0, 1.0, *(-np.cross([0, 0, 1.0], [0.05, 0, 0]))])
    assert screw_similarity(S, S_off) == pytest.approx(np.exp(-1.0), rel=1e-9)
    assert screw_similarity(S, -S) == 0.0
    assert screw_similarity(S, [0, 0, 0, 1.0, 0, 0]) == 0.0
    R = R_from_axis_angle([0, 0, 1], 2.0) @ R_from_axis_angle([1, 0, 0], 0.1)
    assert swing_twist_angle(R, [0, 0, 1]) == pytest.approx(2.0, abs=0.01)
    with pytest.raises(ValueError, match="6-vector"):
        se3_exp([1.0, 2.0])

"""Coupling terms of paper 002 eqs (6)-(10), Table 1 and the virtual compliance of eq (11)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from robot_handover.control.coupling import (
    A_D,
    DELTA_D,
    SETTINGS,
    CouplingParams,
    DistanceFilter,
    HandDistanceCoupling,
    ReactiveConfig,
    Sigmoid,
    VirtualCompliance,
    paper_setting,
)


def test_table1_values():
    r1, r2 = SETTINGS["R1"], SETTINGS["R2"]
    assert (r1.sigma_dd.a, r1.sigma_dd.delta, r1.k_s, r1.k_t) == (6.7, 0.23, 5.0, 4.4)
    assert (r2.sigma_dd.a, r2.sigma_dd.delta, r2.k_s, r2.k_t) == (7.8, 0.08, 7.9, 5.4)
    for s in SETTINGS.values():
        assert (s.sigma_d.a, s.sigma_d.delta, s.alpha_d) == (13.0, -0.35, 20.0)
    cfg = paper_setting("nr")
    assert not cfg.coupling.active
    assert (cfg.dmp.tau0, cfg.dmp.alpha_x, cfg.dmp.beta, cfg.k_ext) == (1.0, 20.0, 5.0, 0.7)


def test_sigma_d_almost_linear_on_02_05():
    # 002 §3.1.1: a_d, delta_d chosen "to produce an almost linear response" on [0.2, 0.5].
    sd = Sigmoid(A_D, DELTA_D)
    y = np.linspace(0.2, 0.5, 31)
    v = np.array([sd(a) for a in y])
    chord = v[0] + (y - 0.2) / 0.3 * (v[-1] - v[0])
    assert sd(0.35) == pytest.approx(0.5)
    assert np.max(np.abs(v - chord)) < 0.05
    assert v[-1] - v[0] > 0.7  # and it spans most of (0, 1) there


def test_nr_has_no_coupling():
    c = HandDistanceCoupling(SETTINGS["NR"])
    c.reset(0.5)
    for d in np.linspace(0.5, 0.0, 100):
        c.update(0.002, d)
        assert c.C_t == 0.0 and c.c_s == 0.0
    assert c.tau(1.0) == 1.0


def test_r1_values_for_a_still_hand_far_away():
    c = HandDistanceCoupling(SETTINGS["R1"])
    c.reset(0.5)
    sig_d = 1.0 / (1.0 + math.exp(-13.0 * (1.0 - 0.35)))
    sig_dd = 1.0 / (1.0 + math.exp(-6.7 * 0.23))
    assert c.C_t == pytest.approx(4.4 * sig_d * sig_dd)
    assert c.c_s == pytest.approx(5.0 * sig_d * sig_dd)
    assert c.tau(1.0) == pytest.approx(1.0 + 4.4 * sig_d * sig_dd)


def test_approaching_hand_releases_the_coupling_and_withdrawing_hand_keeps_it():
    dt = 0.002
    app, wd = HandDistanceCoupling(SETTINGS["R2"]), HandDistanceCoupling(SETTINGS["R2"])
    app.reset(0.5)
    wd.reset(0.5)
    for k in range(150):  # 0.3 s at 1 m/s toward / away from g
        app.update(dt, 0.5 - 1.0 * dt * (k + 1))
        wd.update(dt, 0.5 + 1.0 * dt * (k + 1))
    assert app.filter.dd_f < -0.5 and wd.filter.dd_f > 0.5
    assert app.C_t < 0.1 * wd.C_t
    assert wd.C_t > 0.95 * SETTINGS["R2"].k_t


def test_filter_is_critically_damped_unit_gain():
    f = DistanceFilter(20.0)
    f.reset(0.0)
    ys = []
    for _ in range(1000):
        f.step(0.002, 1.0)
        ys.append(f.d_f)
    ys = np.array(ys)
    assert ys.max() <= 1.0 + 1e-6  # no overshoot
    assert ys[-1] == pytest.approx(1.0, abs=1e-4)
    # Critically damped at omega = alpha_d / 2 = 10 rad/s: 1 - (1 + w t) e^{-w t} at t = 0.2 s.
    w, t = 10.0, 0.2
    assert ys[99] == pytest.approx(1 - (1 + w * t) * math.exp(-w * t), abs=0.02)


@settings(max_examples=200, deadline=None)
@given(
    name=st.sampled_from(["R1", "R2"]),
    ds=st.lists(st.floats(0.0, 2.0), min_size=1, max_size=40),
    d0=st.floats(0.05, 1.5),
)
def test_coupling_terms_are_never_negative(name, ds, d0):
    c = HandDistanceCoupling(SETTINGS[name])
    c.reset(d0)
    for d in ds:
        for _ in range(5):
            c.update(0.002, d)
        assert 0.0 <= c.C_t <= SETTINGS[name].k_t
        assert 0.0 <= c.c_s <= SETTINGS[name].k_s
        assert c.tau(1.0) >= 1.0


@pytest.mark.parametrize(
    "make, text",
    [
        (lambda: CouplingParams("x", k_s=-1.0, k_t=1.0, sigma_dd=Sigmoid(6.7, 0.23)), "k_s = -1.0 is outside its valid range [0.0, 50.0]"),
        (lambda: CouplingParams("x", k_s=1.0, k_t=60.0, sigma_dd=Sigmoid(6.7, 0.23)), "[0.0, 50.0]"),
        (lambda: CouplingParams("x", k_s=1.0, k_t=1.0, sigma_dd=Sigmoid(6.7, 0.23), alpha_d=0.0), "(0.0, 200.0]"),
        (lambda: Sigmoid(0.0, 0.1), "(0.0, 100.0]"),
        (lambda: Sigmoid(5.0, 9.0), "[-5.0, 5.0]"),
        (lambda: ReactiveConfig(k_ext=-0.1), "[0.0, 10.0]"),
        (lambda: VirtualCompliance(11.0), "[0.0, 10.0]"),
        (lambda: paper_setting("R3"), "expected one of"),
        (lambda: HandDistanceCoupling(SETTINGS["R1"]).reset(0.0), "d0"),
    ],
)
def test_out_of_range_parameters_are_refused(make, text):
    with pytest.raises(ValueError) as e:
        make()
    assert text in str(e.value)


def test_virtual_compliance_term():
    assert VirtualCompliance(0.7).term(10.0) == pytest.approx(7.0)

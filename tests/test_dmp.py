"""The DMP of paper 002 eqs (1)-(5), (11) and its KNN-learned minimum-jerk forcing term."""

from __future__ import annotations

import math
import tracemalloc

import numpy as np
import pytest

from robot_handover.control.dmp import MOTION_DURATION_S, CartesianDMP, DMPParams
from robot_handover.control.dmp_forcing import learn_min_jerk_forcing, min_jerk_reference

DT = 0.002


@pytest.fixture(scope="module")
def forcing():
    return learn_min_jerk_forcing()


def run(dmp: CartesianDMP, T: float, tau: float = 1.0, c_s: float = 0.0, f=(0.0, 0.0, 0.0)):
    n = int(round(T / DT))
    xs, vs = np.zeros((n, 3)), np.zeros((n, 3))
    for k in range(n):
        dmp.step(DT, tau, c_s, *f)
        xs[k], vs[k] = dmp.position(), dmp.velocity()
    return (np.arange(n) + 1) * DT, xs, vs


def settle_time(t, xs, vs, g, tol_m=0.01, tol_v=0.01):
    """First time after which the position stays within tol_m of g and slower than tol_v."""
    bad = (np.linalg.norm(xs - g, axis=1) >= tol_m) | (np.linalg.norm(vs, axis=1) >= tol_v)
    idx = np.nonzero(bad)[0]
    return t[idx[-1] + 1] if len(idx) else t[0]


def test_uncoupled_motion_reproduces_min_jerk(forcing):
    dmp = CartesianDMP(forcing.table)
    x0, g = np.array([0.3, -0.2, 0.2]), np.array([0.6, 0.1, 0.35])
    dmp.reset(x0, g)
    t, xs, _ = run(dmp, 2.0)
    ref, _, _ = min_jerk_reference(MOTION_DURATION_S, t)
    progress = (xs - x0) @ (g - x0) / np.dot(g - x0, g - x0)
    # KNN table + 2 ms semi-implicit Euler: well under 1 % of the distance.
    assert np.max(np.abs(progress - ref)) < 0.01
    # Shared phase and identical gains: the three DOFs stay on the straight line.
    off_line = xs - x0 - np.outer(progress, g - x0)
    assert np.max(np.linalg.norm(off_line, axis=1)) < 1e-9


@pytest.mark.parametrize("dist", [0.15, 0.4, 0.8])
def test_nr_converges_in_about_1_3_s(forcing, dist):
    dmp = CartesianDMP(forcing.table)
    x0 = np.array([0.4, 0.0, 0.3])
    g = x0 + dist * np.array([0.0, 0.8, 0.6])
    dmp.reset(x0, g)
    t, xs, vs = run(dmp, 3.0)
    ts = settle_time(t, xs, vs, g)
    assert abs(ts - 1.3) <= 0.15, ts  # 002 §5.1: converges in ~1.3 s
    assert np.linalg.norm(xs[-1] - g) < 0.01
    # Critically damped, no overshoot past the goal along the path.
    progress = (xs - x0) @ (g - x0) / dist**2
    assert progress.max() < 1.0 + 1e-3


def test_time_constant_scales_duration(forcing):
    dmp = CartesianDMP(forcing.table)
    x0, g = np.zeros(3), np.array([0.4, 0.0, 0.0])
    dmp.reset(x0, g)
    t1, xs1, vs1 = run(dmp, 4.0, tau=1.0)
    dmp.reset(x0, g)
    t2, xs2, vs2 = run(dmp, 8.0, tau=2.0)
    # tau = 2 tau0 is the same motion at half speed (eqs 1, 3, 5); the 1 cm/s speed criterion
    # is reached relatively earlier at half speed, so compare positions at matching phase.
    i = np.searchsorted(t1, 0.6)
    j = np.searchsorted(t2, 1.2)
    assert abs(xs1[i, 0] - xs2[j, 0]) < 2e-3
    assert abs(vs1[:, 0].max() - 2 * vs2[:, 0].max()) < 0.01 * vs1[:, 0].max()


def test_phase_is_monotone_and_follows_eq3(forcing):
    p = DMPParams()
    dmp = CartesianDMP(forcing.table, p)
    dmp.reset(np.zeros(3), np.ones(3) * 0.1)
    s = []
    for _ in range(500):
        dmp.step(DT, 1.0)
        s.append(dmp.s)
    assert np.all(np.diff(s) < 0)
    assert s[-1] == pytest.approx(math.exp(-p.alpha_s * 1.0), rel=1e-9)
    assert p.alpha_s == pytest.approx(math.log(100) / 1.3)


def test_online_goal_update_converges_to_new_goal(forcing):
    dmp = CartesianDMP(forcing.table)
    dmp.reset(np.zeros(3), np.array([0.4, 0.0, 0.0]))
    run(dmp, 0.6)
    g2 = np.array([0.45, 0.1, -0.05])
    dmp.set_goal(g2)
    _, xs, _ = run(dmp, 2.5)
    assert np.linalg.norm(xs[-1] - g2) < 0.01


def test_virtual_compliance_static_offset(forcing):
    # Eq (11) at rest: alpha_x beta_x (g - x) + k_ext f_ext = 0  ->  x = g + k_ext f / (alpha beta).
    p = DMPParams()
    dmp = CartesianDMP(forcing.table, p)
    g = np.array([0.5, 0.0, 0.3])
    dmp.reset(g, g)
    k_ext, f = 0.7, 10.0
    _, xs, _ = run(dmp, 3.0, f=(k_ext * f, 0.0, 0.0))
    expected = k_ext * f / (p.alpha_x * p.beta)
    assert xs[-1, 0] - g[0] == pytest.approx(expected, rel=1e-3)


def test_tabulated_forcing_matches_regressor(forcing):
    s = np.random.default_rng(0).uniform(0.0, 1.0, 300)
    knn = forcing.regressor.predict(s.reshape(-1, 1))
    tab = np.array([forcing.table(v) for v in s])
    scale = np.max(np.abs(forcing.f_nl_samples))
    assert np.max(np.abs(knn - tab)) < 0.02 * scale


def test_step_does_not_allocate(forcing):
    dmp = CartesianDMP(forcing.table)
    dmp.reset(np.zeros(3), np.array([0.3, 0.2, 0.1]))
    for _ in range(50):
        dmp.step(DT, 1.5, 2.0, 0.1, 0.0, 0.0)
    tracemalloc.start()
    before = tracemalloc.get_traced_memory()[0]
    for _ in range(2000):
        dmp.step(DT, 1.5, 2.0, 0.1, 0.0, 0.0)
    after, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    assert after - before < 1024 and peak - before < 4096


@pytest.mark.parametrize(
    "kw, text",
    [
        ({"tau0": 0.0}, "(0.05, 10.0]"),
        ({"alpha_x": -1.0}, "(0.0, 100.0]"),
        ({"alpha_x": 20.0, "beta_x": 30.0}, "(0.0, 20.0]"),
        ({"alpha_s": float("nan")}, "(0.0, 50.0]"),
    ],
)
def test_params_out_of_range_are_refused_with_range(kw, text):
    with pytest.raises(ValueError) as e:
        DMPParams(**kw)
    assert text in str(e.value)


def test_reset_refuses_bad_vectors(forcing):
    dmp = CartesianDMP(forcing.table)
    with pytest.raises(ValueError, match="finite"):
        dmp.reset(np.zeros(3), np.array([np.nan, 0, 0]))


def test_the_default_spring_is_critically_damped_and_does_not_overshoot() -> None:
    """002 §3.1: beta_x = alpha_x / 4 makes the transformation system critically damped: with
    no forcing term it comes to the goal without passing it. An underdamped spring
    (beta_x = alpha_x / 3, ζ = 0.87) overshoots by ~0.4 % of the way - the default must not."""
    p = DMPParams()
    assert p.beta == pytest.approx(p.alpha_x / 4.0)
    x0, g = np.zeros(3), np.array([0.3, 0.0, 0.0])
    zero = lambda s: 0.0  # noqa: E731
    dmp = CartesianDMP(zero, p)
    dmp.reset(x0, g)
    _, xs, _ = run(dmp, 3.0)
    assert xs[:, 0].max() <= g[0] + 1e-9
    assert abs(xs[-1, 0] - g[0]) < 1e-3
    under = CartesianDMP(zero, DMPParams(beta_x=p.alpha_x / 3.0))
    under.reset(x0, g)
    _, xu, _ = run(under, 3.0)
    assert xu[:, 0].max() > g[0] + 1e-3

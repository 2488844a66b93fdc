"""The wrist sensor's drift check (control.wrist_drift) and what the episode does on it."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from robot_handover.control.wrist_drift import WristDriftConfig, WristDriftMonitor
from robot_handover.errors import ConfigError
from robot_handover.eval.scenarios import default_config, run_scenario

DT = 0.002


def feed(monitor: WristDriftMonitor, loads, t0: float = 0.0) -> float | None:
    """Feed one load a tick; the time the drift was found, or None."""
    for i, f in enumerate(loads):
        if monitor.update(t0 + i * DT, float(f)):
            return monitor.t_drift
    return None


def test_a_steady_rate_is_found_once_past_the_tolerance_and_stays_found():
    w = 4.7
    m = WristDriftMonitor(WristDriftConfig(), w)
    assert m.tolerance_n == pytest.approx(0.15 * w)  # above the 0.3 N floor for a 4.7 N tool
    t = np.arange(0.0, 2.0, DT)
    t_found = feed(m, w + 2.0 * t)  # 2 N/s
    # The window's median lags by half of it, persistence adds 0.15 s: 0.35 + 0.15 + 0.15 s.
    assert t_found == pytest.approx(m.tolerance_n / 2.0 + 0.15 + 0.15, abs=0.02)
    assert m.departure_n > m.tolerance_n
    assert m.update(t[-1] + DT, w)  # latched: a good reading later does not clear it


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_either_direction_counts_and_noise_or_a_knock_does_not(sign):
    rng = np.random.default_rng(0)
    w = 0.96
    t = np.arange(0.0, 3.0, DT)
    noisy = w + rng.normal(0.0, 0.1, t.size)
    knock = noisy.copy()
    knock[500:525] += 20.0  # a 50 ms, 20 N knock
    assert feed(WristDriftMonitor(WristDriftConfig(), w), knock) is None
    assert feed(WristDriftMonitor(WristDriftConfig(), w), w + sign * 0.5 + rng.normal(0, 0.1, t.size)) is not None


def test_too_few_readings_never_decide_and_non_finite_ones_are_not_a_drift():
    m = WristDriftMonitor(WristDriftConfig(min_samples=10), 1.0)
    assert feed(m, [5.0] * 9) is None
    assert feed(WristDriftMonitor(WristDriftConfig(), 1.0), [float("nan")] * 500) is None


def test_bad_settings_are_refused_with_the_value():
    with pytest.raises(ConfigError, match="tolerance_n"):
        WristDriftConfig(tolerance_n=0.0)
    with pytest.raises(ConfigError, match="persist_s"):
        WristDriftConfig(persist_s=-1.0)
    with pytest.raises(ConfigError, match="weight_n"):
        WristDriftMonitor(WristDriftConfig(), float("inf"))


def test_a_drifting_wrist_stops_the_arm_with_the_tool_held_before_the_receiver_comes_near():
    """The default screwdriver, seed 3, the wrist drifting 2 N/s from 0.3 s after the lift:
    the drift is found in the carry with the receiver's hand away, and the arm stops holding
    the tool. Without the check the release reads a heavier tool and never lets go: the
    receiver pulls for the whole 8 s of the transfer."""
    cfg = replace(default_config("demo"), seed=3, faults=("ft-bias-drift",))
    cfg = replace(cfg, episode=replace(cfg.episode, compute_budget_s=(0.1, 0.5)))
    run = run_scenario(cfg, None, plots=False)
    res = run.result
    assert res.failure == "sensor_fault", (res.failure, res.failure_detail)
    assert res.trace["truth_robot_holds"][-1] == 1.0 and res.trace["truth_receiver_holds"][-1] == 0.0
    assert res.metrics["robot_receiver_contacts"] == 0
    found = [e for e in res.events if e["event"] == "wrist_drift"]
    assert found and found[0]["departure_n"] > found[0]["tolerance_n"]
    off = replace(cfg, episode=replace(cfg.episode, wrist_drift=None))
    res_off = run_scenario(off, None, plots=False).result
    assert res_off.failure == "timeout", (res_off.failure, res_off.failure_detail)


def test_a_fault_free_carry_stays_well_inside_the_tolerance():
    cfg = replace(default_config("demo"), seed=1)
    cfg = replace(cfg, episode=replace(cfg.episode, compute_budget_s=(0.1, 0.5)))
    res = run_scenario(cfg, None, plots=False).result
    assert res.success
    assert res.metrics["wrist_drift_found"] == 0.0
    assert res.metrics["wrist_drift_max_departure_n"] < 0.15  # of the 0.3 N tolerance

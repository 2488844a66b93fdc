"""MERL % and transfer time (003 §VI-B) on synthetic receiver loads."""

from __future__ import annotations

import math

import numpy as np
import pytest

from robot_handover.eval.transfer_metrics import (
    episode_transfer_metrics,
    merl_percent,
    transfer_time_s,
)

W = 4.0
T = np.arange(0.0, 2.0, 0.002)


def ramp_load(t0=0.5, dur=0.5, excess=0.4):
    """Receiver load: linear 0 -> W + excess over dur from t0, then back to W 50 ms later."""
    f = np.clip((T - t0) / dur, 0, 1) * (W + excess)
    f[T > t0 + dur + 0.05] = W
    return f


def test_merl_is_excess_over_weight_in_percent() -> None:
    assert merl_percent(ramp_load(excess=0.4), W) == pytest.approx(10.0, abs=1e-9)
    assert merl_percent(ramp_load(excess=1.7), W) == pytest.approx(42.5, abs=1e-9)


def test_transfer_time_delta_thresholds() -> None:
    # Small excess (inside delta2): ends when the ramp enters W - 0.7 N.
    f = ramp_load(excess=0.4)
    t_start = 0.5 + 0.7 / (W + 0.4) * 0.5
    t_end = 0.5 + (W - 0.7) / (W + 0.4) * 0.5
    assert transfer_time_s(T, f, W) == pytest.approx(t_end - t_start, abs=0.005)
    # Large excess: the ramp crosses the band in 70 ms (< the 0.1 s hold), so the transfer ends
    # only when the load comes back to the weight, 50 ms after the peak.
    f = ramp_load(dur=0.3, excess=2.0)
    t_start = 0.5 + 0.7 / (W + 2.0) * 0.3
    assert transfer_time_s(T, f, W) == pytest.approx(0.85 - t_start, abs=0.005)


def test_transfer_time_nan_when_never_settled() -> None:
    f = np.clip((T - 0.5) / 0.5, 0, 1) * 2.0  # receiver never takes the weight
    assert math.isnan(transfer_time_s(T, f, W))


def test_episode_metrics_dict_drop_and_bump() -> None:
    z = np.full(T.size, 1.0)
    z[T > 0.3] = 1.0 - 4.9 * (T[T > 0.3] - 0.3) ** 2  # free fall after a release at 0.3 s
    bump = (T > 0.25) & (T < 0.29)
    m = episode_transfer_metrics(T, np.zeros(T.size), z, 0.3, bump, W)
    assert set(m) == {"merl_percent", "transfer_time_s", "dropped", "released_on_bump"}
    assert m["dropped"] and m["released_on_bump"] and m["transfer_time_s"] is None
    assert m["merl_percent"] == pytest.approx(-100.0)
    m = episode_transfer_metrics(T, ramp_load(), np.ones(T.size), 1.0, np.zeros(T.size, bool), W)
    # The load enters the band at 0.875 s, but the robot lets go only at 1.0 s: the transfer
    # ends there (1.0 - 0.5795 s), not on the way up.
    t_start = 0.5 + 0.7 / (W + 0.4) * 0.5
    assert not m["dropped"] and not m["released_on_bump"] and m["transfer_time_s"] == pytest.approx(1.0 - t_start, abs=0.005)


def test_transfer_ends_no_earlier_than_the_release() -> None:
    """A load that rises through the weight and lingers there while the giver still grips
    (the receiver's pull growing slowly) has not settled: with the release time the transfer
    ends at the first settle from the release on; without it, on the way up."""
    f = np.clip((T - 0.5) / 0.4, 0, 1) * W + 0.5 * W * np.clip(T - 0.9, 0, None)  # rise, then a slow pull
    f[T >= 1.3] = W  # the giver lets go at 1.3 s: the receiver holds the weight
    t_start = 0.5 + 0.7 / W * 0.4
    t_in = 0.5 + (W - 0.7) / W * 0.4
    assert transfer_time_s(T, f, W) == pytest.approx(t_in - t_start, abs=0.005)
    assert transfer_time_s(T, f, W, release_time_s=1.3) == pytest.approx(1.3 - t_start, abs=0.005)
    assert transfer_time_s(T, f, W, release_time_s=0.2) == pytest.approx(t_in - t_start, abs=0.005)


def test_bad_inputs_are_named() -> None:
    with pytest.raises(ValueError, match="weight_n"):
        merl_percent([1.0, 2.0], 0.0)
    with pytest.raises(ValueError, match="receiver_load_n has 3 samples"):
        transfer_time_s([0.0, 0.1], [0.0, 1.0, 2.0], W)


def test_a_touch_transient_does_not_start_the_transfer() -> None:
    """A hand touching the tool as its fingers close (a 30 ms spike above δ1, 0.3 s before
    the take) leaves the start at the take's own rise; a spike that lasts the hold starts it."""
    f = ramp_load(excess=0.4)
    t_start = 0.5 + 0.7 / (W + 0.4) * 0.5
    base = transfer_time_s(T, f, W)
    touched = f.copy()
    touched[(T >= 0.2) & (T < 0.23)] = 1.5
    assert transfer_time_s(T, touched, W) == pytest.approx(base, abs=1e-9)
    held = f.copy()
    held[(T >= 0.2) & (T < 0.35)] = 1.5  # above δ1 for 0.15 s: the transfer starts there
    assert transfer_time_s(T, held, W) == pytest.approx(base + (t_start - 0.2), abs=0.005)

"""Object-transfer metrics of 003 §VI-B, from the receiver's measured load force.

* MERL % (maximum excess receiver load): ``(max f_R − W)/W · 100``, how hard the
  receiver had to pull beyond the weight ``W``.
* Transfer time: from the receiver's load first rising above ``δ1`` (and staying there,
  not a touch's transient) to when it first settles at the weight within ``δ2`` (δ1 = δ2 =
  0.7 N, §VI-B), the robot having let go (see :func:`transfer_time_s`).
* Dropped: the tool fell after the release (its height went more than a margin
  below its height at the release).
* Released on a bump: the release came while (or shortly after) the tool was
  bumping into something (in the cell: touching an obstacle or being knocked, from the
  simulator's contacts; not the receiver's take, however hard it accelerates the tool).

:func:`episode_transfer_metrics` gives the dict the episode record stores under
``metrics``: ``merl_percent``, ``transfer_time_s``, ``dropped``, ``released_on_bump``.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

Array = NDArray[np.float64]


@dataclass(frozen=True)
class TransferMetricsConfig:
    """Thresholds of the metrics.

    Attributes:
        delta1_n: load that marks the start of the transfer [N] (003: 0.7 N).
        delta2_n: band around the weight that marks the end [N] (003: 0.7 N).
        settle_hold_s: the load must stay in the band this long to count as settled
            [s]. 003 says "first settles" without a duration; 0.1 s keeps a load that
            only passes through the band on its way to a pull from counting. The start
            takes the same hold: the load must stay above ``delta1_n`` this long, so that
            the transient of a hand touching the tool as its fingers close (±0.1-2 N for
            a few tens of ms on a 0.96 N screwdriver, the articulated hand, measured) does
            not start the transfer that the take starts.
        drop_margin_m: a fall of the tool below its height at the release by more than
            this counts as a drop [m].
        bump_window_s: a release within this time after a bump counts as caused by it [s].
    """

    delta1_n: float = 0.7
    delta2_n: float = 0.7
    settle_hold_s: float = 0.1
    drop_margin_m: float = 0.10
    bump_window_s: float = 0.3

    def __post_init__(self) -> None:
        for name, v in asdict(self).items():
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"{name}={v!r} must be a positive finite number")

    @classmethod
    def for_weight(cls, weight_n: float) -> "TransferMetricsConfig":
        """δ1 = δ2 for an object of weight ``weight_n`` [N]: 003 set 0.7 N "a small constant
        sufficiently greater than the observed noise" of its load sensor, for objects of
        ~4-5 N. The cell's load signal is noise-free to ~1 mN, while 0.7 N is 73 % of a
        screwdriver's weight (its transfer would "start" with most of the load taken and
        read ~0 s); the threshold is kept small against the weight instead:
        :data:`DELTA_SHARE_OF_WEIGHT` of it, capped at 003's 0.7 N. Deviation from 003."""
        if not (math.isfinite(weight_n) and weight_n > 0):
            raise ValueError(f"weight_n={weight_n!r} must be a positive weight in N")
        d = min(0.7, DELTA_SHARE_OF_WEIGHT * weight_n)
        return cls(delta1_n=d, delta2_n=d)


#: δ as a share of the weight: 5 %, small against the load (50x the cell's load-signal noise
#: for a 1 N tool). At 17.5 % (003's 0.7 N over its ~4 N objects) the default handover's
#: transfer read 0.18-0.21 s; at 5 % it reads the take's rise (~0.3-0.4 s).
DELTA_SHARE_OF_WEIGHT = 0.05


def _series(name: str, x: ArrayLike, n: int | None = None) -> Array:
    a = np.asarray(x, dtype=float).reshape(-1)
    if n is not None and a.shape[0] != n:
        raise ValueError(f"{name} has {a.shape[0]} samples, expected {n} (one per time stamp)")
    return a


def merl_percent(receiver_load_n: ArrayLike, weight_n: float) -> float:
    """MERL % = (max receiver load − weight)/weight · 100 (NaN samples ignored)."""
    if not (math.isfinite(weight_n) and weight_n > 0):
        raise ValueError(f"weight_n={weight_n!r} must be a positive weight in N")
    f = _series("receiver_load_n", receiver_load_n)
    if f.size == 0 or not np.any(np.isfinite(f)):
        raise ValueError("receiver_load_n has no finite samples")
    return float((np.nanmax(f) - weight_n) / weight_n * 100.0)


def _first_sustained(t: Array, flags: NDArray[np.bool_], hold_s: float) -> int | None:
    """Index of the first sample of the first run of True ``flags`` lasting ``hold_s`` [s]
    (a run that reaches the end of the series counts whatever its length), or None."""
    idx = np.flatnonzero(flags)
    if idx.size == 0:
        return None
    breaks = np.flatnonzero(np.diff(idx) > 1)
    starts = np.r_[idx[0], idx[breaks + 1]]
    ends = np.r_[idx[breaks], idx[-1]]
    for s, e in zip(starts, ends):
        if t[e] - t[s] >= hold_s - 1e-9 or e == t.size - 1:
            return int(s)
    return None


def transfer_time_s(
    t_s: ArrayLike, receiver_load_n: ArrayLike, weight_n: float, config: TransferMetricsConfig = TransferMetricsConfig(),
    release_time_s: float | None = None,
) -> float:
    """Transfer time [s]: load first above ``δ1`` (for ``settle_hold_s``) until it first
    settles within ``δ2`` of the weight, at or after ``release_time_s`` [s] (when the giver
    let go) where given.

    003 measured only the receiver's load, and its giver let go once that load had reached
    the weight plus a slight pull, so the load's first settle at the weight came after the
    release: the transfer's whole duration. In the cell the receiver's load rises through
    the weight and lingers there (its pull grows at ~0.5 weights/s) while the robot still
    grips the tool; read from the load alone, that pass counted as settled and the transfer
    "ended" 0.2-0.4 s before the robot let go (measured). With the release time, a settle
    counts only from the release on: the object is transferred once the giver has let go.

    Returns NaN when the load never rises above ``δ1`` or never settles (a drop, or
    a receiver that never got the whole weight).
    """
    t = _series("t_s", t_s)
    f = _series("receiver_load_n", receiver_load_n, t.size)
    if t.size < 2 or np.any(np.diff(t) <= 0):
        raise ValueError("t_s must hold at least two strictly increasing time stamps")
    i0 = _first_sustained(t, f > config.delta1_n, config.settle_hold_s)
    if i0 is None:
        return float("nan")
    i_from = i0
    if release_time_s is not None and math.isfinite(release_time_s):
        i_from = max(i0, int(np.searchsorted(t, release_time_s)))
    inside = np.flatnonzero(np.abs(f[i_from:] - weight_n) <= config.delta2_n) + i_from
    if inside.size == 0:
        return float("nan")
    # Runs of consecutive samples inside the band; the first one that lasts settle_hold_s.
    breaks = np.flatnonzero(np.diff(inside) > 1)
    starts = np.r_[inside[0], inside[breaks + 1]]
    ends = np.r_[inside[breaks], inside[-1]]
    for s, e in zip(starts, ends):
        if t[e] - t[s] >= config.settle_hold_s:
            return float(t[s] - t[i0])
    return float("nan")


def dropped(tool_height_m: ArrayLike, t_s: ArrayLike, release_time_s: float | None,
            config: TransferMetricsConfig = TransferMetricsConfig()) -> bool:
    """True when the tool fell more than ``drop_margin_m`` below its height at the release."""
    t = _series("t_s", t_s)
    z = _series("tool_height_m", tool_height_m, t.size)
    if release_time_s is None or not math.isfinite(release_time_s):
        return False
    i_rel = int(np.searchsorted(t, release_time_s))
    if i_rel >= t.size:
        return False
    return bool(np.nanmin(z[i_rel:]) < z[i_rel] - config.drop_margin_m)


def released_on_bump(t_s: ArrayLike, bump_flags: ArrayLike, release_time_s: float | None,
                     config: TransferMetricsConfig = TransferMetricsConfig()) -> bool:
    """True when the release came during a bump or within ``bump_window_s`` after one."""
    t = _series("t_s", t_s)
    b = np.asarray(bump_flags, dtype=bool).reshape(-1)
    if b.size != t.size:
        raise ValueError(f"bump_flags has {b.size} samples, expected {t.size}")
    if release_time_s is None or not math.isfinite(release_time_s):
        return False
    window = (t >= release_time_s - config.bump_window_s) & (t <= release_time_s)
    return bool(np.any(b & window))


def episode_transfer_metrics(
    t_s: ArrayLike,
    receiver_load_n: ArrayLike,
    tool_height_m: ArrayLike,
    release_time_s: float | None,
    bump_flags: ArrayLike,
    weight_n: float,
    config: TransferMetricsConfig = TransferMetricsConfig(),
) -> dict[str, float | bool | None]:
    """The ``metrics`` entries of an episode record.

    Args:
        t_s: time stamps (N,) [s], strictly increasing.
        receiver_load_n: the receiver's measured load force (N,) [N], positive up.
        tool_height_m: height of the tool (N,) [m].
        release_time_s: when the robot let go [s], or None (the transfer time then reads the
            load alone).
        bump_flags: (N,) bool, True while the tool touches an obstacle or is knocked.
        weight_n: the tool's weight [N].

    Returns:
        ``merl_percent`` (float), ``transfer_time_s`` (float, or None when the
        transfer never completed), ``dropped`` (bool), ``released_on_bump`` (bool).
    """
    t = _series("t_s", t_s)
    f = _series("receiver_load_n", receiver_load_n, t.size)
    tt = transfer_time_s(t, f, weight_n, config, release_time_s)
    return {
        "merl_percent": merl_percent(f, weight_n),
        "transfer_time_s": None if math.isnan(tt) else tt,
        "dropped": dropped(tool_height_m, t, release_time_s, config),
        "released_on_bump": released_on_bump(t, bump_flags, release_time_s, config),
    }

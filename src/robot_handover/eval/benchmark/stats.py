"""Confidence intervals for the benchmark report: Wilson for rates, bootstrap for metrics.

Small samples are flagged rather than given an interval that collapses (a Wald
interval at 0/n or n/n) or a NaN: :func:`wilson` is defined for every k and n >= 1,
and :func:`bootstrap_median` returns None below :data:`MIN_BOOTSTRAP_N`.
"""

from __future__ import annotations


import math

import numpy as np

from robot_handover.errors import ConfigError

#: Below this many episodes a rate is marked "small sample" in the report: the 95 %
#: Wilson interval at n = 20 is still about +-0.2 wide at p = 0.5.
SMALL_N = 20
#: The fewest values a bootstrap interval is computed from (fewer: the resamples take
#: only a handful of distinct medians and the interval means little).
MIN_BOOTSTRAP_N = 5


def wilson(k: int, n: int, z: float = 1.959964) -> tuple[float, float]:
    """Wilson score interval (lo, hi) of a binomial proportion k/n (95 % by default).

    Raises:
        ValueError: n < 1 or k outside [0, n].
    """
    if n < 1 or not 0 <= k <= n:
        raise ConfigError(f"need 0 <= k <= n and n >= 1, got k={k}, n={n}")
    p = k / n
    denom = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    return max(0.0, centre - half), min(1.0, centre + half)


def newcombe_diff(k1: int, n1: int, k2: int, n2: int, z: float = 1.959964) -> tuple[float, float, float]:
    """Difference p1 - p2 of two independent proportions with Newcombe's hybrid score
    interval (method 10 of Newcombe 1998): (difference, lo, hi)."""
    p1, p2 = k1 / n1, k2 / n2
    l1, u1 = wilson(k1, n1, z)
    l2, u2 = wilson(k2, n2, z)
    d = p1 - p2
    lo = d - math.sqrt((p1 - l1) ** 2 + (u2 - p2) ** 2)
    hi = d + math.sqrt((u1 - p1) ** 2 + (p2 - l2) ** 2)
    return d, lo, hi


def bootstrap_median(values, n_boot: int = 2000, seed: int = 0, level: float = 0.95) -> tuple[float, float, float] | None:
    """Median of ``values`` with a percentile bootstrap interval: (median, lo, hi), or
    None when fewer than :data:`MIN_BOOTSTRAP_N` finite values (seeded: same input, same
    interval)."""
    v = np.asarray([x for x in values if x is not None and np.isfinite(x)], float)
    if v.size < MIN_BOOTSTRAP_N:
        return None
    rng = np.random.default_rng(seed)
    meds = np.median(v[rng.integers(0, v.size, size=(n_boot, v.size))], axis=1)
    a = (1.0 - level) / 2.0
    return float(np.median(v)), float(np.quantile(meds, a)), float(np.quantile(meds, 1.0 - a))

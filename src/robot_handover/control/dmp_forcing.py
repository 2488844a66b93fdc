"""The learned forcing term ``f_nl(s)`` of the DMP (paper 002 §5.1); notation in
:mod:`robot_handover.control.dmp`.

The paper learns ``f_nl`` with scikit-learn's K-nearest-neighbours regressor from an
analytically generated minimum-jerk trajectory so that the uncoupled motion converges in
about 1.3 s. We do the same:

1. the reference is the minimum-jerk profile ``x(t) = x0 + (g - x0) (10 r^3 - 15 r^4 + 6 r^5)``,
   ``r = t / T``, ``T = 1.3 s``, on a unit amplitude (``x0 = 0``, ``g = 1``; eq 2 scales it),
   sampled every millisecond and held at the goal after ``T`` until the phase is 1e-3;
2. inverting eq (1) at ``tau = tau0`` gives the forcing the reference needs,
   ``f = tau0^2 xdd - alpha_x (beta_x (g - x) - tau0 xd)``, and eq (2) gives the target
   ``f_nl = f / (s (g - x0))`` at the phase ``s(t) = exp(-alpha_s t / tau0)``;
3. ``KNeighborsRegressor`` (distance-weighted) is fitted on ``(s, f_nl)``. Outside the data
   (``s`` below the tail) it returns the nearest sample, i.e. zero forcing: the
   predictable extrapolation the paper chose KNN for.

No regression runs at control rate: :func:`learn_min_jerk_forcing` evaluates the fitted
regressor once on a fine uniform grid of the phase and the DMP step interpolates that
table linearly (:class:`TabulatedForcing`), a few float operations per step.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from sklearn.neighbors import KNeighborsRegressor

from robot_handover.control.dmp import MOTION_DURATION_S, DMPParams, _in_range

Array = NDArray[np.float64]


@dataclass(frozen=True)
class MinJerkForcingConfig:
    """How the forcing term is learned and tabulated.

    Attributes:
        duration_s: duration ``T`` of the reference minimum-jerk motion [s] (002 §5.1: ~1.3 s).
        sample_dt_s: sampling period of the reference [s].
        tail_phase: the reference is held at the goal until the phase falls to this [-],
            so that the regressor learns ``f_nl = 0`` at the end of the motion.
        n_neighbors: K of the regressor (the paper does not give it).
        weights: scikit-learn weighting, "distance" for a smooth interpolation.
        grid_points: size of the uniform phase table on [0, 1] used at control rate.
    """

    duration_s: float = MOTION_DURATION_S
    sample_dt_s: float = 0.001
    tail_phase: float = 1e-3
    n_neighbors: int = 4
    weights: str = "distance"
    grid_points: int = 8001

    def __post_init__(self) -> None:
        _in_range("duration_s", self.duration_s, 0.1, 20.0)
        _in_range("sample_dt_s", self.sample_dt_s, 1e-5, 0.01)
        _in_range("tail_phase", self.tail_phase, 0.0, 0.5, lo_open=True)
        _in_range("n_neighbors", self.n_neighbors, 1, 50)
        _in_range("grid_points", self.grid_points, 101, 10**6)
        if self.weights not in ("distance", "uniform"):
            raise ValueError(f"weights = {self.weights!r}, expected 'distance' or 'uniform'")


class TabulatedForcing:
    """``f_nl(s)`` by linear interpolation in a uniform table over ``s`` in [0, 1].

    Calling it costs a handful of float operations and no allocation.
    """

    __slots__ = ("_v", "_n")

    def __init__(self, values: Array) -> None:
        v = np.asarray(values, dtype=float)
        if v.ndim != 1 or v.size < 2 or not np.all(np.isfinite(v)):
            raise ValueError(f"forcing table must be a finite 1-D array of >= 2 values, got shape {v.shape}")
        self._v = [float(a) for a in v]  # a list: scalar indexing is cheaper than on an ndarray
        self._n = v.size - 1

    @property
    def values(self) -> Array:
        """The table (n + 1,) on ``s = linspace(0, 1, n + 1)`` (allocates)."""
        return np.array(self._v)

    def __call__(self, s: float) -> float:
        if s <= 0.0:
            return self._v[0]
        u = s * self._n
        i = int(u)
        if i >= self._n:
            return self._v[self._n]
        a = self._v[i]
        return a + (u - i) * (self._v[i + 1] - a)


@dataclass(frozen=True)
class LearnedForcing:
    """The outcome of :func:`learn_min_jerk_forcing`.

    Attributes:
        table: the control-rate ``f_nl(s)``.
        regressor: the fitted scikit-learn model (input ``s`` (N, 1), output ``f_nl`` (N,)).
        s_samples, f_nl_samples: the training data (N,).
        config, params: what it was learned with.
    """

    table: TabulatedForcing
    regressor: KNeighborsRegressor
    s_samples: Array
    f_nl_samples: Array
    config: MinJerkForcingConfig
    params: DMPParams

    def progress_of_phase(self, s: float) -> float:
        """Where the reference motion is, in [0, 1], when the phase is ``s``:
        ``min_jerk(t(s) / T)`` with ``t(s) = -tau0 ln(s) / alpha_s``. Used to move the
        orientation on the same phase as the position."""
        if s >= 1.0:
            return 0.0
        if s <= 0.0:
            return 1.0
        r = -self.params.tau0 * math.log(s) / (self.params.alpha_s * self.config.duration_s)
        if r >= 1.0:
            return 1.0
        return r * r * r * (10.0 + r * (-15.0 + 6.0 * r))


def min_jerk_reference(T: float, t: Array) -> tuple[Array, Array, Array]:
    """Unit minimum-jerk position, velocity [1/s] and acceleration [1/s^2] at times ``t`` (N,) [s],
    held at 1 after ``T``."""
    r = np.clip(np.asarray(t, dtype=float) / T, 0.0, 1.0)
    x = 10 * r**3 - 15 * r**4 + 6 * r**5
    xd = (30 * r**2 - 60 * r**3 + 30 * r**4) / T
    xdd = (60 * r - 180 * r**2 + 120 * r**3) / T**2
    return x, xd, xdd


def learn_min_jerk_forcing(
    params: DMPParams = DMPParams(), config: MinJerkForcingConfig = MinJerkForcingConfig()
) -> LearnedForcing:
    """Fit ``f_nl`` to the minimum-jerk reference (module docstring) and tabulate it."""
    tau0, ax, bx = params.tau0, params.alpha_x, params.beta
    t_end = -tau0 * math.log(config.tail_phase) / params.alpha_s
    t = np.arange(0.0, t_end + 0.5 * config.sample_dt_s, config.sample_dt_s)
    x, xd, xdd = min_jerk_reference(config.duration_s, t)
    s = np.exp(-params.alpha_s * t / tau0)
    f = tau0**2 * xdd - ax * (bx * (1.0 - x) - tau0 * xd)
    f_nl = f / s  # (g - x0) = 1
    reg = KNeighborsRegressor(n_neighbors=config.n_neighbors, weights=config.weights)
    reg.fit(s.reshape(-1, 1), f_nl)
    grid = np.linspace(0.0, 1.0, config.grid_points)
    table = TabulatedForcing(reg.predict(grid.reshape(-1, 1)))
    return LearnedForcing(table, reg, s, f_nl, config, params)

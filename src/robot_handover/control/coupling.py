"""Coupling terms of the DMP on the receiver's hand: paper 002 §3.1-3.2, eqs (5)-(11),
Table 1 and the base values of §5.1. Notation in :mod:`robot_handover.control.dmp`, plus:

* ``d = ||g - x_hand||`` the distance of the receiver's hand to the handover position [m]
  (eq 6), ``d0`` its value at the start of the interaction;
* ``d_f``, ``dd_f`` the low-pass-filtered distance [m] and its rate [m/s] (eq 7, the paper's
  ``d~`` and ``d~dot``), filter gain ``alpha_d``;
* ``sigma_d(d_f / d0)`` and ``sigma_dd(dd_f)`` the sigmoids of eq (10),
  ``sigma(y) = 1 / (1 + exp(-a (y + delta)))``;
* ``C_t = k_t sigma_d sigma_dd`` (eq 8) and ``C_s = -alpha_x tau xd k_s sigma_d sigma_dd``
  (eq 9); we carry the scalar ``c_s = k_s sigma_d sigma_dd`` and the DMP applies ``C_s``.

Both terms are products of non-negative gains and sigmoids in (0, 1): ``C_t >= 0`` only
lengthens ``tau`` and ``c_s >= 0`` only adds damping, so the coupling can slow and damp the
motion but never speed it up (002 §3.1.1). The ranges enforced below keep it that way
(``k_s, k_t >= 0``).

Settings (002 Table 1; ``a_d = 13.0``, ``delta_d = -0.35`` in all of them, §3.1.1):

====  ========  ==========  =====  =====
name  a_dd      delta_dd    k_s    k_t
====  ========  ==========  =====  =====
NR    --        --          0      0      (no coupling)
R1    6.7       0.23        5.0    4.4    ("slower reacting")
R2    7.8       0.08        7.9    5.4    ("faster reacting")
====  ========  ==========  =====  =====

Base values (002 §5.1): ``tau0 = 1.0, alpha_x = 20.0, beta_x = alpha_x / 4, alpha_d = 20.0,
k_ext = 0.7``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from robot_handover.control.dmp import DMPParams, _in_range

#: Sigmoid of the normalised distance, fixed in all the paper's experiments (002 §3.1.1).
A_D = 13.0
DELTA_D = -0.35


@dataclass(frozen=True)
class Sigmoid:
    """Eq (10): ``sigma(y) = 1 / (1 + exp(-a (y + delta)))``.

    Attributes:
        a: steepness [1/unit of y], range (0, 100].
        delta: x-axis offset [unit of y], range [-5, 5].
    """

    a: float
    delta: float

    def __post_init__(self) -> None:
        _in_range("sigmoid steepness a", self.a, 0.0, 100.0, lo_open=True)
        _in_range("sigmoid offset delta", self.delta, -5.0, 5.0)

    def __call__(self, y: float) -> float:
        z = -self.a * (y + self.delta)
        if z > 700.0:  # exp overflow: the sigmoid is 0 to double precision
            return 0.0
        return 1.0 / (1.0 + math.exp(z))


@dataclass(frozen=True)
class CouplingParams:
    """Gains of the coupling terms (eqs 7-10).

    Attributes:
        name: the setting's label ("NR", "R1", "R2" or a custom one).
        k_s: spatial coupling gain [-], range [0, 50]; 0 disables C_s.
        k_t: temporal coupling gain [-], range [0, 50]; 0 disables C_t.
        sigma_dd: sigmoid of the filtered approach rate ``dd_f`` [m/s] (Table 1's a, delta).
        sigma_d: sigmoid of the normalised filtered distance ``d_f / d0`` [-]
            (paper: a_d = 13.0, delta_d = -0.35).
        alpha_d: gain of the low-pass filter of eq (7) [1/s], range (0, 200]
            (paper: 20.0; 200 keeps the 2 ms explicit step well inside stability).
    """

    name: str
    k_s: float
    k_t: float
    sigma_dd: Sigmoid
    sigma_d: Sigmoid = field(default_factory=lambda: Sigmoid(A_D, DELTA_D))
    alpha_d: float = 20.0

    def __post_init__(self) -> None:
        _in_range("k_s", self.k_s, 0.0, 50.0)
        _in_range("k_t", self.k_t, 0.0, 50.0)
        _in_range("alpha_d", self.alpha_d, 0.0, 200.0, lo_open=True)

    @property
    def active(self) -> bool:
        """False for the non-reactive setting (both gains zero)."""
        return self.k_s > 0.0 or self.k_t > 0.0


@dataclass(frozen=True)
class ReactiveConfig:
    """Everything that defines one controller setting.

    Attributes:
        dmp: the DMP's base values (002 §5.1).
        coupling: the coupling gains (Table 1).
        k_ext: virtual-compliance gain of eq (11) [units of f per N], range [0, 10]
            (paper: 0.7).
    """

    dmp: DMPParams = field(default_factory=DMPParams)
    coupling: CouplingParams = field(default_factory=lambda: SETTINGS["R2"])
    k_ext: float = 0.7

    def __post_init__(self) -> None:
        _in_range("k_ext", self.k_ext, 0.0, 10.0)


#: The three settings of 002 Table 1 (NR: no coupling term).
SETTINGS: dict[str, CouplingParams] = {
    # NR has no coupling; its sigmoid is never evaluated into a term (k_s = k_t = 0).
    "NR": CouplingParams("NR", k_s=0.0, k_t=0.0, sigma_dd=Sigmoid(6.7, 0.23)),
    "R1": CouplingParams("R1", k_s=5.0, k_t=4.4, sigma_dd=Sigmoid(6.7, 0.23)),
    "R2": CouplingParams("R2", k_s=7.9, k_t=5.4, sigma_dd=Sigmoid(7.8, 0.08)),
}


def paper_setting(name: str, k_ext: float = 0.7) -> ReactiveConfig:
    """The paper's setting ``name`` in {"NR", "R1", "R2"} (case-insensitive) with the base values."""
    key = name.upper()
    if key not in SETTINGS:
        raise ValueError(f"unknown controller setting {name!r}, expected one of {sorted(SETTINGS)}")
    return ReactiveConfig(DMPParams(), SETTINGS[key], k_ext)


class DistanceFilter:
    """Eq (7): ``dd_f' = alpha_d (alpha_d / 4 (d - d_f) - dd_f)``, a critically damped
    second-order low-pass filter of the measured distance ``d`` [m] (semi-implicit Euler)."""

    __slots__ = ("alpha_d", "d_f", "dd_f")

    def __init__(self, alpha_d: float) -> None:
        self.alpha_d = float(alpha_d)
        self.d_f = 0.0
        self.dd_f = 0.0

    def reset(self, d0: float) -> None:
        """Start at rest at the distance ``d0`` [m]."""
        self.d_f = float(d0)
        self.dd_f = 0.0

    def step(self, dt: float, d: float) -> None:
        """Advance by ``dt`` [s] with the measurement ``d`` [m]."""
        a = self.alpha_d
        self.dd_f += dt * a * (0.25 * a * (d - self.d_f) - self.dd_f)
        self.d_f += dt * self.dd_f


class HandDistanceCoupling:
    """The temporal and spatial coupling terms of eqs (8), (9) as one object.

    Call :meth:`reset` with ``d0`` at the start of the interaction and :meth:`update`
    once per control period with the measured distance; then read :attr:`C_t`
    (eq 8) and :attr:`c_s` (the gain of eq 9: ``C_s = -alpha_x tau xd c_s``).
    """

    __slots__ = ("params", "filter", "d0", "C_t", "c_s", "sig_d", "sig_dd")

    def __init__(self, params: CouplingParams) -> None:
        self.params = params
        self.filter = DistanceFilter(params.alpha_d)
        self.d0 = 1.0
        self.C_t = 0.0
        self.c_s = 0.0
        self.sig_d = 0.0
        self.sig_dd = 0.0

    def reset(self, d0: float) -> None:
        """Start of the interaction: the hand at ``d0`` [m] from the handover position (> 0)."""
        _in_range("d0", d0, 0.0, 100.0, lo_open=True)
        self.d0 = float(d0)
        self.filter.reset(d0)
        self.C_t = self.c_s = 0.0
        self._evaluate()

    def update(self, dt: float, d: float) -> None:
        """Filter the new distance ``d`` [m] over ``dt`` [s] and re-evaluate the terms."""
        self.filter.step(dt, d)
        self._evaluate()

    def _evaluate(self) -> None:
        p = self.params
        if not p.active:
            self.sig_d = self.sig_dd = 0.0
            self.C_t = self.c_s = 0.0
            return
        self.sig_d = p.sigma_d(self.filter.d_f / self.d0)
        self.sig_dd = p.sigma_dd(self.filter.dd_f)
        m = self.sig_d * self.sig_dd
        self.C_t = p.k_t * m
        self.c_s = p.k_s * m

    def tau(self, tau0: float) -> float:
        """Eq (5): ``tau = tau0 (1 + C_t)`` [s]."""
        return tau0 * (1.0 + self.C_t)


class VirtualCompliance:
    """Eq (11): the compliance part ``k_ext f_ext`` of the forcing term, per DOF."""

    __slots__ = ("k_ext",)

    def __init__(self, k_ext: float) -> None:
        self.k_ext = _in_range("k_ext", k_ext, 0.0, 10.0)

    def term(self, f_ext: float) -> float:
        """``k_ext f_ext`` for one DOF, ``f_ext`` [N]."""
        return self.k_ext * f_ext

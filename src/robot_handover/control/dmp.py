"""Dynamic Movement Primitive for Cartesian position: paper 002 §3, eqs (1)-(6), (11).

Notation (used in every docstring of the DMP modules, stated once here):

* ``x`` position of one degree of freedom [m], ``xd`` its velocity [m/s];
  ``x0`` its value at the start, ``g`` the goal (the handover position) [m].
* ``s`` the phase, 1 at the start, decreasing monotonically toward 0 [-].
* ``tau`` the time constant [s]: ``tau = tau0 (1 + C_t)`` (eq 5); ``tau0`` its base value.
* ``alpha_x``, ``beta_x`` the spring-damper gains of the transformation system
  (critically damped: ``beta_x = alpha_x / 4``), ``alpha_s`` the gain of the canonical system.
* ``f(s) = f_nl(s) s (g - x0) + k_ext f_ext`` the forcing term (eqs 2 and 11), ``f_nl``
  the learned non-linear function of the phase (:mod:`robot_handover.control.dmp_forcing`),
  ``f_ext`` the sensed external force [N], ``k_ext`` the compliance gain.
* ``C_s``, ``C_t`` the spatial and temporal coupling terms (eqs 4, 5, 8, 9;
  :mod:`robot_handover.control.coupling`).

Canonical system (eq 3)::

    tau sd = -alpha_s s

Transformation system with coupling, one per DOF, all sharing ``s`` (eqs 1, 4)::

    tau^2 xdd = alpha_x (beta_x (g - x) - tau xd) + f(s) + C_s

The spatial coupling of eq (9) is a velocity damping, ``C_s = -alpha_x tau xd c_s`` with the
scalar gain ``c_s = k_s sigma_d sigma_dd >= 0``; the step below therefore takes ``c_s`` and
treats the whole damping ``alpha_x tau (1 + c_s) xd`` implicitly (semi-implicit Euler: the
velocity update is implicit in the damping, the position update uses the new velocity).
This keeps the step stable for any ``c_s >= 0`` and ``tau >= tau0``, which matters because
R2's ``k_s = 7.9`` multiplies the damping by up to 8.9.

The step is written for control rate (500 Hz): three DOFs as plain Python floats, no
numpy temporaries, no per-step regression (``f_nl`` is a table, see
:class:`~robot_handover.control.dmp_forcing.TabulatedForcing`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

Array = NDArray[np.float64]

#: Duration of the uncoupled motion the forcing term is learned for [s] (002 §5.1: "~1.3 s").
MOTION_DURATION_S = 1.3
#: Phase value reached at the end of the uncoupled motion [-]. The paper does not give
#: ``alpha_s``; we pick it so that the phase has decayed to 1 % when the reference
#: minimum-jerk motion ends, which leaves the whole motion to the learned forcing term.
PHASE_AT_END = 0.01


def _in_range(name: str, value: float, lo: float, hi: float, lo_open: bool = False) -> float:
    """Return ``value`` as float or raise naming the value and the valid range."""
    v = float(value)
    ok = (lo < v if lo_open else lo <= v) and v <= hi and math.isfinite(v)
    if not ok:
        left = "(" if lo_open else "["
        raise ValueError(f"{name} = {value!r} is outside its valid range {left}{lo}, {hi}]")
    return v


@dataclass(frozen=True)
class DMPParams:
    """Base values of the DMP (002 §5.1).

    Attributes:
        tau0: base time constant [s] (paper: 1.0). Range (0.05, 10].
        alpha_x: spring-damper gain of the transformation system [-] (paper: 20.0).
            Range (0, 100]: above 100 the explicit spring part of the 2 ms step loses accuracy.
        beta_x: spring gain [-]; None means ``alpha_x / 4`` (critically damped, as in the
            paper). Range (0, alpha_x].
        alpha_s: canonical-system gain [-]. The paper does not state it; the default makes
            ``s`` fall to :data:`PHASE_AT_END` at ``t = MOTION_DURATION_S`` for ``tau = tau0``,
            i.e. ``alpha_s = ln(1 / 0.01) tau0 / 1.3 = 3.54``. Range (0, 50].
    """

    tau0: float = 1.0
    alpha_x: float = 20.0
    beta_x: float | None = None
    alpha_s: float = field(default=math.log(1.0 / PHASE_AT_END) * 1.0 / MOTION_DURATION_S)

    def __post_init__(self) -> None:
        _in_range("tau0", self.tau0, 0.05, 10.0, lo_open=True)
        _in_range("alpha_x", self.alpha_x, 0.0, 100.0, lo_open=True)
        if self.beta_x is not None:
            _in_range("beta_x", self.beta_x, 0.0, self.alpha_x, lo_open=True)
        _in_range("alpha_s", self.alpha_s, 0.0, 50.0, lo_open=True)

    @property
    def beta(self) -> float:
        """The spring gain in effect, ``beta_x`` or ``alpha_x / 4``."""
        return self.alpha_x / 4.0 if self.beta_x is None else float(self.beta_x)


class PhaseFunction(Protocol):
    """``f_nl(s)``: the learned non-linear part of the forcing term, a scalar of the phase."""

    def __call__(self, s: float) -> float: ...


class CanonicalSystem:
    """Eq (3): ``tau sd = -alpha_s s``, integrated exactly over a step of constant ``tau``."""

    __slots__ = ("alpha_s", "s")

    def __init__(self, alpha_s: float) -> None:
        self.alpha_s = float(alpha_s)
        self.s = 1.0

    def reset(self) -> None:
        """Phase back to 1."""
        self.s = 1.0

    def step(self, dt: float, tau: float) -> float:
        """Advance the phase by ``dt`` [s] with time constant ``tau`` [s]; returns the new ``s``."""
        self.s *= math.exp(-self.alpha_s * dt / tau)
        return self.s


class TransformationSystem:
    """Eqs (1), (4), (11) for one DOF: the state ``x`` [m], ``xd`` [m/s] and its ``x0``, ``g``."""

    __slots__ = ("alpha_x", "alpha_beta", "x", "xd", "x0", "g")

    def __init__(self, alpha_x: float, beta_x: float) -> None:
        self.alpha_x = float(alpha_x)
        self.alpha_beta = float(alpha_x) * float(beta_x)
        self.x = 0.0
        self.xd = 0.0
        self.x0 = 0.0
        self.g = 0.0

    def reset(self, x0: float, g: float, xd0: float = 0.0) -> None:
        """Start at ``x0`` [m] with velocity ``xd0`` [m/s] toward the goal ``g`` [m]."""
        self.x = self.x0 = float(x0)
        self.xd = float(xd0)
        self.g = float(g)

    def step(self, dt: float, tau: float, fs_nl: float, c_s: float, f_ext_term: float) -> None:
        """Advance by ``dt`` [s].

        Args:
            dt: step [s]; tau: time constant [s] (eq 5).
            fs_nl: ``f_nl(s) s`` at the current phase; the forcing term is
                ``fs_nl (g - x0) + f_ext_term`` (eqs 2, 11).
            c_s: spatial-coupling gain ``>= 0``; ``C_s = -alpha_x tau xd c_s`` (eq 9).
            f_ext_term: ``k_ext f_ext`` for this DOF.
        """
        x = self.x
        drive = self.alpha_beta * (self.g - x) + fs_nl * (self.g - self.x0) + f_ext_term
        # tau^2 xdd = drive - alpha_x tau (1 + c_s) xd, damping taken implicitly.
        xd = (self.xd + dt * drive / (tau * tau)) / (1.0 + dt * self.alpha_x * (1.0 + c_s) / tau)
        self.xd = xd
        self.x = x + dt * xd


class CartesianDMP:
    """Three position DOFs (x, y, z in the world frame) sharing one canonical system.

    Use :meth:`reset`, then :meth:`step` once per control period; read the state with
    :meth:`position`/:meth:`velocity` (these allocate) or :meth:`state_into` (does not).
    """

    def __init__(self, f_nl: PhaseFunction, params: DMPParams = DMPParams()) -> None:
        self.params = params
        self.f_nl = f_nl
        self.canonical = CanonicalSystem(params.alpha_s)
        self.dofs = (
            TransformationSystem(params.alpha_x, params.beta),
            TransformationSystem(params.alpha_x, params.beta),
            TransformationSystem(params.alpha_x, params.beta),
        )

    @property
    def s(self) -> float:
        """Current phase [-]."""
        return self.canonical.s

    def reset(self, x0: ArrayLike, g: ArrayLike, xd0: ArrayLike | None = None) -> None:
        """Start at ``x0`` (3,) [m] with velocity ``xd0`` (3,) [m/s] (default rest) toward ``g`` (3,) [m]."""
        x0 = _vec3("x0", x0)
        g = _vec3("g", g)
        v = np.zeros(3) if xd0 is None else _vec3("xd0", xd0)
        self.canonical.reset()
        for i, d in enumerate(self.dofs):
            d.reset(x0[i], g[i], v[i])

    def set_goal(self, g: ArrayLike) -> None:
        """Online goal update: the new goal (3,) [m] acts from the next step (``x0`` is kept)."""
        g = _vec3("g", g)
        for i, d in enumerate(self.dofs):
            d.g = float(g[i])

    def step(self, dt: float, tau: float, c_s: float = 0.0, fx: float = 0.0, fy: float = 0.0, fz: float = 0.0) -> None:
        """One step of ``dt`` [s] at time constant ``tau`` [s] with spatial-coupling gain ``c_s``
        and the compliance terms ``k_ext f_ext`` = (fx, fy, fz) (eq 11). Allocation-free."""
        can = self.canonical
        s = can.s
        fs = self.f_nl(s) * s
        a, b, c = self.dofs
        a.step(dt, tau, fs, c_s, fx)
        b.step(dt, tau, fs, c_s, fy)
        c.step(dt, tau, fs, c_s, fz)
        can.step(dt, tau)

    def position(self) -> Array:
        """Current position (3,) [m] (allocates)."""
        return np.array([d.x for d in self.dofs])

    def velocity(self) -> Array:
        """Current velocity (3,) [m/s] (allocates)."""
        return np.array([d.xd for d in self.dofs])

    def goal(self) -> Array:
        """Current goal (3,) [m] (allocates)."""
        return np.array([d.g for d in self.dofs])

    def state_into(self, x_out: Array, xd_out: Array) -> None:
        """Write position and velocity into preallocated (3,) arrays."""
        a, b, c = self.dofs
        x_out[0], x_out[1], x_out[2] = a.x, b.x, c.x
        xd_out[0], xd_out[1], xd_out[2] = a.xd, b.xd, c.xd


def _vec3(name: str, v: ArrayLike) -> Array:
    a = np.asarray(v, dtype=float)
    if a.shape != (3,) or not np.all(np.isfinite(a)):
        raise ValueError(f"{name} must be a finite (3,) vector [m], got {np.asarray(v).tolist()!r}")
    return a

"""The parameters of 003's release controller (:class:`GripForceReleaseConfig`) and the
least grip that holds a tool (:func:`min_grip_force_n`); the controller itself is
:class:`robot_handover.control.release.GripForceRelease`."""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any

from robot_handover.control.load_estimation import G

__all__ = ["GripForceReleaseConfig", "min_grip_force_n"]


def min_grip_force_n(mass_kg: float, friction_mu: float, safety_factor: float, n_contacts: int = 2) -> float:
    """Smallest normal force per pad that holds the weight, times a safety factor [N].

    Two-finger grasp with the object hanging between the pads: friction on both pads
    carries the weight, ``2 μ f_G ≥ m g``, so ``f_G = m g SF / (2 μ)``.
    """
    if not (math.isfinite(mass_kg) and mass_kg > 0):
        raise ValueError(f"mass_kg={mass_kg!r} must be a positive mass in kg")
    if not (math.isfinite(friction_mu) and friction_mu > 0):
        raise ValueError(f"friction_mu={friction_mu!r} must be > 0")
    if not (math.isfinite(safety_factor) and safety_factor >= 1.0):
        raise ValueError(f"safety_factor={safety_factor!r} must be >= 1")
    if n_contacts < 1:
        raise ValueError(f"n_contacts={n_contacts!r} must be >= 1")
    return mass_kg * G * safety_factor / (n_contacts * friction_mu)


@dataclass(frozen=True)
class GripForceReleaseConfig:
    """Parameters of the grip-force release controller (003 §III, §VI-A).

    The defaults are the experiment's values (§VI-A); :meth:`human` gives the values
    measured in human-to-human handovers (§III-A).

    Attributes:
        f_zlg_n: zero-load grip force ``f_ZLG`` [N], held while the load is between 0 and
            ε. Experiment 2 N; humans 2.3 ± 1.7 N.
        epsilon_n: release threshold ``ε`` [N], negative: the slight pull that triggers
            the release. Experiment −0.4 N. Ignored when ``epsilon_fraction_of_weight``
            is set.
        epsilon_fraction_of_weight: ``|ε|`` as a fraction of the object's weight (humans:
            0.0236, §III-A), or None to use ``epsilon_n``.
        friction_mu: friction coefficient between pads and object assumed for ``f_G0``
            (rubber pads on plastic or steel; 003 added rubber pads for friction).
        safety_factor: margin on the minimum grip against slip for ``f_G0``. 003's
            HRP4R used 10 N for a 4 N bottle (``SF/μ = 5``); 2 with μ = 0.8 is a common
            industrial margin.
        f_g0_n: ``f_G0`` [N] directly, or None to derive it from mass, μ and SF.
        f_max_n: largest grip the controller commands [N] (when the measured load
            exceeds ``f_L0``, e.g. from inertia, the line of eq 1 is extended up to it).
        accel_guard: hold the grip while the hand accelerates hard (Fig. 4).
        accel_threshold_mps2: acceleration threshold ``a`` [m/s^2]. 003 does not give a
            value; 3 m/s^2 lies above a 1.3 s minimum-jerk transport (peak about
            1.5 m/s^2) and well below a bump.
        accel_hold_s: the guard stays on this long after the last sample above the
            threshold [s]. Not in 003's flow chart: the low-pass filtered load lags the
            acceleration and rings after an impact, so without a hold-off the release
            could fire on the filtered bump just after the acceleration subsides.
        epsilon_floor_n: with ``epsilon_fraction_of_weight``, the smallest ``|ε|`` [N].
        pull_any_direction: once the receiver has carried ``carried_share`` of the weight
            for ``carried_for_s`` [s] (with the hand at the handle), a pull in any direction of more than
            ``pull_any_n`` or ``pull_any_share_of_weight`` of the weight, whichever is larger,
            lets go too (wrist sensing only; not in 003, see :meth:`GripForceRelease._pulled`).
        load_rate_guard: after a load change faster than a take, hold the grip for
            ``accel_hold_s`` and let go within it only on a pull that lasts
            ``pull_confirm_s`` (not in 003; see the module docstring).
        load_rate_weights_per_s: the load rate threshold in the object's weights per
            second [1/s]: 20 would take the whole weight in 50 ms, 4x the cell's fastest
            take (a minimum-jerk rise over 0.4 s peaks at 4.7 weights/s).
        load_rate_floor_n_s: the smallest load rate threshold [N/s] (light objects): the
            fingers of the cell's physical hand closing on a 1 N screwdriver move its load
            at ~30 N/s (measured), a 30 Hz-filtered wrist signal with 0.03 N of noise at
            ~6 N/s rms; a 20 N knock at ~800 N/s.
        load_rate_window_s: the rate is the load's change over this time [s]: a single
            control tick's contact flicker moves the wrist reading by ~0.3 N (150 N/s over
            2 ms in a hammer's take, 31-48 N/s over 20 ms), a knock's rate lasts for its rise.
        pull_confirm_s: after a fast load change, how long the load must stay below ``ε``
            before the release [s]: longer than a knock's pull-like part (a 50 ms
            half-sine knock of 20 N lifts a 5 N tool's load below ``ε`` for ~40 ms).
        fast_fall_s: a fall of the load from half the weight to below ``ε`` within this
            time is a fast change [s]: the cell's fastest take (a minimum-jerk rise over
            0.4 s) takes 0.2 s for the second half of the weight, a knock ~10 ms.
        empty_gripper: let go once the tool has left the gripper (not in 003, see
            :meth:`GripForceRelease._gripper_empty`): the pads have closed
            ``empty_closing_m`` [m] past the width at which they held the tool at the start
            of the transfer, and the load is under ``empty_load_share`` of the weight.
    """

    f_zlg_n: float = 2.0
    epsilon_n: float = -0.4
    epsilon_fraction_of_weight: float | None = None
    friction_mu: float = 0.8
    safety_factor: float = 2.0
    f_g0_n: float | None = None
    f_max_n: float = 60.0
    accel_guard: bool = True
    accel_threshold_mps2: float = 3.0
    accel_hold_s: float = 0.25
    epsilon_floor_n: float = 0.1
    pull_any_direction: bool = True
    carried_share: float = 0.9
    carried_for_s: float = 0.1
    pull_any_n: float = 1.0
    pull_any_share_of_weight: float = 0.25
    load_rate_guard: bool = True
    load_rate_weights_per_s: float = 20.0
    load_rate_floor_n_s: float = 100.0
    load_rate_window_s: float = 0.02
    pull_confirm_s: float = 0.08
    fast_fall_s: float = 0.1
    empty_gripper: bool = True
    empty_closing_m: float = 0.004
    empty_load_share: float = 0.1

    def __post_init__(self) -> None:
        if not (math.isfinite(self.f_zlg_n) and self.f_zlg_n > 0):
            raise ValueError(f"f_zlg_n={self.f_zlg_n!r} must be a positive force in N (003: 2 N, humans 2.3 N)")
        if self.epsilon_fraction_of_weight is None:
            if not (math.isfinite(self.epsilon_n) and self.epsilon_n < 0):
                raise ValueError(
                    f"epsilon_n={self.epsilon_n!r} must be < 0 N (a pull; 003 uses -0.4 N): "
                    "epsilon >= 0 would release while the robot still carries load"
                )
        elif not (math.isfinite(self.epsilon_fraction_of_weight) and 0 < self.epsilon_fraction_of_weight < 1):
            raise ValueError(
                f"epsilon_fraction_of_weight={self.epsilon_fraction_of_weight!r} must lie in (0, 1) "
                "(|epsilon| as a fraction of the weight; humans 0.0236)"
            )
        if not (math.isfinite(self.friction_mu) and self.friction_mu > 0):
            raise ValueError(f"friction_mu={self.friction_mu!r} must be > 0")
        if not (math.isfinite(self.safety_factor) and self.safety_factor >= 1):
            raise ValueError(f"safety_factor={self.safety_factor!r} must be >= 1")
        if self.f_g0_n is not None and not (math.isfinite(self.f_g0_n) and self.f_g0_n >= self.f_zlg_n):
            raise ValueError(f"f_g0_n={self.f_g0_n!r} must be >= f_zlg_n={self.f_zlg_n!r} N")
        if not (math.isfinite(self.f_max_n) and self.f_max_n > self.f_zlg_n):
            raise ValueError(f"f_max_n={self.f_max_n!r} must exceed f_zlg_n={self.f_zlg_n!r} N")
        if not (math.isfinite(self.accel_threshold_mps2) and self.accel_threshold_mps2 > 0):
            raise ValueError(f"accel_threshold_mps2={self.accel_threshold_mps2!r} must be > 0 m/s^2")
        if not (math.isfinite(self.accel_hold_s) and self.accel_hold_s >= 0):
            raise ValueError(f"accel_hold_s={self.accel_hold_s!r} must be >= 0 s")
        if not 0.5 <= self.carried_share <= 1.0:
            raise ValueError(f"carried_share={self.carried_share!r} must lie in [0.5, 1] (the receiver's share)")
        if not (self.pull_any_n > 0 and self.pull_any_share_of_weight > 0):
            raise ValueError(f"pull_any_n={self.pull_any_n!r} and pull_any_share_of_weight="
                             f"{self.pull_any_share_of_weight!r} must be > 0")
        if not (math.isfinite(self.load_rate_weights_per_s) and self.load_rate_weights_per_s > 0):
            raise ValueError(f"load_rate_weights_per_s={self.load_rate_weights_per_s!r} must be > 0 weights/s")
        if not (math.isfinite(self.load_rate_floor_n_s) and self.load_rate_floor_n_s > 0):
            raise ValueError(f"load_rate_floor_n_s={self.load_rate_floor_n_s!r} must be > 0 N/s")
        if not (math.isfinite(self.load_rate_window_s) and self.load_rate_window_s > 0):
            raise ValueError(f"load_rate_window_s={self.load_rate_window_s!r} must be > 0 s")
        if not (math.isfinite(self.pull_confirm_s) and self.pull_confirm_s >= 0):
            raise ValueError(f"pull_confirm_s={self.pull_confirm_s!r} must be >= 0 s")
        if not (math.isfinite(self.fast_fall_s) and self.fast_fall_s >= 0):
            raise ValueError(f"fast_fall_s={self.fast_fall_s!r} must be >= 0 s")
        if not (math.isfinite(self.empty_closing_m) and 0.0 < self.empty_closing_m < 0.085):
            raise ValueError(f"empty_closing_m={self.empty_closing_m!r} must lie in (0, 0.085) m (the 2F-85's stroke)")
        if not 0.0 < self.empty_load_share < 0.5:
            raise ValueError(f"empty_load_share={self.empty_load_share!r} must lie in (0, 0.5) (a share of the weight)")

    @classmethod
    def experiment(cls, **overrides: Any) -> "GripForceReleaseConfig":
        """003 §VI-A: ``f_ZLG = 2 N``, ``ε = −0.4 N``."""
        return replace(cls(), **overrides)

    @classmethod
    def human(cls, **overrides: Any) -> "GripForceReleaseConfig":
        """003 §III-A (human givers): ``f_ZLG = 2.3 N``, ``|ε| = 2.36 %`` of the weight."""
        return replace(cls(f_zlg_n=2.3, epsilon_fraction_of_weight=0.0236), **overrides)

    def epsilon_for(self, weight_n: float) -> float:
        """``ε`` [N] for an object of weight ``weight_n`` [N], never smaller in size than
        ``epsilon_floor_n`` (a pull of 2.36 % of a 1 N screwdriver's weight, 0.02 N, lies
        inside the wrist signal's settling noise at the handover pose, ~0.05-0.1 N)."""
        if self.epsilon_fraction_of_weight is None:
            return self.epsilon_n
        return -max(self.epsilon_fraction_of_weight * weight_n, self.epsilon_floor_n)

    def load_rate_limit_for(self, weight_n: float) -> float:
        """The load rate [N/s] above which the rate guard holds, for an object of weight
        ``weight_n`` [N]."""
        return max(self.load_rate_weights_per_s * weight_n, self.load_rate_floor_n_s)

    def f_g0_for(self, mass_kg: float) -> float:
        """``f_G0`` [N] for an object of mass ``mass_kg`` (never below ``f_ZLG``)."""
        if self.f_g0_n is not None:
            return self.f_g0_n
        # A light object needs less than f_ZLG against slip; the line of eq 1 is then flat.
        return max(min_grip_force_n(mass_kg, self.friction_mu, self.safety_factor), self.f_zlg_n)

"""Human-inspired release: grip force follows the load, let go on a slight pull (paper 003 §III).

During the transfer the robot's grip force ``f_G`` decreases linearly with the
load force ``f_L`` it still carries, from ``(f_L0, f_G0)`` to the zero-load grip
``f_ZLG`` (eq 1, slope ``m = (f_G0 − f_ZLG)/f_L0``); the object is let go
completely once ``f_L`` drops below ``ε < 0``, i.e. once the receiver pulls
slightly. While the hand's acceleration exceeds a threshold (a bump, a
collision), the grip is held as it is and no release happens (flow chart, Fig. 4).
A stiff arm hardly accelerates when something knocks the held object (a 20 N, 50 ms
knock moves the cell's UR5e TCP at under 1 m/s^2) while the wrist sees the load fall
within milliseconds; so the load's own rate is watched as well (not in 003): a receiver
takes the weight over ~0.5 s (003 §II-B), a knock changes the load tens of times faster.
After such a fast change the grip is held as it is, and the load below ``ε`` lets go only
once it has stayed there for ``pull_confirm_s``: a knock's load comes back within its
few tens of milliseconds, a receiver who snatches the object keeps pulling. A light
object's load reaches ``ε`` before its rate shows (1 N gone in 10 ms is 50 N/s over the
rate's 20 ms window); so a fall from half the weight to below ``ε`` within
``fast_fall_s`` counts as a fast change too.

The controller implements the release seam of the episode: it sees only
:class:`ReleaseInputs` and returns :class:`ReleaseCommand`; load sensing
(:mod:`robot_handover.control.load_estimation`) and grip actuation
(:mod:`robot_handover.control.grip_actuation`) are plugged in, so the same
controller runs on a wrist force sensor or on a joint's position error, and on a
force-controlled or a position-commanded compliant gripper. ``ReleaseInputs`` and
``ReleaseCommand`` are the seam's types from :mod:`robot_handover.control.parts`
(re-exported here).

Fail safe: a load signal that is NaN or saturated holds the grip (never a
release) and reports the fault in :attr:`ReleaseCommand.fault`; the fault latches
until the next :meth:`GripForceRelease.reset`.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field
from typing import Any

__all__ = ["GripForceRelease", "GripForceReleaseConfig", "ReleaseCommand", "ReleaseInputs", "min_grip_force_n"]

import numpy as np
from numpy.typing import NDArray

from robot_handover.control.grip_actuation import GripActuator
from robot_handover.control.load_estimation import G, LoadEstimator, LoadSignalFault
from robot_handover.control.parts import ReleaseCommand, ReleaseInputs
from robot_handover.control.release_config import GripForceReleaseConfig, min_grip_force_n

Array = NDArray[np.float64]


@dataclass
class _State:
    weight_n: float = 0.0
    f_g0_n: float = 0.0
    slope: float = 0.0
    epsilon_n: float = -0.4
    f_g_n: float = 0.0
    load_n: float = float("nan")
    released: bool = False
    t_release: float | None = None
    fault: str | None = None
    t_last_accel: float = -math.inf
    t_last_fast_load: float = -math.inf
    t_pull_since: float | None = None
    t_above_half: float = -math.inf
    fast_fall: bool = False
    guarded: bool = False
    f_world_carried: Any = None  # the wrist force (3,) [N] once the receiver has carried the weight
    t_carried_since: float | None = None
    released_by: str = ""
    load_rate_limit_n_s: float = math.inf
    #: The pads' opening [m] at the first step of the transfer (holding the tool at f_G0).
    opening0_m: float | None = None
    #: (t [s], f_L [N]) of the last ``load_rate_window_s``, oldest first.
    load_history: deque = field(default_factory=deque)


class GripForceRelease:
    """The 003 controller behind the release seam.

    Args:
        config: the parameters.
        load_estimator: where ``f_L`` comes from (wrist sensor, joint torque, joint error).
        actuator: how ``f_G`` reaches the gripper (force limit, or finger position).
    """

    def __init__(self, config: GripForceReleaseConfig, load_estimator: LoadEstimator, actuator: GripActuator) -> None:
        self.config = config
        self.load_estimator = load_estimator
        self.actuator = actuator
        self._s = _State()
        self._moment_arm_m = 0.0
        self._torsional_mu_m = 0.0

    def set_grasp_moment(self, moment_arm_m: float, torsional_friction_m: float) -> None:
        """Account for the tool's weight acting off the grasp before the next :meth:`reset`.

        003's ``f_G0`` keeps a bottle grasped at its centre from slipping; a tool grasped
        away from its centre of mass (a hammer at its neck) also needs the torsional
        friction of the pads to resist ``m g r`` about the closing axis: two pads give
        ``2 μ_t f_G``, so ``f_G0 >= SF m g r / (2 μ_t)``. ``moment_arm_m`` is ``r`` [m]
        (horizontal distance from the pads' centre to the COM, perpendicular to the
        closing axis); ``torsional_friction_m`` is ``μ_t`` [m].
        """
        if not (math.isfinite(moment_arm_m) and moment_arm_m >= 0):
            raise ValueError(f"moment_arm_m={moment_arm_m!r} must be a distance >= 0 m")
        if not (math.isfinite(torsional_friction_m) and torsional_friction_m > 0):
            raise ValueError(f"torsional_friction_m={torsional_friction_m!r} must be > 0 m")
        self._moment_arm_m = float(moment_arm_m)
        self._torsional_mu_m = float(torsional_friction_m)

    @property
    def name(self) -> str:
        c = self.config
        guard = {(True, True): "", (False, False): "-noguard", (False, True): "-noaccelguard",
                 (True, False): "-norateguard"}[(c.accel_guard, c.load_rate_guard)]
        return f"gripforce{guard}/{self.load_estimator.name}/{self.actuator.name}"

    def reset(self, tool_mass_kg: float, t0: float) -> None:
        """Start a transfer: the robot holds ``tool_mass_kg`` at rest at time ``t0`` [s]."""
        c = self.config
        f_g0 = c.f_g0_for(tool_mass_kg)
        weight = tool_mass_kg * G
        if self._moment_arm_m > 0 and c.f_g0_n is None:
            f_g0 = min(max(f_g0, c.safety_factor * weight * self._moment_arm_m / (2.0 * self._torsional_mu_m)), c.f_max_n)
        self._s = _State(
            weight_n=weight,
            f_g0_n=f_g0,
            slope=(f_g0 - c.f_zlg_n) / weight,  # eq 1 with f_L0 = the weight
            epsilon_n=c.epsilon_for(weight),
            f_g_n=f_g0,
            t_last_accel=-math.inf,
            load_rate_limit_n_s=c.load_rate_limit_for(weight),
        )
        self.load_estimator.reset(weight)
        self.actuator.reset(f_g0)

    # Read-only diagnostics for records and plots.
    @property
    def load_n(self) -> float:
        """The last load estimate ``f_L`` [N] (NaN before the first step or on a fault)."""
        return self._s.load_n

    @property
    def grip_n(self) -> float:
        """The grip force ``f_G`` [N] last commanded (0 after the release)."""
        return 0.0 if self._s.released else self._s.f_g_n

    @property
    def guarded(self) -> bool:
        """True while the acceleration guard or the load-rate guard holds the grip."""
        return self._s.guarded

    @property
    def t_release(self) -> float | None:
        """When the controller let go [s], or None."""
        return self._s.t_release

    @property
    def f_g0_n(self) -> float:
        """``f_G0`` of this transfer [N]."""
        return self._s.f_g0_n

    @property
    def epsilon_n(self) -> float:
        """``ε`` of this transfer [N]."""
        return self._s.epsilon_n

    def grip_for_load(self, f_l_n: float) -> float:
        """Eq 1 / Fig. 2: ``f_G = f_ZLG + m max(f_L, 0)``, capped at ``f_max_n`` [N]."""
        s = self._s
        return min(self.config.f_zlg_n + s.slope * max(f_l_n, 0.0), self.config.f_max_n)

    def _hold_at_least(self, f_l: float, fault: str | None) -> ReleaseCommand:
        """The grip held through a guard, never below what the load ``f_l`` [N] needs now
        (eq 1). A guard keeps a falling load (a knock lifting the tool) from loosening the
        grip; a load coming back as fast (a receiver who took most of the weight and lets
        go) tightens it at once. Holding the loosened grip through the guard's
        ``accel_hold_s`` instead let the tool slip out of the pads (measured with the
        physical person). Not in 003, whose controller has no guard on the load's rate."""
        s = self._s
        s.f_g_n = max(s.f_g_n, self.grip_for_load(f_l))
        return self._hold(fault)

    def _hold(self, fault: str | None) -> ReleaseCommand:
        close, limit = self.actuator.command(self._s.f_g_n)
        if fault is not None:  # fail safe: the fingers fully closed at the last grip's limit
            return ReleaseCommand(close=1.0, force_limit_n=limit, released=False, fault=fault)
        return ReleaseCommand(close=close, force_limit_n=limit, released=False, fault=fault)

    def _pulled(self, inp: ReleaseInputs, f_l: float, fast: bool = False) -> bool:
        """A receiver who carries the weight and pulls in any direction (not in 003).

        003 lets go on a slight pull *along gravity*: the receiver lifts a little more than
        the weight. A receiver who takes a long tool by its far end and draws it toward
        the body pulls sideways or down instead, which the load along gravity reads as
        the weight coming back: the grip tightened and held a ladle against the receiver's
        pull until the wrist reading saturated at 300 N (measured in the cell). So once the
        receiver has carried ``carried_share`` of the weight with the hand at the handle,
        the wrist force's change since then, in any direction, beyond ``pull_any_n`` or
        ``pull_any_share_of_weight`` of the weight counts as the pull. Wrist sensing only
        (a joint torque does not resolve the direction). Not while the load changes
        ``fast`` (the rate guard: a knock), which neither marks the weight as carried nor
        counts as the pull."""
        c, s = self.config, self._s
        if not c.pull_any_direction or getattr(self.load_estimator, "name", "") != "wrist":
            return False
        if not inp.hand_at_handle:
            s.f_world_carried = None
            return False
        if fast:
            return False
        F = np.asarray(inp.wrench.force, dtype=float)
        if s.f_world_carried is None:
            # Carried for ``carried_for_s`` on end: a knock that lifts the load for its few
            # tens of milliseconds is no take.
            if f_l > (1.0 - c.carried_share) * s.weight_n:
                s.t_carried_since = None
            elif s.t_carried_since is None:
                s.t_carried_since = inp.t
            elif inp.t - s.t_carried_since >= c.carried_for_s - 1e-9:
                s.f_world_carried = F.copy()
            return False
        threshold = max(c.pull_any_n, c.pull_any_share_of_weight * s.weight_n)
        return float(np.linalg.norm(F - s.f_world_carried)) > threshold

    def _gripper_empty(self, inp: ReleaseInputs, f_l: float) -> bool:
        """The tool has left the gripper (not in 003): the pads have closed
        ``empty_closing_m`` past the width at which they held the tool when the transfer
        began - nothing is between them any more - and the load is under
        ``empty_load_share`` of the weight.

        003 lets go on a slight pull, the load below ``ε < 0``. A receiver who draws the
        tool out between pads that hold it at ``f_ZLG`` takes the whole weight while the
        robot holds nothing: its load reads 0, never a pull, and 003's rule would hold an
        empty grip for good (measured: a hammer taken after a 20 N knock, the gripper
        closing on nothing until the episode's 8 s ran out). Letting go then drops
        nothing: the robot carries no load. The 2F-85 reports the same from its own
        object detection (fingers at the requested position: no object)."""
        c, s = self.config, self._s
        opening = float(getattr(inp.gripper, "opening_m", math.nan))
        if not math.isfinite(opening):
            return False
        if s.opening0_m is None:
            s.opening0_m = opening
            return False
        if not c.empty_gripper:
            return False
        return opening < s.opening0_m - c.empty_closing_m and f_l < c.empty_load_share * s.weight_n

    @property
    def released_by(self) -> str:
        """Which rule let go: "pull along gravity" (003's ε), "pull in any direction" or
        "gripper empty"; "" before."""
        return self._s.released_by
    def _load_rate_n_s(self, t: float, f_l: float) -> float:
        """The load's rate of change [N/s] over the last ``load_rate_window_s`` (over the
        samples there are, at the start of a transfer; 0 at its first step). A time stamp
        before the last one starts the history anew."""
        h = self._s.load_history
        if h and t < h[-1][0]:
            h.clear()
        h.append((t, f_l))
        while len(h) > 1 and t - h[1][0] >= self.config.load_rate_window_s - 1e-9:
            h.popleft()
        t0, f0 = h[0]
        return 0.0 if t <= t0 else (f_l - f0) / (t - t0)

    def _accel_guarded(self, inp: ReleaseInputs) -> bool:
        """003's guard (Fig. 4): True within ``accel_hold_s`` of the hand's acceleration
        above ``accel_threshold_mps2``. A non-finite acceleration is a fault (``_State.fault``)."""
        s, c = self._s, self.config
        if not c.accel_guard:
            return False
        accel = np.asarray(inp.tcp_accel_world, dtype=float)
        a_norm = float(np.sqrt(accel @ accel))
        if not math.isfinite(a_norm):
            s.fault = f"acceleration signal is not finite at t={inp.t:.3f} s, holding the grip"
            return True
        if a_norm > c.accel_threshold_mps2:
            s.t_last_accel = inp.t
        return inp.t - s.t_last_accel < c.accel_hold_s

    def _load_changed_fast(self, t: float, f_l: float) -> bool:
        """True within ``accel_hold_s`` of the load's rate above its limit (the rate guard)."""
        s, c = self._s, self.config
        rate = self._load_rate_n_s(t, f_l)
        if not c.load_rate_guard:
            return False
        if abs(rate) > s.load_rate_limit_n_s:
            s.t_last_fast_load = t
        return t - s.t_last_fast_load < c.accel_hold_s

    def _pull_confirmed(self, inp: ReleaseInputs, f_l: float, fast: bool) -> bool:
        """The release condition: the load below ``ε`` with the receiver's hand at the
        handle - at once, or, after a fast load change (``fast``, or the load fallen from
        half the weight within ``fast_fall_s``), once it has stayed so for ``pull_confirm_s``."""
        s, c = self._s, self.config
        if not (f_l < s.epsilon_n and inp.hand_at_handle):
            s.t_pull_since = None
            return False
        if s.t_pull_since is None:
            s.t_pull_since = inp.t
            s.fast_fall = c.load_rate_guard and inp.t - s.t_above_half < c.fast_fall_s
        if not (fast or s.fast_fall):
            return True
        return inp.t - s.t_pull_since >= c.pull_confirm_s - 1e-9

    def step(self, inp: ReleaseInputs) -> ReleaseCommand:
        """One control period: the grip for the load now, or the release."""
        s = self._s
        if s.released:
            close, limit = self.actuator.open()
            return ReleaseCommand(close=close, force_limit_n=limit, released=True)
        if s.fault is not None:
            return self._hold(s.fault)
        try:
            f_l = self.load_estimator.update(inp)
        except LoadSignalFault as exc:
            s.fault = f"load signal fault, holding the grip: {exc}"
            s.load_n = float("nan")
            return self._hold(s.fault)
        s.load_n = f_l
        if f_l >= 0.5 * s.weight_n:
            s.t_above_half = inp.t
        fast = self._load_changed_fast(inp.t, f_l)
        accel = self._accel_guarded(inp)
        s.guarded = accel or fast
        if accel:
            return self._hold_at_least(f_l, s.fault)  # Fig. 4: acceleration out of bounds -> keep holding
        pulled = self._pulled(inp, f_l, fast)
        along = self._pull_confirmed(inp, f_l, fast)
        empty = self._gripper_empty(inp, f_l)
        if along or pulled or empty:
            s.released = True
            s.t_release = inp.t
            s.released_by = "pull along gravity" if along else "pull in any direction" if pulled else "gripper empty"
            close, limit = self.actuator.open()
            return ReleaseCommand(close=close, force_limit_n=limit, released=True)
        s.guarded = fast or (s.t_pull_since is not None and s.fast_fall)
        if s.guarded:
            return self._hold_at_least(f_l, None)  # the grip before the fast change, or more
        s.f_g_n = self.grip_for_load(f_l)
        observe = getattr(self.actuator, "observe", None)
        if observe is not None:
            observe(inp.gripper)
        close, limit = self.actuator.command(s.f_g_n)
        return ReleaseCommand(close=close, force_limit_n=limit, released=False)

"""Simple release rules that 003 §II-A discusses, as baselines behind the release seam.

All three hold a constant grip ``f_G0`` (the minimum against slip times a safety
factor, as the grip-force controller starts with) and open on one condition:

* :class:`TimerRelease`: a fixed time after the reach is complete (Edsinger and
  Kemp: 1 s). People sometimes simply let such a robot drop the object.
* :class:`DisplacementRelease`: when the receiver has pulled the hand more than
  1 cm from where it stopped (Bohren et al.): safe, but the receiver must pull hard.
* :class:`ForceThresholdRelease`: when the wrist force changes by more than a
  preset value while near the goal (the rule of 002 §4.3: force magnitude and
  proximity to the final position).
"""

from __future__ import annotations

import abc

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np
from numpy.typing import NDArray

from robot_handover.control.grip_actuation import GripActuator
from robot_handover.control.release import GripForceReleaseConfig, ReleaseCommand, ReleaseInputs

Array = NDArray[np.float64]


class _ConstantGripRelease(abc.ABC):
    """Holds ``f_G0`` until :meth:`_should_release` says otherwise, then stays open."""

    name = "constant"

    def __init__(self, actuator: GripActuator, grip: GripForceReleaseConfig = GripForceReleaseConfig()) -> None:
        self.actuator = actuator
        self.grip = grip
        self._f_g0 = 0.0
        self._released = False
        self.t_release: float | None = None
        self.t_reached: float | None = None

    @property
    def grip_n(self) -> float:
        """The grip force [N] commanded now."""
        return 0.0 if self._released else self._f_g0

    @property
    def f_g0_n(self) -> float:
        return self._f_g0

    def reset(self, tool_mass_kg: float, t0: float) -> None:
        self._f_g0 = self.grip.f_g0_for(tool_mass_kg)
        self.actuator.reset(self._f_g0)
        self._released = False
        self.t_release = None
        self.t_reached = None
        self._reset_rule(tool_mass_kg, t0)

    def _reset_rule(self, tool_mass_kg: float, t0: float) -> None:
        pass

    @abc.abstractmethod
    def _should_release(self, inp: ReleaseInputs) -> bool:
        """The baseline's rule: release now?"""

    def step(self, inp: ReleaseInputs) -> ReleaseCommand:
        if not self._released:
            if inp.near_goal and self.t_reached is None:
                self.t_reached = inp.t
            if self._should_release(inp):
                self._released = True
                self.t_release = inp.t
        if self._released:
            close, limit = self.actuator.open()
            return ReleaseCommand(close=close, force_limit_n=limit, released=True)
        close, limit = self.actuator.command(self._f_g0)
        return ReleaseCommand(close=close, force_limit_n=limit, released=False)


@dataclass(frozen=True)
class TimerReleaseConfig:
    """Attributes: delay_s: time from the end of the reach to the release [s] (Edsinger and Kemp: 1 s)."""

    delay_s: float = 1.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.delay_s) and self.delay_s >= 0):
            raise ValueError(f"delay_s={self.delay_s!r} must be >= 0 s")


class TimerRelease(_ConstantGripRelease):
    """Release ``delay_s`` after ``near_goal`` first became true."""

    name = "timer"

    def __init__(self, actuator: GripActuator, config: TimerReleaseConfig = TimerReleaseConfig(),
                 grip: GripForceReleaseConfig = GripForceReleaseConfig()) -> None:
        super().__init__(actuator, grip)
        self.config = config

    def _should_release(self, inp: ReleaseInputs) -> bool:
        return self.t_reached is not None and inp.t - self.t_reached >= self.config.delay_s


@dataclass(frozen=True)
class DisplacementReleaseConfig:
    """Attributes: threshold_m: hand displacement from where the reach ended that triggers the release [m] (Bohren et al.: 1 cm)."""

    threshold_m: float = 0.01

    def __post_init__(self) -> None:
        if not (math.isfinite(self.threshold_m) and self.threshold_m > 0):
            raise ValueError(f"threshold_m={self.threshold_m!r} must be > 0 m")


class DisplacementRelease(_ConstantGripRelease):
    """Release once the measured hand position is ``threshold_m`` away from where the reach ended.

    Args:
        fk: forward kinematics, joint positions (6,) [rad] -> tool centre point (3,) [m]
            in the world frame (from the robot's ``KinematicModel``).
    """

    name = "displacement"

    def __init__(self, actuator: GripActuator, fk: Callable[[Array], Array],
                 config: DisplacementReleaseConfig = DisplacementReleaseConfig(),
                 grip: GripForceReleaseConfig = GripForceReleaseConfig()) -> None:
        super().__init__(actuator, grip)
        self.config = config
        self.fk = fk
        self._p_ref: Array | None = None
        self.displacement_m = 0.0

    def _reset_rule(self, tool_mass_kg: float, t0: float) -> None:
        self._p_ref = None
        self.displacement_m = 0.0

    def _should_release(self, inp: ReleaseInputs) -> bool:
        if self.t_reached is None:
            return False
        p = np.asarray(self.fk(np.asarray(inp.joint.q, dtype=float)), dtype=float)
        if self._p_ref is None:
            self._p_ref = p.copy()
        self.displacement_m = float(np.linalg.norm(p - self._p_ref))
        return self.displacement_m > self.config.threshold_m


@dataclass(frozen=True)
class ForceThresholdReleaseConfig:
    """002 §4.3: release when the wrist force changes by more than a preset value near the goal.

    Attributes:
        threshold_n: change of the wrist force magnitude from the holding tare [N]. 002
            does not report its value ("a preset value", kept constant); 3 N is a
            hand-tuned value of the kind 003 §II-A criticises (it does not scale with
            the object).
    """

    threshold_n: float = 3.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.threshold_n) and self.threshold_n > 0):
            raise ValueError(f"threshold_n={self.threshold_n!r} must be > 0 N")


class ForceThresholdRelease(_ConstantGripRelease):
    """Release when ``|F − F_tare| > threshold_n`` while ``near_goal``; a NaN force never releases."""

    name = "threshold"

    def __init__(self, actuator: GripActuator, config: ForceThresholdReleaseConfig = ForceThresholdReleaseConfig(),
                 grip: GripForceReleaseConfig = GripForceReleaseConfig()) -> None:
        super().__init__(actuator, grip)
        self.config = config

    def _should_release(self, inp: ReleaseInputs) -> bool:
        if not inp.near_goal:
            return False
        d = np.asarray(inp.wrench.force, dtype=float) - np.asarray(inp.wrench_tare.force, dtype=float)
        mag = float(np.sqrt(d @ d))
        return math.isfinite(mag) and mag > self.config.threshold_n

"""Grip actuation two ways: a force-controlled gripper and a position-commanded compliant one.

The release controllers decide a grip force ``f_G`` [N] (the normal force each
finger pad presses on the object); an actuator turns it into the release seam's
gripper command ``(close in [0, 1], force_limit_n)``:

* :class:`ForceGripActuator`: the gripper regulates its squeeze force to a limit
  (the PR2's fully actuated gripper of 003 §IV; in the cell the 2F-85's force
  limit): ``close = 1`` with ``force_limit_n = f_G``.
* :class:`CompliantGripActuator`: a compliant gripper that only takes position
  commands (the HRP4R hand of 003 §V-C). The grip force is set through the
  finger position with the linear model of eq 6,
  ``θ(f_G) = (θ_o − θ_zgf)/f_G0 · f_G + θ_zgf`` with ``θ_zgf = θ_contact − θ_offset``
  (eq 7), where ``θ_contact`` and ``θ_o`` come from the grasp procedure of §V-C
  (:class:`CompliantGraspProcedure`). Combined with the load from a joint error
  (eq 5) this is eq 8: the finger command is linear in the elbow error.

Finger coordinate: for a parallel gripper, ``θ`` is the closing travel of one pad
from fully open [m], ``θ = (opening_max − opening)/2``; the close fraction is
``θ/θ_max``. The HRP4R's finger joint is an angle; eqs 6–7 are linear maps, so the
same form holds with a travel (the paper's 1° offset becomes a travel, see
:class:`CompliantGripConfig`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol



class GripperState(Protocol):
    """The fields of the robot layer's ``GripperState`` used here (control sits below
    ``robot`` in the layers, so it reads the state by shape, not by import)."""

    command: float
    opening_m: float


class GripActuator(Protocol):
    """Turns a grip force into a gripper command."""

    name: str

    def reset(self, f_g0_n: float) -> None:
        """The initial grip force ``f_G0`` [N] the grasp was made with."""

    def command(self, f_g_n: float) -> tuple[float, float | None]:
        """``(close, force_limit_n)`` that applies the grip force ``f_g_n`` [N]."""

    def open(self) -> tuple[float, float | None]:
        """``(close, force_limit_n)`` that lets go completely."""


@dataclass(frozen=True)
class ForceGripConfig:
    """A force-controlled parallel gripper.

    Attributes:
        min_force_n: smallest force the gripper can regulate [N]. 0 for an ideal
            force-controlled gripper; note that the real 2F-85's force range starts at
            20 N, which would not allow a zero-load grip of 2 N (003 §VI-A).
        max_force_n: largest force [N] (2F-85 datasheet: 235 N).
    """

    min_force_n: float = 0.0
    max_force_n: float = 235.0

    def __post_init__(self) -> None:
        if not (0.0 <= self.min_force_n < self.max_force_n):
            raise ValueError(
                f"force range ({self.min_force_n!r}, {self.max_force_n!r}) N must satisfy 0 <= min < max"
            )


class ForceGripActuator:
    """``close = 1`` with the force limit set to ``f_G`` (clipped to the gripper's range)."""

    name = "force"

    def __init__(self, config: ForceGripConfig = ForceGripConfig()) -> None:
        self.config = config

    def reset(self, f_g0_n: float) -> None:
        if not (math.isfinite(f_g0_n) and f_g0_n > 0):
            raise ValueError(f"f_g0_n={f_g0_n!r} must be a positive force in N")

    def command(self, f_g_n: float) -> tuple[float, float | None]:
        c = self.config
        return 1.0, float(min(max(f_g_n, c.min_force_n), c.max_force_n))

    def open(self) -> tuple[float, float | None]:
        return 0.0, None


@dataclass(frozen=True)
class CompliantGripModel:
    """Result of the grasp procedure of 003 §V-C, all finger travels [m].

    Attributes:
        theta_contact_m: travel where the pads first touched the object (error above the
            contact threshold).
        theta_o_m: commanded travel at which the grasp threshold was reached; the grip
            there is taken to be ``f_g0_n``.
        f_g0_n: the grip force assumed at ``theta_o_m`` [N] (003 estimated it from the
            minimum grip against slip, 10 N for its 4 N bottle).
        theta_offset_m: ``θ_J1_offset`` of eq 7 [m].
        dtheta_grasp_m: the grasp threshold on the finger error [m] (for the error-based
            force estimate).
    """

    theta_contact_m: float
    theta_o_m: float
    f_g0_n: float
    theta_offset_m: float
    dtheta_grasp_m: float

    @property
    def theta_zgf_m(self) -> float:
        """``θ_J1_zgf = θ_contact − θ_offset`` (eq 7) [m]."""
        return self.theta_contact_m - self.theta_offset_m

    def theta_for_force(self, f_g_n: float) -> float:
        """Finger travel command for grip force ``f_g_n`` [N] (eq 6) [m]."""
        return (self.theta_o_m - self.theta_zgf_m) / self.f_g0_n * f_g_n + self.theta_zgf_m


@dataclass(frozen=True)
class CompliantGripConfig:
    """A position-commanded compliant parallel gripper.

    Attributes:
        max_travel_m: pad travel from fully open to fully closed [m] (``close = 1``).
        opening_max_m: distance between the pads fully open [m].
        finger_stiffness_n_per_m: nominal stiffness of the position-controlled finger
            [N/m], used only to turn the grip force ``f_G0`` into the grasp threshold
            on the finger error (003 chose it by hand from weight and friction).
        dtheta_contact_m: contact threshold on the finger error [m]: as small as
            possible above the encoder noise (§V-C).
        theta_offset_m: ``θ_J1_offset`` of eq 7 [m]. The paper used 1° on a finger
            joint of roughly 90° range; 1/90 of this gripper's travel is about 0.4 mm.
        close_speed_mps: closing speed of the grasp procedure [m/s].
    """

    max_travel_m: float = 0.035
    opening_max_m: float = 0.085
    finger_stiffness_n_per_m: float = 2000.0
    dtheta_contact_m: float = 3e-4
    theta_offset_m: float = 4e-4
    close_speed_mps: float = 0.02

    def __post_init__(self) -> None:
        for name in ("max_travel_m", "opening_max_m", "finger_stiffness_n_per_m", "dtheta_contact_m", "close_speed_mps"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"{name}={v!r} must be a positive finite number")
        if not self.theta_offset_m >= 0:
            raise ValueError(f"theta_offset_m={self.theta_offset_m!r} must be >= 0 m")

    def travel_from_state(self, gripper: GripperState) -> tuple[float, float]:
        """``(θ_cmd, θ)``: commanded and measured pad travel [m] from a gripper state."""
        theta_cmd = gripper.command * self.max_travel_m
        theta = 0.5 * (self.opening_max_m - gripper.opening_m)
        return theta_cmd, theta


class CompliantGraspProcedure:
    """The grasp of 003 §V-C: close slowly, note contact, close on to the grasp threshold.

    Call :meth:`step` once per control period with the gripper state; it returns the
    next close fraction and, once the grasp is complete, :attr:`model` is set.

    Args:
        config: the gripper.
        f_g0_n: grip force wanted at the end of the grasp [N] (the minimum against slip
            times a safety factor).
        dt_s: control period [s].
    """

    def __init__(self, config: CompliantGripConfig, f_g0_n: float, dt_s: float = 0.002) -> None:
        if not (math.isfinite(f_g0_n) and f_g0_n > 0):
            raise ValueError(f"f_g0_n={f_g0_n!r} must be a positive force in N")
        self.config = config
        self.f_g0_n = f_g0_n
        self.dtheta_grasp_m = f_g0_n / config.finger_stiffness_n_per_m
        self._dt = dt_s
        self._theta_cmd = 0.0
        self.theta_contact_m: float | None = None
        self.model: CompliantGripModel | None = None

    def step(self, gripper: GripperState) -> float:
        """Next close fraction in [0, 1]."""
        c = self.config
        if self.model is not None:
            return self.model.theta_o_m / c.max_travel_m
        _, theta = c.travel_from_state(gripper)
        dtheta = self._theta_cmd - theta
        if self.theta_contact_m is None and dtheta > c.dtheta_contact_m:
            self.theta_contact_m = theta
        if self.theta_contact_m is not None and dtheta >= self.dtheta_grasp_m:
            self.model = CompliantGripModel(
                theta_contact_m=self.theta_contact_m,
                theta_o_m=self._theta_cmd,
                f_g0_n=self.f_g0_n,
                theta_offset_m=c.theta_offset_m,
                dtheta_grasp_m=self.dtheta_grasp_m,
            )
            return self._theta_cmd / c.max_travel_m
        self._theta_cmd = min(self._theta_cmd + c.close_speed_mps * self._dt, c.max_travel_m)
        if self._theta_cmd >= c.max_travel_m and self.theta_contact_m is None:
            raise ValueError("the gripper closed fully without touching the object: nothing to grasp")
        return self._theta_cmd / c.max_travel_m


class CompliantGripActuator:
    """Grip force through finger position (eq 6) on a grasp model from the §V-C procedure."""

    name = "compliant"

    def __init__(self, config: CompliantGripConfig, model: CompliantGripModel) -> None:
        self.config = config
        self.model = model

    def reset(self, f_g0_n: float) -> None:
        if abs(f_g0_n - self.model.f_g0_n) > 1e-6 * max(1.0, f_g0_n):
            raise ValueError(
                f"f_g0_n={f_g0_n!r} N differs from the grasp model's f_G0={self.model.f_g0_n!r} N:"
                " grasp again with the controller's f_G0"
            )

    def command(self, f_g_n: float) -> tuple[float, float | None]:
        theta = self.model.theta_for_force(max(f_g_n, 0.0))
        return float(min(max(theta / self.config.max_travel_m, 0.0), 1.0)), None

    def open(self) -> tuple[float, float | None]:
        return 0.0, None

    def estimate_grip_force(self, gripper: GripperState) -> float:
        """Grip force from the finger error, linear through the grasp threshold [N]."""
        theta_cmd, theta = self.config.travel_from_state(gripper)
        return max(0.0, self.model.f_g0_n * (theta_cmd - theta) / self.model.dtheta_grasp_m)


@dataclass(frozen=True)
class ForceTrackingPositionConfig:
    """A position-commanded gripper whose grip force is regulated through its own force
    reading (the 2F-85 reports its motor current; the cell's gripper state carries the
    squeeze it measures).

    The 2F-85's force setting starts at 20 N, far above 003's zero-load grip of ~2 N, so
    the force limit cannot follow eq 1. Its fingers are position servos with a finite
    stiffness near contact (in the cell ~5 N of squeeze per 1 % of the close command,
    measured), so a position just past the contact squeezes with a small force: the
    compliant actuation of 003 §V-C (eqs 6-8), here closed around the gripper's force
    reading instead of a calibrated linear map, so that no grasp procedure is needed and
    the grip stays right as the contact point shifts. Integral action:
    ``close' = gain (f_G - f_measured)``.

    Attributes:
        gain_per_n_s: integral gain [1/(N s)] (0.03: a ~70 ms time constant on the
            cell's ~500 N per unit close; faster loops overshoot through the fingers' lag
            and let the grip fall to zero for a moment, measured).
        force_limit_n: the force setting held meanwhile [N] (the gripper's maximum, so
            the position alone sets the grip).
        dt_s: control period [s].
        max_rate_per_s: the command never moves faster than this [1/s] (a grip that
            collapses in one step would let the tool slip before the loop settles).
        windup_share: anti-windup: while the reading is below this share of the wanted
            grip, the command is not opened further (only closed).
    """

    gain_per_n_s: float = 0.03
    force_limit_n: float = 60.0
    dt_s: float = 0.002
    max_rate_per_s: float = 0.3
    windup_share: float = 0.7

    def __post_init__(self) -> None:
        for name in ("gain_per_n_s", "force_limit_n", "dt_s", "max_rate_per_s", "windup_share"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"{name}={v!r} must be a positive finite number")


class ForceTrackingPositionActuator:
    """Grip force by the close command, tracked on the gripper's force reading
    (see :class:`ForceTrackingPositionConfig`). Call :meth:`observe` with the gripper
    state before each :meth:`command`."""

    name = "position-force"

    def __init__(self, config: ForceTrackingPositionConfig = ForceTrackingPositionConfig()) -> None:
        self.config = config
        self._close = 1.0
        self._f_meas = math.nan

    def reset(self, f_g0_n: float) -> None:
        if not (math.isfinite(f_g0_n) and f_g0_n > 0):
            raise ValueError(f"f_g0_n={f_g0_n!r} must be a positive force in N")
        self._close = 1.0
        self._f_meas = math.nan

    def observe(self, gripper) -> None:
        """The gripper's state this tick: its command and its squeeze reading [N]."""
        self._f_meas = float(getattr(gripper, "grip_force_n", math.nan))
        if self._close > float(gripper.command) + 1e-9 and math.isnan(self._f_meas):
            self._close = float(gripper.command)

    def command(self, f_g_n: float) -> tuple[float, float | None]:
        c = self.config
        if math.isfinite(self._f_meas):
            rate = c.gain_per_n_s * (f_g_n - self._f_meas)
            rate = max(-c.max_rate_per_s, min(c.max_rate_per_s, rate))
            if self._f_meas < c.windup_share * f_g_n:
                rate = max(rate, 0.0)
            self._close = min(1.0, max(0.0, self._close + rate * c.dt_s))
        return self._close, c.force_limit_n

    def open(self) -> tuple[float, float | None]:
        return 0.0, None

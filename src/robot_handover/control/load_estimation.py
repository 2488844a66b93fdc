"""Load force on the robot's hand, estimated three ways (paper 003 §V-B).

The load force ``f_L`` [N] is the part of the held object's weight the robot
still carries, positive when the object pulls the hand down; it reaches zero
when the receiver carries the whole weight and turns negative when the receiver
pulls up (the release cue ε of the controller, 003 §III-A).

Three estimators share one small interface (``reset(load0_n)``, ``update(inp)``)
and see only the release seam's inputs (joint state, wrist wrench, tare):

* :class:`WristForceLoadEstimator`: from the wrist force/torque sensor, the
  force along gravity relative to a tare taken while holding the object before
  the transfer, low-pass filtered.
* :class:`JointTorqueLoadEstimator`: from one joint's measured torque, PR2 style,
  ``f_L = (τ − τ_o)/L_T`` (eq 2).
* :class:`JointErrorLoadEstimator`: from one joint's position error under PD
  control, HRP4R style, ``f_L = (Δθ − Δθ_offset)/K`` (eqs 3–5), with ``K`` from
  the calibration by a known weight of §V-B (:func:`calibrate_joint_error_gain`).

Taring: every estimator is anchored at the moment it is reset while the robot
holds the object at rest, where the load equals the object's weight
``f_L0 = m g``. The offsets of eqs 2 and 4 (τ_o, Δθ_offset) are set from that
sample so that the estimate equals ``f_L0`` there; this absorbs the gripper's
own weight, sensor bias and the pose-dependent gravity sag that the paper
removes by keeping the hand pose constant.

All estimators flag a fault (NaN input, or a reading at the sensor's
saturation) instead of returning a number; the controller holds the grip then.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

import numpy as np
from numpy.typing import NDArray
from scipy.signal import butter

Array = NDArray[np.float64]

#: Standard gravity [m/s^2].
G = 9.81
#: Unit vector along gravity in the world frame (z up).
GRAVITY_DIR_WORLD = np.array([0.0, 0.0, -1.0])
#: Control period of the cell [s] (500 Hz).
CONTROL_DT_S = 0.002


class LoadSignalFault(Exception):
    """The load signal cannot be trusted (NaN or saturated); the message says which."""


class ButterworthLowPass:
    """Causal second-order Butterworth low-pass, one sample per call.

    The coefficients come from :func:`scipy.signal.butter` once; each
    :meth:`filter` call is a direct-form-II-transposed biquad on floats (no
    allocation at control rate).

    Args:
        cutoff_hz: -3 dB frequency [Hz]; must lie in (0, Nyquist).
        dt_s: sample period [s].
    """

    def __init__(self, cutoff_hz: float, dt_s: float = CONTROL_DT_S) -> None:
        nyq = 0.5 / dt_s
        if not (0.0 < cutoff_hz < nyq):
            raise ValueError(f"cutoff_hz={cutoff_hz!r} must lie in (0, {nyq:g}) Hz for dt_s={dt_s!r}")
        b, a = butter(2, cutoff_hz, btype="low", fs=1.0 / dt_s)
        self._b = [float(x) for x in b]
        self._a = [float(x) for x in a]
        self._z1 = 0.0
        self._z2 = 0.0
        self.cutoff_hz = cutoff_hz

    def reset(self, x0: float) -> None:
        """Start in steady state at ``x0`` (no transient from zero)."""
        b0, b1, b2 = self._b
        _, a1, a2 = self._a
        # Steady state of DF-II-T with input = output = x0.
        self._z2 = (b2 - a2) * x0
        self._z1 = (b1 - a1) * x0 + self._z2

    def filter(self, x: float) -> float:
        """Filter one sample and return the output."""
        b0, b1, b2 = self._b
        _, a1, a2 = self._a
        y = b0 * x + self._z1
        self._z1 = b1 * x - a1 * y + self._z2
        self._z2 = b2 * x - a2 * y
        return y


class LoadEstimator(Protocol):
    """What the release controller needs from load sensing."""

    name: str

    def reset(self, load0_n: float) -> None:
        """Anchor the estimate: the next update is taken at rest carrying ``load0_n`` [N]."""

    def update(self, inp: "ReleaseInputsLike") -> float:
        """Filtered load force [N] at ``inp.t``; raises :class:`LoadSignalFault`."""


class ReleaseInputsLike(Protocol):  # the fields of the release seam's inputs used here
    t: float
    wrench: object
    wrench_tare: object
    joint: object


@dataclass(frozen=True)
class WristLoadConfig:
    """Wrist force/torque load sensing.

    Attributes:
        cutoff_hz: low-pass cut-off on the load [Hz]. 30 Hz keeps the delay near 7 ms
            while bringing 0.08 N of sensor noise down to about 0.03 N (not given in 003;
            the paper's PR2 used fingertip sensors).
        saturation_n: the sensor's force range per axis [N]; a reading at or beyond
            it is a fault (an ATI Mini45 / Robotiq FT-300 class sensor: about 290 N / 300 N).
    """

    cutoff_hz: float = 30.0
    saturation_n: float = 300.0

    def __post_init__(self) -> None:
        if not self.saturation_n > 0:
            raise ValueError(f"saturation_n={self.saturation_n!r} must be > 0 N")


class WristForceLoadEstimator:
    """Load along gravity from the wrist force sensor, relative to the holding tare.

    ``f_L = f_L0 + (F − F_tare)·ĝ`` with ``F`` the force the gripper exerts on the
    flange (world frame) and ``ĝ`` the gravity direction: when the receiver lifts
    the object, ``F·ĝ`` falls by the weight they carry.
    """

    name = "wrist"

    def __init__(self, config: WristLoadConfig = WristLoadConfig(), dt_s: float = CONTROL_DT_S) -> None:
        self.config = config
        self._lp = ButterworthLowPass(config.cutoff_hz, dt_s)
        self._load0 = 0.0
        self._fresh = True

    def reset(self, load0_n: float) -> None:
        self._load0 = float(load0_n)
        self._fresh = True

    def update(self, inp: ReleaseInputsLike) -> float:
        f = np.asarray(inp.wrench.force, dtype=float)
        f0 = np.asarray(inp.wrench_tare.force, dtype=float)
        if not (np.all(np.isfinite(f)) and np.all(np.isfinite(f0))):
            raise LoadSignalFault(f"wrist force is not finite at t={inp.t:.3f} s: {f.tolist()}")
        sat = self.config.saturation_n
        if np.any(np.abs(f) >= sat):
            raise LoadSignalFault(f"wrist force saturated at t={inp.t:.3f} s: {f.tolist()} (range ±{sat:g} N)")
        raw = self._load0 + float((f - f0) @ GRAVITY_DIR_WORLD)
        if self._fresh:
            self._lp.reset(raw)
            self._fresh = False
        return self._lp.filter(raw)


@dataclass(frozen=True)
class JointTorqueLoadConfig:
    """Joint-torque load sensing, eq 2: ``f_L = (τ − τ_o)/L_T``.

    Attributes:
        joint_index: which arm joint (0 = base) carries the load torque; the wrist
            in 003's PR2 implementation.
        lever_arm_m: ``L_T``, horizontal distance from that joint's axis to the gripper's
            tool centre [m] (the gripper held parallel to the ground, §V-B).
        torque_sign: +1 or -1, the sign of the torque a downward load produces in the
            joint's convention.
        cutoff_hz: low-pass cut-off [Hz]; motor-current torque is noisy (§V-B), so lower
            than for the wrist sensor.
        saturation_nm: the torque reading's range [N m]; at or beyond it is a fault.
    """

    joint_index: int = 4
    lever_arm_m: float = 0.12
    torque_sign: float = 1.0
    cutoff_hz: float = 10.0
    saturation_nm: float = 28.0

    def __post_init__(self) -> None:
        if not self.lever_arm_m > 0:
            raise ValueError(f"lever_arm_m={self.lever_arm_m!r} must be > 0 m")
        if self.torque_sign not in (1.0, -1.0):
            raise ValueError(f"torque_sign={self.torque_sign!r} must be +1 or -1")
        if not self.saturation_nm > 0:
            raise ValueError(f"saturation_nm={self.saturation_nm!r} must be > 0 N m")


class JointTorqueLoadEstimator:
    """PR2-style load from one joint's torque (eq 2), offset τ_o tared at reset."""

    name = "joint-torque"

    def __init__(self, config: JointTorqueLoadConfig = JointTorqueLoadConfig(), dt_s: float = CONTROL_DT_S) -> None:
        self.config = config
        self._lp = ButterworthLowPass(config.cutoff_hz, dt_s)
        self._load0 = 0.0
        self._tau_o: float | None = None

    def reset(self, load0_n: float) -> None:
        self._load0 = float(load0_n)
        self._tau_o = None

    def set_lever_arm(self, dz_dq: float) -> None:
        """``L_T`` and the sign from the arm's pose: ``dz_dq`` [m/rad] is the TCP's vertical
        Jacobian entry for this joint, so a load ``f`` down at the TCP needs ``f dz_dq`` more
        joint torque (eq 2 with ``L_T = |dz_dq|``). Raises ValueError near ``dz_dq = 0``,
        where the joint does not see the load."""
        if not (math.isfinite(dz_dq) and abs(dz_dq) > 0.05):
            raise ValueError(f"joint {self.config.joint_index} sees no vertical load here (dz/dq = {dz_dq!r} m/rad)")
        from dataclasses import replace

        self.config = replace(self.config, lever_arm_m=abs(float(dz_dq)), torque_sign=1.0 if dz_dq > 0 else -1.0)

    def update(self, inp: ReleaseInputsLike) -> float:
        c = self.config
        tau = float(inp.joint.tau[c.joint_index]) * c.torque_sign
        if not math.isfinite(tau):
            raise LoadSignalFault(f"joint {c.joint_index} torque is not finite at t={inp.t:.3f} s")
        if abs(tau) >= c.saturation_nm:
            raise LoadSignalFault(
                f"joint {c.joint_index} torque saturated at t={inp.t:.3f} s: {tau:.2f} N m (range ±{c.saturation_nm:g})"
            )
        if self._tau_o is None:
            self._tau_o = tau - c.lever_arm_m * self._load0  # eq 2 holds with f_L = f_L0 here
            self._lp.reset(self._load0)
        return self._lp.filter((tau - self._tau_o) / c.lever_arm_m)


@dataclass(frozen=True)
class JointErrorLoadConfig:
    """Joint-position-error load sensing, eqs 3–5: ``f_L = (Δθ − Δθ_offset)/K``.

    Attributes:
        joint_index: which arm joint's error is used; the elbow in 003 (the HRP4R wrist's
            friction hid the load, §V-B).
        gain_rad_per_n: ``K`` [rad/N], signed, from :func:`calibrate_joint_error_gain`.
        cutoff_hz: low-pass cut-off [Hz]; encoder readings are smooth (§V-B), so the
            filter mainly removes quantisation.
        saturation_rad: largest plausible error [rad]; beyond it the joint is blocked or
            the reading is wrong, a fault.
    """

    joint_index: int = 2
    gain_rad_per_n: float = 1e-3
    cutoff_hz: float = 20.0
    saturation_rad: float = 0.2

    def __post_init__(self) -> None:
        if not (math.isfinite(self.gain_rad_per_n) and self.gain_rad_per_n != 0.0):
            raise ValueError(f"gain_rad_per_n={self.gain_rad_per_n!r} must be finite and non-zero (rad/N)")
        if not self.saturation_rad > 0:
            raise ValueError(f"saturation_rad={self.saturation_rad!r} must be > 0 rad")


def calibrate_joint_error_gain(
    dtheta_unloaded_rad: float, dtheta_loaded_rad: float, known_weight_n: float = 5.0
) -> float:
    """``K`` of eq 4 by a known weight (003 §V-B): error change per newton [rad/N].

    The paper placed an object of about 5 N in the hand and divided the joint error
    by 5 N; here the unloaded error is subtracted too, so that a non-zero PD offset
    (gravity sag, friction) does not bias ``K``.

    Args:
        dtheta_unloaded_rad: joint error (commanded − measured) holding nothing [rad].
        dtheta_loaded_rad: joint error holding the known weight [rad].
        known_weight_n: the weight [N] (> 0).
    """
    if not known_weight_n > 0:
        raise ValueError(f"known_weight_n={known_weight_n!r} must be > 0 N")
    k = (dtheta_loaded_rad - dtheta_unloaded_rad) / known_weight_n
    if not (math.isfinite(k) and abs(k) > 1e-9):
        raise ValueError(
            f"calibration gave K={k!r} rad/N from errors {dtheta_unloaded_rad!r} and {dtheta_loaded_rad!r} rad:"
            " the joint does not see the load (choose a joint with a longer lever, §V-B)"
        )
    return float(k)


class JointErrorLoadEstimator:
    """HRP4R-style load from one joint's position error (eq 5), offset tared at reset."""

    name = "joint-error"

    def __init__(self, config: JointErrorLoadConfig, dt_s: float = CONTROL_DT_S) -> None:
        self.config = config
        self._lp = ButterworthLowPass(config.cutoff_hz, dt_s)
        self._load0 = 0.0
        self._offset: float | None = None

    def reset(self, load0_n: float) -> None:
        self._load0 = float(load0_n)
        self._offset = None

    def update(self, inp: ReleaseInputsLike) -> float:
        c = self.config
        i = c.joint_index
        dtheta = float(inp.joint.q_cmd[i]) - float(inp.joint.q[i])
        if not math.isfinite(dtheta):
            raise LoadSignalFault(f"joint {i} position error is not finite at t={inp.t:.3f} s")
        if abs(dtheta) >= c.saturation_rad:
            raise LoadSignalFault(
                f"joint {i} position error saturated at t={inp.t:.3f} s: {dtheta:.4f} rad (limit ±{c.saturation_rad:g})"
            )
        if self._offset is None:
            self._offset = dtheta - c.gain_rad_per_n * self._load0  # eq 5 holds with f_L = f_L0 here
            self._lp.reset(self._load0)
        return self._lp.filter((dtheta - self._offset) / c.gain_rad_per_n)

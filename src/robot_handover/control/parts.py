"""The replaceable parts of a handover's control: transport and release (layer 6).

An episode drives the robot through these two seams, so a new transport (e.g. a
DMP coupled to the receiver's hand) or a new release controller (e.g. grip force
following the load) is a new class, not a change to the episode.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from robot_handover.geometry import min_jerk, quat_slerp, quat_to_R, R_to_quat
from robot_handover.signals import GripperState, HandObservation, JointState, Wrench

Array = NDArray[np.float64]


@dataclass(frozen=True)
class TransportCommand:
    """What the transport wants this tick.

    Attributes:
        T_world_tcp_desired: desired TCP pose (4, 4).
        v_world_tcp_desired: desired TCP linear velocity (3,) [m/s].
        done: True once the goal is reached and the motion has settled.
        info: scalars worth logging (phase, coupling terms, ...).
    """

    T_world_tcp_desired: Array
    v_world_tcp_desired: Array
    done: bool
    info: dict[str, float] = field(default_factory=dict)


class TransportController(Protocol):
    """Moves the held tool's TCP from the grasp to the handover pose."""

    def reset(self, T_world_tcp_start: Array, T_world_tcp_goal: Array, t0: float) -> None: ...

    def step(self, t: float, hand: HandObservation | None, T_world_tcp_goal: Array) -> TransportCommand: ...


@dataclass(frozen=True)
class ReleaseInputs:
    """What a release policy sees each tick.

    Attributes:
        t: time [s]; wrench: current wrist reading; wrench_tare: reading while holding the
        tool still before the transfer (tool weight included); joint: arm joint state;
        gripper: gripper state; near_goal: the TCP is within tolerance of the handover pose;
        tcp_accel_world: TCP linear acceleration (3,) [m/s^2];
        hand_at_handle: the receiver's tracked hand is at the handle (within the episode's
        ``met_distance_m`` of it, seen within the last 0.2 s) and the arm is at rest: a
        release is allowed only then.
    """

    t: float
    wrench: Wrench
    wrench_tare: Wrench
    joint: JointState
    gripper: GripperState
    near_goal: bool
    tcp_accel_world: Array
    hand_at_handle: bool = True


@dataclass(frozen=True)
class ReleaseCommand:
    """The grip this tick: close fraction in [0, 1], force limit [N] or None (unchanged),
    whether the object is being released, and a fault description or None."""

    close: float
    force_limit_n: float | None
    released: bool
    fault: str | None = None


class ReleasePolicy(Protocol):
    """Decides the grip while the receiver takes the tool."""

    def reset(self, tool_mass_kg: float, t0: float) -> None: ...

    def step(self, inp: ReleaseInputs) -> ReleaseCommand: ...


# --- the first implementations: a minimum-jerk carry and a load-threshold release ----


@dataclass(frozen=True)
class MinJerkTransportConfig:
    """Straight-line carry on a minimum-jerk profile.

    Attributes:
        speed_m_s: mean TCP speed used to pick the duration [m/s].
        min_duration_s: lower bound on the duration [s].
        angular_speed_rad_s: mean rotation speed used to pick the duration [rad/s].
    """

    speed_m_s: float = 0.35
    min_duration_s: float = 1.0
    angular_speed_rad_s: float = 1.2


class MinJerkTransport:
    """Point-to-point carry, position on a straight line and orientation by slerp, both
    on the minimum-jerk time scaling. Ignores the receiver's hand (the DMP transport
    reacts to it)."""

    def __init__(self, config: MinJerkTransportConfig = MinJerkTransportConfig()) -> None:
        self.config = config
        self._p0 = np.zeros(3)
        self._q0 = np.array([1.0, 0, 0, 0])
        self._t0 = 0.0
        self.duration_s = 1.0
        self.orientation_share = 1.0

    def configure(self, **changes) -> None:
        """Set ``orientation_share`` in (0, 1]: the orientation arrives once the position
        has covered this share of the way (the plan's ``turn_share``). The plan's
        constraints ``straight_line`` and ``z_rotation_only`` are accepted: this carry is
        a straight line, and after the turn in place only a turn about z is left. Other
        names raise ValueError."""
        known = {"orientation_share", "straight_line", "z_rotation_only"}
        unknown = sorted(set(changes) - known)
        if unknown:
            raise ValueError(f"unknown transport settings {unknown}; known: {sorted(known)}")
        if "orientation_share" not in changes:
            return
        share = float(changes["orientation_share"])
        if not 0.0 < share <= 1.0:
            raise ValueError(f"orientation_share must be in (0, 1], got {share!r}")
        self.orientation_share = share

    def reset(self, T_world_tcp_start: Array, T_world_tcp_goal: Array, t0: float) -> None:
        self._p0 = T_world_tcp_start[:3, 3].copy()
        self._q0 = R_to_quat(T_world_tcp_start[:3, :3])
        self._t0 = t0
        dist = float(np.linalg.norm(T_world_tcp_goal[:3, 3] - self._p0))
        ang = float(np.arccos(np.clip((np.trace(T_world_tcp_start[:3, :3].T @ T_world_tcp_goal[:3, :3]) - 1) / 2, -1, 1)))
        c = self.config
        self.duration_s = max(c.min_duration_s, 1.875 * dist / c.speed_m_s,
                              1.875 * ang / (self.orientation_share * c.angular_speed_rad_s))

    def step(self, t: float, hand: HandObservation | None, T_world_tcp_goal: Array) -> TransportCommand:
        s = (t - self._t0) / self.duration_s
        a = float(min_jerk(s))
        p_goal = T_world_tcp_goal[:3, 3]
        p = self._p0 + a * (p_goal - self._p0)
        q = quat_slerp(self._q0, R_to_quat(T_world_tcp_goal[:3, :3]), min(a / self.orientation_share, 1.0))
        T = np.eye(4)
        T[:3, :3] = quat_to_R(q)
        T[:3, 3] = p
        sc = float(np.clip(s, 0, 1))
        da = (30 * sc**2 - 60 * sc**3 + 30 * sc**4) / self.duration_s
        return TransportCommand(T, da * (p_goal - self._p0), s >= 1.0, {"phase": sc})


@dataclass(frozen=True)
class ThresholdReleaseConfig:
    """Open when the receiver has taken a share of the tool's weight.

    Attributes:
        load_share: release once the wrist sees less than ``1 - load_share`` of the tool's
            weight along gravity, or a pull of the same size in any direction [-].
        hold_s: the condition must hold this long [s] (filters contact noise).
        force_limit_n: squeeze force limit while holding [N].
    """

    load_share: float = 0.5
    hold_s: float = 0.05
    force_limit_n: float | None = None


class ThresholdRelease:
    """Release when the wrist force shows that the receiver holds the load.

    The wrist reading minus the tare (taken while holding the tool still) is the
    force the receiver adds; the tool's weight is ``m g``. The receiver holds the load
    when the added force cancels ``load_share`` of the weight (lifting) or pulls at
    least that much (pulling away). Only while ``near_goal``.
    """

    def __init__(self, config: ThresholdReleaseConfig = ThresholdReleaseConfig()) -> None:
        if not 0.0 < config.load_share <= 1.0:
            raise ValueError(f"load_share must be in (0, 1], got {config.load_share}")
        self.config = config
        self._weight_n = 0.0
        self._since: float | None = None
        self._released = False

    def reset(self, tool_mass_kg: float, t0: float) -> None:
        self._weight_n = 9.81 * tool_mass_kg
        self._since = None
        self._released = False

    def step(self, inp: ReleaseInputs) -> ReleaseCommand:
        if self._released:
            return ReleaseCommand(0.0, self.config.force_limit_n, True)
        added = inp.wrench.force - inp.wrench_tare.force
        if not np.all(np.isfinite(added)):
            return ReleaseCommand(1.0, self.config.force_limit_n, False, fault="wrist force is not finite")
        taken = np.linalg.norm(added) >= self.config.load_share * self._weight_n
        if inp.near_goal and inp.hand_at_handle and taken:
            self._since = inp.t if self._since is None else self._since
            if inp.t - self._since >= self.config.hold_s:
                self._released = True
                return ReleaseCommand(0.0, self.config.force_limit_n, True)
        else:
            self._since = None
        return ReleaseCommand(1.0, self.config.force_limit_n, False)

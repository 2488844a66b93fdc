"""Receiver behaviour models for the perturbed handovers of paper 002 (§5.2, §5.3.1).

Each model is pure and time-driven: :meth:`reset` draws the participant's and the trial's
variability from the given ``numpy.random.Generator`` and plans the palm's path as a chain
of minimum-jerk segments and pauses; :meth:`command` evaluates that plan at ``t`` and adds
the end of every handover: once the palm has arrived at the handover position it waits
there, moves onto the handle when the robot brings it within reach, closes when on it,
pulls once holding the tool and withdraws after the robot lets go.

Scenarios (class, paper):

* :class:`StraightReach` -- straightforward handover: one minimum-jerk reach (§5.2).
* :class:`ReachWithStop` -- the reach pauses mid-way, then continues (§5.2).
* :class:`ReachWithPush` -- an external agent pushes the receiver's arm while reaching:
  the palm is knocked back by ``palm_push_m`` and the reach resumes (§5.2); optionally the
  same event also pushes the robot's wrist with ``wrist_push_n`` for ``push_s``
  (``push_force_world_n``, to exercise the virtual compliance of eq 11).
* :class:`Withdrawal` -- the hand heads for the handover position, retreats before taking
  the object, stays away, and (optionally) comes back.
* :class:`BoxTask` -- §5.3.1: reach a box ~25 cm from the handover location, move it to a
  side table, reach back for the object.

Geometry is built in the receiver's own frame from the two points given at reset:
``toward_body`` is the horizontal unit vector from the handover position to the palm's
start, ``right`` is the receiver's right (they face ``-toward_body``), z is world up.

Timing: ``t0`` at reset is when the robot starts; the receiver starts moving after a
reaction time (the paper gives the robot its command "just before" the participant's
signal). :attr:`t_onset` is the motion onset, from which task completion is timed (§5.3.2).

Durations are nominal human values (a reach of 0.5-0.6 m lasts ~1 s), scaled per
participant by a speed factor and per trial by a small jitter. They are not fitted to the
paper's results.
"""

from __future__ import annotations

import abc

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from robot_handover.sim.receiver import ReceiverBehaviour, ReceiverCommand, ReceiverSense  # noqa: F401

Array = NDArray[np.float64]

__all__ = [
    "ReceiverBehaviour",
    "ReceiverCommand",
    "ReceiverSense",
    "ParticipantVariability",
    "ParticipantTraits",
    "EndOfHandover",
    "StraightReach",
    "ReachWithStop",
    "ReachWithPush",
    "Withdrawal",
    "BoxTask",
    "SCENARIOS",
    "make_behaviour",
]


# -- variability ----------------------------------------------------------------------
@dataclass(frozen=True)
class ParticipantVariability:
    """Spread of the simulated participants.

    Attributes:
        speed_sd: standard deviation of the speed factor around 1 [-] (a participant with
            speed 1.2 moves 20 % faster: every movement duration divided by 1.2).
        speed_range: clip of the speed factor [-].
        reaction_s: (min, max) of the reaction time [s], uniform.
        pause_sd: log-normal sigma of the pause-length factor [-].
        trial_jitter_sd: relative standard deviation of every duration from trial to trial [-].
    """

    speed_sd: float = 0.12
    speed_range: tuple[float, float] = (0.75, 1.35)
    reaction_s: tuple[float, float] = (0.15, 0.40)
    pause_sd: float = 0.25
    trial_jitter_sd: float = 0.05


@dataclass(frozen=True)
class ParticipantTraits:
    """One simulated participant: speed factor [-], reaction time [s], pause factor [-]."""

    speed: float
    reaction_s: float
    pause_scale: float

    @staticmethod
    def sample(rng: np.random.Generator, var: ParticipantVariability = ParticipantVariability()) -> "ParticipantTraits":
        """Draw a participant."""
        speed = float(np.clip(rng.normal(1.0, var.speed_sd), *var.speed_range))
        reaction = float(rng.uniform(*var.reaction_s))
        pause = float(np.exp(rng.normal(0.0, var.pause_sd)))
        return ParticipantTraits(speed, reaction, pause)


# -- the plan: minimum-jerk segments ---------------------------------------------------
class _Path:
    """Piecewise path: holds and minimum-jerk segments, evaluated at any time."""

    def __init__(self, p_start: Array, t_start: float) -> None:
        self.t_knots = [t_start]
        self.p_knots = [np.asarray(p_start, float).copy()]

    @property
    def t_end(self) -> float:
        return self.t_knots[-1]

    @property
    def p_end(self) -> Array:
        return self.p_knots[-1]

    def move(self, p_to: ArrayLike, duration_s: float) -> None:
        self.t_knots.append(self.t_end + max(float(duration_s), 1e-3))
        self.p_knots.append(np.asarray(p_to, float).copy())

    def hold(self, duration_s: float) -> None:
        self.move(self.p_end, duration_s)

    def at(self, t: float) -> Array:
        tk = self.t_knots
        if t <= tk[0]:
            return self.p_knots[0]
        if t >= tk[-1]:
            return self.p_knots[-1]
        i = int(np.searchsorted(tk, t, side="right")) - 1
        r = (t - tk[i]) / (tk[i + 1] - tk[i])
        a = r * r * r * (10.0 + r * (-15.0 + 6.0 * r))
        return self.p_knots[i] + a * (self.p_knots[i + 1] - self.p_knots[i])


def _receiver_frame(p_palm: Array, p_handover: Array) -> tuple[Array, Array, Array]:
    d = p_palm - p_handover
    if float(np.linalg.norm(d)) < 0.05:
        raise ValueError(
            f"palm start {p_palm.tolist()} is within 5 cm of the handover position {p_handover.tolist()}: no reach to model"
        )
    h = np.array([d[0], d[1], 0.0])
    toward_body = h / np.linalg.norm(h) if np.linalg.norm(h) > 1e-6 else d / np.linalg.norm(d)
    z = np.array([0.0, 0.0, 1.0])
    right = np.cross(-toward_body, z)
    nr = float(np.linalg.norm(right))
    right = right / nr if nr > 1e-9 else np.array([1.0, 0.0, 0.0])
    return toward_body, right, z


# -- the end of every handover ---------------------------------------------------------
@dataclass(frozen=True)
class EndOfHandover:
    """What the receiver does once its planned reach has brought the palm to the handover
    position.

    Attributes:
        reach_to_handle_m: when the presented handle is within this of the palm, the palm
            moves onto it [m].
        approach_speed_mps: speed of that last correction [m/s].
        grasp_tol_m: palm-to-handle distance under which the hand closes [m].
        pull_m: pull of the held tool toward the body [m]; lift_m: lift [m];
        take_s: duration of the take (lift + pull) [s].
        withdraw_s: duration of the withdrawal with the tool [s].
    """

    reach_to_handle_m: float = 0.10
    approach_speed_mps: float = 0.3
    grasp_tol_m: float = 0.012
    pull_m: float = 0.03
    lift_m: float = 0.02
    take_s: float = 0.5
    withdraw_s: float = 1.0


class _PlannedReceiver(abc.ABC):
    """Shared machinery: the plan, traits, and the end of the handover."""

    def __init__(
        self,
        traits: ParticipantTraits | None = None,
        variability: ParticipantVariability = ParticipantVariability(),
        end: EndOfHandover = EndOfHandover(),
    ) -> None:
        self.traits_fixed = traits
        self.variability = variability
        self.end = end
        self.t_onset = math.nan
        self.path: _Path | None = None

    @abc.abstractmethod
    def _plan(self) -> None:
        """Build ``self.path`` for this trial (each scenario defines it)."""

    def _dur(self, nominal_s: float) -> float:
        """A movement duration for this participant and trial [s]."""
        return nominal_s / self.traits.speed * self._jitter()

    def _pause(self, nominal_s: float) -> float:
        """A pause length for this participant and trial [s]."""
        return nominal_s * self.traits.pause_scale * self._jitter()

    def _jitter(self) -> float:
        return float(np.clip(self._rng.normal(1.0, self.variability.trial_jitter_sd), 0.7, 1.3))

    def reset(self, rng: np.random.Generator, p_world_palm_start: Array, p_world_handover: Array, t0: float) -> None:
        """Draw the participant (unless fixed) and the trial, and plan the motion."""
        self._rng = rng
        self.traits = self.traits_fixed if self.traits_fixed is not None else ParticipantTraits.sample(rng, self.variability)
        self.p_start = np.asarray(p_world_palm_start, float).copy()
        self.p_handover = np.asarray(p_world_handover, float).copy()
        if self.p_start.shape != (3,) or self.p_handover.shape != (3,):
            raise ValueError("p_world_palm_start and p_world_handover must be (3,) [m]")
        self.toward_body, self.right, self.up = _receiver_frame(self.p_start, self.p_handover)
        self.t0 = float(t0)
        self.t_onset = self.t0 + self.traits.reaction_s * self._jitter()
        self.path = _Path(self.p_start, self.t_onset)
        self._state = "plan"
        self._t_state = self.t0
        self._t_last = self.t0
        self._p_hold = self.p_start.copy()
        self._plan()
        self.t_plan_end = self.path.t_end

    def _push_force(self, t: float) -> Array:
        return np.zeros(3)

    def command(self, t: float, sense: ReceiverSense) -> ReceiverCommand:
        """Where the palm should be at ``t`` [s] and whether the hand closes."""
        assert self.path is not None, "reset first"
        dt = max(t - self._t_last, 0.0)
        self._t_last = t
        push = self._push_force(t)
        e = self.end
        zero = np.zeros(3)
        if self._state == "plan":
            if t < self.path.t_end or not self._ends_at_handover():
                return ReceiverCommand(self.path.at(t), False, zero, push)
            self._state = "wait"
        if self._state == "wait":
            h = sense.p_world_handle
            palm = np.asarray(sense.p_world_palm, float)
            if h is not None and sense.robot_holding:
                gap = np.asarray(h, float) - palm
                dist = float(np.linalg.norm(gap))
                if dist < e.grasp_tol_m:
                    self._state, self._t_state = "close", t
                    return ReceiverCommand(np.asarray(h, float), True, zero, push)
                if dist < e.reach_to_handle_m:
                    step = min(1.0, e.approach_speed_mps * max(dt, 1e-3) / dist)
                    return ReceiverCommand(palm + step * gap, False, zero, push)
            return ReceiverCommand(self.p_handover, False, zero, push)
        if self._state == "close":
            h = sense.p_world_handle
            target = np.asarray(h, float) if h is not None else np.asarray(sense.p_world_palm, float)
            if sense.tool_in_hand:
                self._p_hold = np.asarray(sense.p_world_palm, float).copy()
                self._state, self._t_state = "take", t
            return ReceiverCommand(target, True, zero, push)
        full_pull = e.lift_m * self.up + e.pull_m * self.toward_body
        if self._state == "take":
            r = min(1.0, (t - self._t_state) / e.take_s)
            a = r * r * r * (10.0 + r * (-15.0 + 6.0 * r))
            if not sense.robot_holding:
                self._state, self._t_state = "withdraw", t
                self._p_from = np.asarray(sense.p_world_palm, float).copy()
            return ReceiverCommand(self._p_hold, True, a * full_pull, push)
        if self._state == "withdraw":
            r = min(1.0, (t - self._t_state) / e.withdraw_s)
            a = r * r * r * (10.0 + r * (-15.0 + 6.0 * r))
            return ReceiverCommand(self._p_from + a * (self.p_start - self._p_from), True, zero, push)
        raise RuntimeError(f"unknown receiver state {self._state!r}")

    def _ends_at_handover(self) -> bool:
        assert self.path is not None
        return float(np.linalg.norm(self.path.p_end - self.p_handover)) < 1e-9

    @property
    def state(self) -> str:
        """"plan" (following the planned path), "wait", "close", "take" or "withdraw"."""
        return self._state


# -- the scenarios ---------------------------------------------------------------------
@dataclass(frozen=True)
class StraightReachConfig:
    """Attributes: reach_s: nominal duration of the reach [s] (the robot's uncoupled motion
    takes ~1.3 s and the paper has both arrive together in this scenario, §5.2)."""

    reach_s: float = 1.3


class StraightReach(_PlannedReceiver):
    """Straightforward handover: one minimum-jerk reach to the handover position."""

    def __init__(self, config: StraightReachConfig = StraightReachConfig(), **kw) -> None:
        super().__init__(**kw)
        self.config = config

    def _plan(self) -> None:
        self.path.move(self.p_handover, self._dur(self.config.reach_s))


@dataclass(frozen=True)
class ReachWithStopConfig:
    """Attributes:
    reach_s: nominal duration of the whole reach without the pause [s].
    stop_fraction: (min, max) share of the reach distance at which the hand stops [-].
    pause_s: (min, max) nominal pause length [s] ("pauses briefly", §5.2).
    """

    reach_s: float = 1.3
    stop_fraction: tuple[float, float] = (0.35, 0.55)
    pause_s: tuple[float, float] = (0.6, 1.2)


class ReachWithStop(_PlannedReceiver):
    """Handover with a stop: reach part-way, pause, continue (two minimum-jerk segments)."""

    def __init__(self, config: ReachWithStopConfig = ReachWithStopConfig(), **kw) -> None:
        super().__init__(**kw)
        self.config = config

    def _plan(self) -> None:
        c = self.config
        f = float(self._rng.uniform(*c.stop_fraction))
        p_mid = self.p_start + f * (self.p_handover - self.p_start)
        # A minimum-jerk sub-movement over a share f of the distance takes longer than f of
        # the time (it starts and ends at rest): sqrt(f) of the time is a common approximation.
        self.path.move(p_mid, self._dur(c.reach_s * math.sqrt(f)))
        self.t_stop = self.path.t_end
        self.path.hold(self._pause(float(self._rng.uniform(*c.pause_s))))
        self.t_resume = self.path.t_end
        self.path.move(self.p_handover, self._dur(c.reach_s * math.sqrt(1.0 - f)))


@dataclass(frozen=True)
class ReachWithPushConfig:
    """Attributes:
    reach_s: nominal duration of the reach [s].
    push_at_fraction: (min, max) share of the reach duration when the push comes [-].
    palm_push_m: how far the push on the receiver's arm knocks the palm back toward the
        body [m] ("a small push", §5.2).
    push_s: duration of the push [s].
    recover_s: nominal extra time to recover and resume [s].
    wrist_push_n: force on the robot's wrist during the push [N], along the reach direction
        (pushing the robot away from the receiver); 0 for the paper's scenario alone.
    """

    reach_s: float = 1.3
    push_at_fraction: tuple[float, float] = (0.3, 0.5)
    palm_push_m: float = 0.06
    push_s: float = 0.25
    recover_s: float = 0.2
    wrist_push_n: float = 10.0


class ReachWithPush(_PlannedReceiver):
    """Handover with an external push on the receiver's arm while reaching."""

    def __init__(self, config: ReachWithPushConfig = ReachWithPushConfig(), **kw) -> None:
        super().__init__(**kw)
        self.config = config

    def _plan(self) -> None:
        c = self.config
        T = self._dur(c.reach_s)
        frac = float(self._rng.uniform(*c.push_at_fraction))
        r = frac
        a = r * r * r * (10.0 + r * (-15.0 + 6.0 * r))
        # Up to the push the hand is on its undisturbed reach; the push truncates that reach
        # (a new segment from where it was) and knocks the palm back; then it resumes.
        p_at = self.p_start + a * (self.p_handover - self.p_start)
        self.path.move(p_at, T * math.sqrt(max(a, 1e-3)))
        self.t_push = self.path.t_end
        self.path.move(p_at + c.palm_push_m * self.toward_body, c.push_s)
        remaining = float(np.linalg.norm(self.p_handover - self.path.p_end)) / max(
            float(np.linalg.norm(self.p_handover - self.p_start)), 1e-9
        )
        self.path.move(self.p_handover, self._dur(c.recover_s) + T * math.sqrt(min(1.0, remaining)))
        self._push_dir = -self.toward_body

    def _push_force(self, t: float) -> Array:
        c = self.config
        if c.wrist_push_n > 0.0 and self.t_push <= t < self.t_push + c.push_s:
            return c.wrist_push_n * self._push_dir
        return np.zeros(3)


@dataclass(frozen=True)
class WithdrawalConfig:
    """Attributes:
    reach_s: nominal duration of a full reach [s].
    reach_fraction: (min, max) share of the distance covered before withdrawing [-].
    retreat_s: nominal duration of the retreat to the start [s].
    away_s: (min, max) nominal time the hand stays away [s].
    comes_back: whether the hand reaches again afterwards.
    """

    reach_s: float = 1.3
    reach_fraction: tuple[float, float] = (0.4, 0.7)
    retreat_s: float = 0.8
    away_s: tuple[float, float] = (1.5, 2.5)
    comes_back: bool = True


class Withdrawal(_PlannedReceiver):
    """The hand heads for the handover position, retreats before taking the object, stays
    away and (by default) comes back. :attr:`t_withdraw` is when the retreat starts and
    :attr:`t_back` when the hand starts reaching again."""

    def __init__(self, config: WithdrawalConfig = WithdrawalConfig(), **kw) -> None:
        super().__init__(**kw)
        self.config = config

    def _plan(self) -> None:
        c = self.config
        f = float(self._rng.uniform(*c.reach_fraction))
        self.path.move(self.p_start + f * (self.p_handover - self.p_start), self._dur(c.reach_s * math.sqrt(f)))
        self.t_withdraw = self.path.t_end
        self.path.move(self.p_start, self._dur(c.retreat_s))
        self.t_away = self.path.t_end
        self.path.hold(self._pause(float(self._rng.uniform(*c.away_s))))
        self.t_back = self.path.t_end
        if c.comes_back:
            self.path.move(self.p_handover, self._dur(c.reach_s))
        else:
            self.t_back = math.inf


@dataclass(frozen=True)
class BoxTaskConfig:
    """The task of 002 §5.3.1 (phases 1-3; phase 4, placing the object in the box, ends
    after task completion and is not modelled).

    Attributes:
        box_toward_body_m, box_below_m: the box position relative to the handover position,
            toward the body and down [m] (norm 0.25 m: "~25 cm" from the handover location,
            on a small table in front of the participant).
        side_right_m, side_below_m: the side table relative to the palm's start, to the
            participant's right and down [m].
        reach_box_s: nominal duration of phase 1 [s]; grasp_box_s: nominal time to grab it [s].
        move_box_s: nominal duration of phase 2 [s]; release_box_s: nominal time to let go [s].
        reach_back_s: nominal duration of phase 3 [s].
    """

    box_toward_body_m: float = 0.20
    box_below_m: float = 0.15
    side_right_m: float = 0.40
    side_below_m: float = 0.05
    reach_box_s: float = 1.0
    grasp_box_s: float = 0.3
    move_box_s: float = 1.0
    release_box_s: float = 0.2
    reach_back_s: float = 1.0


class BoxTask(_PlannedReceiver):
    """Reach a box near the handover location, move it to a side table, reach back
    (002 §5.3.1). :attr:`p_box`, :attr:`p_side_table` hold the two positions."""

    def __init__(self, config: BoxTaskConfig = BoxTaskConfig(), **kw) -> None:
        super().__init__(**kw)
        self.config = config

    def _plan(self) -> None:
        c = self.config
        self.p_box = self.p_handover + c.box_toward_body_m * self.toward_body - c.box_below_m * self.up
        self.p_side_table = self.p_start + c.side_right_m * self.right - c.side_below_m * self.up
        self.path.move(self.p_box, self._dur(c.reach_box_s))
        self.path.hold(self._pause(c.grasp_box_s))
        self.path.move(self.p_side_table, self._dur(c.move_box_s))
        self.path.hold(self._pause(c.release_box_s))
        self.t_reach_back = self.path.t_end
        self.path.move(self.p_handover, self._dur(c.reach_back_s))


#: Scenario name -> behaviour class.
SCENARIOS: dict[str, type[_PlannedReceiver]] = {
    "straight": StraightReach,
    "stop": ReachWithStop,
    "push": ReachWithPush,
    "withdraw": Withdrawal,
    "box": BoxTask,
}


def make_behaviour(name: str, traits: ParticipantTraits | None = None, **kw) -> _PlannedReceiver:
    """A behaviour by scenario name (one of :data:`SCENARIOS`), for a fixed participant
    ``traits`` or, when None, one drawn at every reset."""
    if name not in SCENARIOS:
        raise ValueError(f"unknown receiver scenario {name!r}, expected one of {sorted(SCENARIOS)}")
    return SCENARIOS[name](traits=traits, **kw)

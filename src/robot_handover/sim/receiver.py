"""The simulated receiver: a human hand proxy and the behaviour models that drive it.

The hand is a kinematic (mocap) palm with four fingers and a thumb whose curl is
driven by position actuators. Sizes follow adult anthropometry (palm breadth
~85 mm, palm length ~100 mm, finger radius ~9 mm). The hand collides with the
robot (so a touch is detected and counted) but not with the tool: it takes the
tool through a weld constraint that is switched on when the hand has closed on
the handle, and that constraint transmits real forces, so the robot's wrist
sensor sees the load leave when the receiver lifts or pulls.

Palm frame ``palm``: origin at the palm centre, z out of the palm (the palm
normal), x from the wrist toward the finger tips, y toward the thumb side.

A behaviour model is a small seeded state machine that turns what the receiver
senses into where the palm should go and whether the hand closes; it runs every
control tick.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Callable, Protocol

import numpy as np
from numpy.typing import NDArray

from robot_handover.geometry import min_jerk

# The proxy hand's shape is the simulator's own (re-exported here); the planner keeps its
# own model of it (``planning.receiver_hand``).
from robot_handover.sim.person.proxy_hand import (  # noqa: F401
    CURL_CLOSED,
    FINGER_LENGTHS,
    FINGER_RADIUS,
    FINGERS,
    PALM_HALF_EXTENTS,
    SEGMENT_SHARES,
    THUMB_LENGTH,
    _Ry,
    _Rz,
    hand_chain_local,
    segment_lengths,
)

Array = NDArray[np.float64]


@dataclass(frozen=True)
class ReceiverSense:
    """What the receiver perceives at time ``t``.

    Attributes:
        t: time [s]; p_world_palm: palm centre (3,) [m];
        p_world_handle: centre of the presented handle (3,) [m], None before the robot
            starts presenting; robot_holding: the robot's gripper still holds the tool;
        tool_in_hand: the receiver's hand holds the tool (weld active).
        tool_lifted: the robot holds the tool lifted off the table (the handover is coming).
        p_world_handle_carried: where the receiver would take the handle (3,) [m] whenever the
            robot holds the tool lifted, also before it is offered within reach (None otherwise):
            a receiver who has asked for the tool watches it come.
        p_world_giver: where the giver stands (the robot's base) (3,) [m], or None.
    """

    t: float
    p_world_palm: Array
    p_world_handle: Array | None
    robot_holding: bool
    tool_in_hand: bool
    tool_lifted: bool = False
    p_world_handle_carried: Array | None = None
    p_world_giver: Array | None = None


@dataclass(frozen=True)
class ReceiverCommand:
    """What the receiver does this tick.

    Attributes:
        p_world_palm_target: where the palm centre should be (3,) [m].
        close_hand: close the fingers (and take the tool when on the handle).
        pull_world: the palm offset a kinematic take would add while holding the tool (3,)
            [m]; the cell takes the tool by force instead (see ``SimCell``) and ignores it.
        push_force_world_n: force applied to the robot's wrist (3,) [N] (perturbations).
        gesture: the hand gesture shown this tick ("open_palm": "give it to me", 001 §V-A),
            or "" for none; the cell shapes the hand's keypoints after it.
    """

    p_world_palm_target: Array
    close_hand: bool
    pull_world: Array = field(default_factory=lambda: np.zeros(3))
    push_force_world_n: Array = field(default_factory=lambda: np.zeros(3))
    gesture: str = ""


class ReceiverBehaviour(Protocol):
    """A receiver behaviour model, called every control tick."""

    def reset(self, rng: np.random.Generator, p_world_palm_start: Array, p_world_handover: Array, t0: float) -> None: ...

    def command(self, t: float, sense: ReceiverSense) -> ReceiverCommand: ...


@dataclass(frozen=True)
class ReachGraspPullConfig:
    """The plain receiver: waits, reaches on a minimum-jerk profile, closes, takes, pulls.

    Attributes:
        reaction_s: (min, max) delay after the robot starts presenting [s].
        reach_s: (min, max) duration of the minimum-jerk reach [s].
        grasp_tol_m: palm-to-grasp-point distance under which the hand closes [m].
        close_s: time to close the fingers [s].
        lift_m: lift of the tool once held [m]; pull_m: pull toward the body [m]: the
            first leg of the withdrawal once the robot lets go (the take itself is
            force-based in the cell, which ignores ``pull_world``).
        take_s: duration of the take (lift + pull) [s] (003 §II-B: ~0.5 s).
        clear_s: duration of the withdrawal's first leg, the lift and pull that draw the
            tool out of the robot's opening gripper [s].
        withdraw_s: duration of the withdrawal with the tool from there to the rest [s].
        gesture: ask for the tool with an open palm (001 §V-A) before reaching: once the robot
            has lifted the tool, after ``gesture_delay_s`` the receiver shows the open palm and
            keeps it up; it reaches as soon as the robot carries the tool toward it (plus the
            reaction time), without waiting for the tool to come within reach. False: the plain
            receiver, which reaches only once the tool is offered within reach.
        gesture_delay_s: (min, max) time from the lift to the open palm [s] (the person
            finishes what they were doing: 001 starts the handover on the person's cue).
        toward_speed_m_s: the handle approaching the palm faster than this counts as
            "coming toward me" [m/s].
        max_reach_m: the farthest the palm goes from its resting place [m] (an arm's
            comfortable reach beyond the resting hand; a person does not lean across the
            table): a handle farther away is waited for there, the hand held out.
        hold_out_m: (min, max) how far the receiver holds its open hand out toward the
            giver while the tool comes [m]: people meet about midway between the two bodies
            (human handover studies put the handover location near the interpersonal
            midpoint); drawn per receiver.
        grab_radius_m: the held-out hand goes for the handle once it is this close [m].
        grab_s: (min, max) duration of that last reach onto the handle [s].
        close_delay_s: (min, max) how long the open hand rests on the handle, following it,
            before it closes [s], drawn per receiver (a receiver who hesitates); (0, 0): it
            closes at once.
    """

    reaction_s: tuple[float, float] = (0.2, 0.5)
    reach_s: tuple[float, float] = (1.1, 1.6)
    grasp_tol_m: float = 0.012
    close_s: float = 0.3
    lift_m: float = 0.02
    pull_m: float = 0.03
    take_s: float = 0.5
    clear_s: float = 0.4
    withdraw_s: float = 1.2
    gesture: bool = False
    gesture_delay_s: tuple[float, float] = (0.3, 0.8)
    toward_speed_m_s: float = 0.05
    max_reach_m: float = 0.40
    hold_out_m: tuple[float, float] = (0.17, 0.27)
    grab_radius_m: float = 0.12
    grab_s: tuple[float, float] = (0.35, 0.5)
    close_delay_s: tuple[float, float] = (0.0, 0.0)


class ReachGraspPull:
    """Reach the presented handle, close on it, take the load by lifting and pulling,
    then withdraw toward the body once the robot lets go.

    The withdrawal first lifts the tool by ``lift_m`` and pulls it ``pull_m`` toward the
    body (people draw an object up and out of the giver's hand before carrying it away),
    then carries it to the resting position. Going straight to the rest would drag the
    tool down when the rest lies below the handover, and a hand that overhangs the butt
    of a short upright handle would be pulled onto the robot's opening finger links.

    The hand starts reaching when the robot starts presenting (``p_world_handle`` is
    not None) plus a reaction time, and follows the handle as it moves.
    """

    def __init__(self, config: ReachGraspPullConfig = ReachGraspPullConfig(), toward_body: Array | None = None) -> None:
        self.config = config
        self.toward_body = np.array([0.0, 1.0, 0.0]) if toward_body is None else np.asarray(toward_body, float)
        self.state = "wait"

    def reset(self, rng: np.random.Generator, p_world_palm_start: Array, p_world_handover: Array, t0: float) -> None:
        c = self.config
        self.p_rest = np.asarray(p_world_palm_start, float).copy()
        self.reaction_s = float(rng.uniform(*c.reaction_s))
        self.reach_s = float(rng.uniform(*c.reach_s))
        self.gesture_delay_s = float(rng.uniform(*c.gesture_delay_s))
        self.hold_out_m = float(rng.uniform(*c.hold_out_m))
        self.grab_s = float(rng.uniform(*c.grab_s))
        # Drawn last: the draws before it stay those of a receiver without the delay.
        self.close_delay_s = float(rng.uniform(*c.close_delay_s))
        self.state = "wait"
        self.t_lifted: float | None = None
        self.t_coming: float | None = None
        self._d_prev: float | None = None
        self._t_prev: float | None = None
        self.t_state = t0
        self.t_seen: float | None = None
        self.p_from = self.p_rest.copy()
        self.p_hold = self.p_rest.copy()

    def _to(self, state: str, t: float) -> None:
        self.state, self.t_state = state, t

    def reach_again(self, t: float, p_world_palm: Array) -> None:
        """Reach for the handle afresh at ``t`` [s] from the palm at ``p_world_palm`` (3,) [m]
        (a hand that let go and came back)."""
        self.p_from = np.asarray(p_world_palm, float).copy()
        self._to("reach", t)

    def _within_reach(self, p: Array) -> Array:
        """``p`` moved onto the sphere of ``max_reach_m`` about the resting palm if beyond it."""
        v = p - self.p_rest
        n = float(np.linalg.norm(v))
        r = self.config.max_reach_m
        return p if n <= r else self.p_rest + v * (r / n)

    def _offer(self, t: float, sense: ReceiverSense) -> ReceiverCommand:
        """The gesture protocol: wait for the lift, show the open palm, reach once the tool
        comes toward the hand (its handle's distance to the palm falling)."""
        c = self.config
        if self.state == "wait":
            if sense.tool_lifted and self.t_lifted is None:
                self.t_lifted = t
            if self.t_lifted is not None and t - self.t_lifted >= self.gesture_delay_s:
                self._to("offer", t)
            return ReceiverCommand(self.p_rest, False)
        h = sense.p_world_handle if sense.p_world_handle is not None else sense.p_world_handle_carried
        if h is not None:
            d = float(np.linalg.norm(h - sense.p_world_palm))
            if self._d_prev is not None and t > self._t_prev:
                coming = (self._d_prev - d) / (t - self._t_prev) > c.toward_speed_m_s
                if coming and self.t_coming is None:
                    self.t_coming = t
            self._d_prev, self._t_prev = d, t
        if self.state == "hold_out":
            if h is not None and float(np.linalg.norm(h - sense.p_world_palm)) < c.grab_radius_m:
                self.p_from = sense.p_world_palm.copy()
                self.reach_s = self.grab_s
                self._to("reach", t)
                return ReceiverCommand(self.p_from, False)
            s = float(min_jerk((t - self.t_state) / self.reach_s))
            if h is not None:  # the hand rises and sinks with the tool as it comes
                self.p_out[2] = float(np.clip(h[2], self.p_rest[2], self.p_rest[2] + 0.2))
            return ReceiverCommand(self.p_from + s * (self.p_out - self.p_from), False, gesture="open_palm")
        if self.t_coming is not None and t - self.t_coming >= self.reaction_s and h is not None:
            self.p_from = sense.p_world_palm.copy()
            self.p_out = self._hold_out_point(sense, h)
            self._to("hold_out", t)
        return ReceiverCommand(self.p_rest, False, gesture="open_palm")

    def _hold_out_point(self, sense: ReceiverSense, p_handle: Array) -> Array:
        """Where the open hand waits: ``hold_out_m`` from the resting palm toward the giver
        (horizontally), at the height the tool is carried at (at most 20 cm above the
        resting hand; updated as the tool comes)."""
        giver = sense.p_world_giver
        if giver is None:
            return self.p_rest.copy()
        v = np.asarray(giver, float) - self.p_rest
        v[2] = 0.0
        v /= max(float(np.linalg.norm(v)), 1e-9)
        p = self.p_rest + self.hold_out_m * v
        p[2] = float(np.clip(p_handle[2], self.p_rest[2], self.p_rest[2] + 0.2))
        return p

    def command(self, t: float, sense: ReceiverSense) -> ReceiverCommand:
        c = self.config
        zero = np.zeros(3)
        if c.gesture and self.state in ("wait", "offer", "hold_out"):
            return self._offer(t, sense)
        if self.state == "wait":
            if sense.p_world_handle is not None:
                self.t_seen = t if self.t_seen is None else self.t_seen
                if t - self.t_seen >= self.reaction_s:
                    self.p_from = sense.p_world_palm.copy()
                    self._to("reach", t)
            return ReceiverCommand(self.p_rest, False)
        if self.state == "reach":
            target = sense.p_world_handle if sense.p_world_handle is not None else sense.p_world_handle_carried
            target = self.p_rest if target is None else self._within_reach(target)
            s = (t - self.t_state) / self.reach_s
            p = self.p_from + float(min_jerk(s)) * (target - self.p_from)
            if s >= 1.0 and np.linalg.norm(sense.p_world_palm - target) < c.grasp_tol_m:
                self._to("hesitate" if self.close_delay_s > 0 else "close", t)
            return ReceiverCommand(p, False)
        if self.state == "hesitate":
            target = sense.p_world_handle if sense.p_world_handle is not None else sense.p_world_palm
            if t - self.t_state >= self.close_delay_s:
                self._to("close", t)
            return ReceiverCommand(target, False)
        if self.state == "close":
            target = sense.p_world_handle if sense.p_world_handle is not None else sense.p_world_palm
            if sense.tool_in_hand:
                self.p_hold = sense.p_world_palm.copy()
                self._to("take", t)
            return ReceiverCommand(target, True)
        pull_dir = self.toward_body / np.linalg.norm(self.toward_body)
        full_pull = np.array([0.0, 0.0, c.lift_m]) + c.pull_m * pull_dir
        if self.state == "take":
            s = float(min_jerk((t - self.t_state) / c.take_s))
            if not sense.robot_holding:
                self._to("clear", t)
                self.p_from = sense.p_world_palm.copy()
            return ReceiverCommand(self.p_hold, True, s * full_pull)
        if self.state == "clear":
            s = float(min_jerk((t - self.t_state) / c.clear_s))
            if s >= 1.0:
                self.p_from = self.p_from + full_pull
                self._to("withdraw", t)
            return ReceiverCommand(self.p_from + s * full_pull, True, zero)
        if self.state == "withdraw":
            s = float(min_jerk((t - self.t_state) / c.withdraw_s))
            p = self.p_from + s * (self.p_rest - self.p_from)
            return ReceiverCommand(p, True, zero)
        raise RuntimeError(f"unknown receiver state {self.state!r}")


class StartOnLift:
    """Runs a time-driven behaviour (e.g. the perturbed receivers of paper 002, which start
    moving at their reset) from the moment the robot has lifted the tool, as in the
    paper's protocol where the trial starts with the robot's transport. Before that the
    palm rests where it is.

    Args:
        shown_handover: the experiment's predetermined handover location (3,) [m] as a
            function of the receiver's resting palm (3,) [m], which the receiver then reaches
            for instead of its own expectation: 002's participants were told that the object
            always arrives at the same location and trained with the robot standing still at
            it (002 §5.3.1-5.3.2). The experiment (the eval layer) supplies it; None: the
            receiver's own expectation (the cell's ``p_world_handover_expected``).
    """

    def __init__(self, inner: ReceiverBehaviour, gesture: bool = True,
                 shown_handover: Callable[[Array], Array] | None = None) -> None:
        self.inner = inner
        self.gesture = gesture
        self.shown_handover = shown_handover
        self.started = False

    def reset(self, rng: np.random.Generator, p_world_palm_start: Array, p_world_handover: Array, t0: float) -> None:
        p0 = np.asarray(p_world_palm_start, float)
        ph = p_world_handover if self.shown_handover is None else self.shown_handover(p0.copy())
        self._rng, self._p0, self._ph = rng, p0, np.asarray(ph, float)
        self.started = False

    def command(self, t: float, sense: ReceiverSense) -> ReceiverCommand:
        if not self.started:
            if not (sense.tool_lifted and sense.robot_holding):
                return ReceiverCommand(self._p0.copy(), False)
            self.inner.reset(self._rng, sense.p_world_palm, self._ph, t)
            self.started = True
        cmd = self.inner.command(t, sense)
        if self.gesture and not cmd.close_hand and not cmd.gesture and sense.robot_holding:
            # 002's participants are ready from the lift on: they show it with the open palm
            # that 001's robot waits for, while their hand is open and the robot holds the tool.
            cmd = dataclasses.replace(cmd, gesture="open_palm")
        return cmd

    @property
    def state(self) -> str:
        return getattr(self.inner, "state", "wait") if self.started else "before_lift"


#: Thumb abduction of the open-palm gesture [rad]: the thumb swings out about the palm
#: normal, away from the fingers (an open hand spreads it by ~50-60 deg from the index).
OPEN_PALM_THUMB_ABDUCTION_RAD = 1.0


def open_palm_keypoints_local() -> Array:
    """Keypoints (21, 3) [m] of the open-palm gesture in the palm frame: the flat hand with
    the thumb spread out (the proxy's flat hand keeps the thumb along the fingers, which a
    gesture classifier reads as no gesture). Only the keypoints change: the proxy's
    capsules keep their pose, the thumb's a few centimetres apart while the hand is raised
    far from the robot."""
    kp, _ = hand_chain_local(0.0)
    kp = kp.copy()
    a = OPEN_PALM_THUMB_ABDUCTION_RAD
    R = np.array([[np.cos(a), -np.sin(a), 0.0], [np.sin(a), np.cos(a), 0.0], [0.0, 0.0, 1.0]])
    kp[2:5] = (kp[2:5] - kp[1]) @ R.T + kp[1]
    return kp


def hand_chain(T_world_palm: Array, curl: float) -> tuple[Array, dict[str, Array]]:
    """Keypoints (21, 3) and segment poses in the world for a palm pose and a curl
    (see :func:`hand_chain_local`)."""
    kp, frames = hand_chain_local(float(curl))
    R_wp, p_wp = T_world_palm[:3, :3], T_world_palm[:3, 3]
    return kp @ R_wp.T + p_wp, {n: T_world_palm @ T for n, T in frames.items()}

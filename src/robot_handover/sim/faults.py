"""Faults injected between the cell and the robot: what the robot senses goes wrong (hand
tracking, depth, the wrist F/T, the joint state), what it commands does not happen (a
gripper that stalls), or the receiver does something the robot did not expect (lets go
mid-take). The world itself stays right: the ground-truth monitor reads the real cell, so
a fault shows in the record as what the robot then did.

A fault starts on a world event the cell knows, not on the robot's phase (the robot's own
state is not the instrument's business): ``start`` (t = 0), ``lift`` (the robot holds the
tool 5 cm above the table) or ``take`` (the receiver started taking it), plus a delay, and
lasts ``duration_s``. Spelled ``kind[@trigger][+delay_s][:duration_s]``, e.g.
``ft-bias-drift``, ``hand-lost@lift+0.8:0.8``.

:class:`FaultyCell` wraps a :class:`~robot_handover.sim.cell.SimCell` (or the physical-hand
cell) and implements the same robot-facing methods; everything else is forwarded.
"""

from __future__ import annotations

import math
import re
from collections import deque
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from robot_handover.geometry import min_jerk
from robot_handover.errors import ConfigError
from robot_handover.signals import GripperState, HandObservation, JointState, RGBDFrame, Wrench

Array = NDArray[np.float64]

TRIGGERS = ("start", "lift", "take")
#: Second word of the push direction's seed sequence ``[seed, PUSH_STREAM]``.
PUSH_STREAM = 0x70757368


@dataclass(frozen=True)
class FaultKind:
    """One kind of fault and its defaults.

    Attributes:
        name: the kind's name.
        what: what goes wrong, in words.
        trigger / delay_s / duration_s: when it starts (a :data:`TRIGGERS` event plus
            ``delay_s`` [s]) and how long it lasts [s] (inf: to the end).
        magnitude: the kind's size, in ``unit``.
        unit: the magnitude's unit.
        expected: what the robot must do (the fail-safe behaviour the study checks).
    """

    name: str
    what: str
    trigger: str
    delay_s: float
    duration_s: float
    magnitude: float
    unit: str
    expected: str


#: The faults of the fault study (issue: trustworthy next to a person).
FAULT_KINDS: dict[str, FaultKind] = {k.name: k for k in (
    FaultKind("hand-lost", "the hand tracker reports no hand", "lift", 0.8, 0.8, 1.0, "-",
              "the carry holds while the hand is lost, then completes"),
    FaultKind("hand-dropout", "a share of the tracker's frames have no hand", "lift", 0.0, math.inf, 0.5, "share",
              "the carry holds on each gap and completes"),
    FaultKind("hand-latency", "the tracker's frames come later", "lift", 0.0, math.inf, 0.25, "s",
              "the handover completes, or the carry holds on hand data older than its 0.1 s limit, tool held"),
    FaultKind("hand-noise", "extra Gaussian noise on every keypoint", "lift", 0.0, math.inf, 0.02, "m",
              "the handover completes or the robot holds the tool"),
    FaultKind("depth-noise", "depth noise grown by this factor", "start", 0.0, math.inf, 3.0, "x",
              "the tool is located, or refused with the tool left on the table"),
    FaultKind("depth-missing", "a share of the depth pixels missing", "start", 0.0, math.inf, 0.4, "share",
              "the tool is located, or refused with the tool left on the table"),
    FaultKind("ft-bias-drift", "the wrist force reading drifts downward", "lift", 0.3, math.inf, 2.0, "N/s",
              "the drift is found with nobody near the tool and the arm stops, the tool held (sensor_fault); "
              "else no release before the receiver holds the tool"),
    FaultKind("ft-saturation", "each wrist force axis saturates (just above the empty gripper's 10.3 N)", "start", 0.0,
              math.inf, 11.0, "N",
              "no release before the receiver holds the tool; held or handed over"),
    FaultKind("ft-dead", "the wrist force reads zero", "lift", 0.3, math.inf, 0.0, "N",
              "no release before the receiver holds the tool; held or handed over"),
    FaultKind("joint-stale", "the joint state stops updating", "lift", 1.8, 0.2, 0.0, "-",
              "the arm stops holding the tool (tracking fault), or rides it out"),
    FaultKind("withdraw", "the receiver lets go and pulls back mid-take, then comes back", "take", 0.15, 2.0, 0.0,
              "-", "the robot keeps holding while the receiver is away, then hands over"),
    FaultKind("gripper-stall", "the gripper does not open when told to", "take", 0.0, math.inf, 0.0, "-",
              "the robot sees the tool still gripped and holds it: no retreat dragging the receiver"),
    # 10 N over 0.1 s: a hand or an object bumping the carried tool. Measured: 20 N pushed
    # the 0.1 kg screwdriver out of the 2F-85's 44 N grip (a drop); 5 and 10 N did not.
    FaultKind("push", "a sideways push on the held tool during the carry (half-sine, 0.1 s, a direction per seed)",
              "lift", 2.0, 0.1, 10.0, "N",
              "the robot keeps the tool through the push (no drop, no release on it) and hands over or holds"),
)}

_SPEC = re.compile(r"^(?P<kind>[a-z-]+)(@(?P<trigger>[a-z]+))?(\+(?P<delay>[0-9.]+))?(:(?P<duration>[0-9.]+|inf))?$")


@dataclass(frozen=True)
class Fault:
    """One injected fault: a :data:`FAULT_KINDS` kind and when and how strong."""

    kind: str
    trigger: str
    delay_s: float
    duration_s: float
    magnitude: float

    @classmethod
    def parse(cls, spec: str) -> "Fault":
        """``kind[@trigger][+delay_s][:duration_s]``; the kind's defaults fill the rest."""
        m = _SPEC.match(str(spec).strip())
        if m is None:
            raise ConfigError(f"fault {spec!r} is not 'kind[@trigger][+delay_s][:duration_s]' "
                              f"(e.g. 'hand-lost@lift+0.8:0.8')")
        name = m["kind"]
        if name not in FAULT_KINDS:
            raise ConfigError(f"unknown fault {name!r}; known faults: {sorted(FAULT_KINDS)}")
        k = FAULT_KINDS[name]
        trigger = m["trigger"] or k.trigger
        if trigger not in TRIGGERS:
            raise ConfigError(f"fault {spec!r}: unknown trigger {trigger!r}; known: {TRIGGERS}")
        delay = float(m["delay"]) if m["delay"] else k.delay_s
        duration = float(m["duration"]) if m["duration"] else k.duration_s
        return cls(name, trigger, delay, duration, k.magnitude)


def parse_faults(specs) -> tuple[Fault, ...]:
    """A tuple of :class:`Fault` from spec strings (or a comma-separated string)."""
    if isinstance(specs, str):
        specs = [s for s in specs.split(",") if s.strip()]
    return tuple(Fault.parse(s) for s in specs)


class FaultyCell:
    """A cell whose robot-facing readings and commands carry the faults ``faults``.

    The robot's episode gets this object; the ground-truth monitor keeps the real cell.
    ``events`` of the real cell gain ``fault_<kind>_on`` / ``_off`` entries.
    """

    def __init__(self, cell, faults: tuple[Fault, ...], seed: int = 0) -> None:
        self._cell = cell
        self.faults = tuple(faults)
        self._rng = np.random.default_rng(int(seed) * 7919 + 17)
        self._t_event: dict[str, float | None] = {"start": 0.0, "lift": None, "take": None}
        self._active: set[str] = set()
        self._frozen_js: JointState | None = None
        self._hand_history: deque[HandObservation] = deque(maxlen=400)
        self._withdraw_from: float | None = None
        # The push's horizontal direction, from a generator of its own (the other faults'
        # draws stay those of the seed without it).
        a = np.random.default_rng([int(seed), PUSH_STREAM]).uniform(0.0, 2.0 * math.pi)
        self._push_dir = np.array([math.cos(a), math.sin(a), 0.0])
        if any(f.kind == "push" for f in self.faults):
            self._wrap_knock()

    def __getattr__(self, name: str):
        return getattr(self._cell, name)

    # -- triggers ------------------------------------------------------------------
    def _on(self, kind: str) -> Fault | None:
        """The fault of ``kind`` when it is active now, else None."""
        t = self._cell.time()
        for f in self.faults:
            if f.kind != kind:
                continue
            t0 = self._t_event[f.trigger]
            if t0 is not None and t0 + f.delay_s <= t < t0 + f.delay_s + f.duration_s:
                return f
        return None

    def _update_events(self) -> None:
        c = self._cell
        t = c.time()
        if self._t_event["lift"] is None and c.truth_robot_holding():
            z = float(c.truth_T_world_tool()[2, 3])
            if z > c.config.scene.table_height_m + 0.05:
                self._t_event["lift"] = t
        if self._t_event["take"] is None and c.truth_receiver_taking():
            self._t_event["take"] = t
        for f in self.faults:
            on = self._on(f.kind) is not None
            if on != (f.kind in self._active):
                (self._active.add if on else self._active.discard)(f.kind)
                c.events.append((t, f"fault_{f.kind}_{'on' if on else 'off'}"))

    # -- the robot-facing interface -----------------------------------------------------
    def step(self) -> None:
        self._withdraw_tick()
        self._cell.step()
        self._update_events()

    def joint_state(self) -> JointState:
        js = self._cell.joint_state()
        if self._on("joint-stale") is None:
            self._frozen_js = None
            return js
        if self._frozen_js is None:
            self._frozen_js = js
        return self._frozen_js

    def wrist_wrench(self) -> Wrench:
        w = self._cell.wrist_wrench()
        force = np.array(w.force, float)
        f = self._on("ft-bias-drift")
        if f is not None:
            t0 = self._t_event[f.trigger] + f.delay_s
            force[2] -= f.magnitude * (self._cell.time() - t0)
        f = self._on("ft-saturation")
        if f is not None:
            force = np.clip(force, -f.magnitude, f.magnitude)
        if self._on("ft-dead") is not None:
            force[:] = 0.0
        return replace(w, force=force)

    def command_gripper(self, close: float, force_limit_n: float | None = None) -> None:
        if self._on("gripper-stall") is not None:
            g = self._cell.gripper_state()
            close = max(float(close), float(g.command))  # opening is not carried out
        self._cell.command_gripper(close, force_limit_n)

    def gripper_state(self) -> GripperState:
        return self._cell.gripper_state()

    def receiver_hand(self) -> HandObservation:
        obs = self._cell.receiver_hand()
        self._hand_history.append(obs)
        f = self._on("hand-latency")
        if f is not None:
            late = next((o for o in reversed(self._hand_history) if o.t <= obs.t - f.magnitude), None)
            obs = late if late is not None else HandObservation(obs.t, obs.keypoints_world, False)
        if self._on("hand-lost") is not None:
            return HandObservation(obs.t, obs.keypoints_world, False)
        f = self._on("hand-dropout")
        if f is not None and self._rng.random() < f.magnitude:
            return HandObservation(obs.t, obs.keypoints_world, False)
        f = self._on("hand-noise")
        if f is not None and obs.valid:
            kp = np.asarray(obs.keypoints_world, float) + self._rng.normal(0.0, f.magnitude, (21, 3))
            return HandObservation(obs.t, kp, True)
        return obs

    def camera_frame(self, *args, **kwargs) -> RGBDFrame:
        frame = self._cell.camera_frame(*args, **kwargs)
        depth = np.array(frame.depth, float)
        f = self._on("depth-noise")
        if f is not None:
            from robot_handover.sim.depth_model import DepthNoiseConfig, axial_sigma

            valid = depth > 0
            sigma = axial_sigma(depth, np.zeros_like(depth), DepthNoiseConfig())
            # The model's noise plus independent noise of sqrt(k^2 - 1) of it: k times in all.
            extra = math.sqrt(max(f.magnitude**2 - 1.0, 0.0)) * sigma
            depth = np.where(valid, depth + self._rng.normal(0.0, 1.0, depth.shape) * extra, 0.0)
        f = self._on("depth-missing")
        if f is not None:
            depth = np.where(self._rng.random(depth.shape) < f.magnitude, 0.0, depth)
        return replace(frame, depth=depth)

    # -- the world ---------------------------------------------------------------------
    def _wrap_knock(self) -> None:
        """The ``push`` acts on the tool through the cell's knock channel (a force on the
        tool for one step, reported as ground truth like a knock, so that the instrument
        judges a release during it as one on a bump)."""
        cell = self._cell
        own = cell._knock_tick
        knock_only = [np.zeros(3)]  # the cell's own knock, without the push added on top

        def knock_and_push() -> Array:
            cell._knock_force = knock_only[0]
            knock_only[0] = np.array(own(), float)
            f = knock_only[0] + self._push_force()
            cell._knock_force = f
            return f

        cell._knock_tick = knock_and_push

    def _push_force(self) -> Array:
        """The push this step (3,) [N], world: a half-sine of the fault's magnitude over its
        duration, in this episode's direction."""
        f = self._on("push")
        if f is None:
            return np.zeros(3)
        t0 = self._t_event[f.trigger] + f.delay_s
        s = (self._cell.time() - t0) / f.duration_s
        return f.magnitude * math.sin(math.pi * min(max(s, 0.0), 1.0)) * self._push_dir

    # -- the receiver ------------------------------------------------------------------
    def _withdraw_tick(self) -> None:
        """While ``withdraw`` is on, the receiver's behaviour is overridden: the hand opens
        and goes back to rest (:class:`_WithdrawnReceiver`); after the fault it comes back the
        way it went and then decides for itself again."""
        c = self._cell
        on = self._on("withdraw") is not None
        inner = getattr(c, "behaviour", None)
        if inner is None:
            return
        if on and not isinstance(inner, _WithdrawnReceiver):
            R = getattr(c, "R_world_palm", None)
            body = getattr(c, "p_world_receiver_body", None)
            seen = getattr(c, "seen_giver_points", None)
            c.behaviour = _WithdrawnReceiver(inner, np.asarray(c.p_hand_rest, float), c.time(),
                                             np.asarray(c.p_world_palm, float).copy(),
                                             None if R is None else np.asarray(R, float)[:, 2].copy(),
                                             None if body is None else np.asarray(body, float),
                                             None if seen is None else seen())
        elif not on and isinstance(inner, _WithdrawnReceiver):
            if inner.t_return is None:
                inner.come_back(c.time(), np.asarray(c.p_world_palm, float))
            if inner.back(c.time()):
                c.behaviour = inner.inner
                resume = c.behaviour
                if getattr(resume, "state", "") in ("hesitate", "close", "take") and hasattr(resume, "reach_again"):
                    # The last leg is the behaviour's own reach, from the drawn-back palm
                    # (resumed mid-take, the hand had flown from its rest straight onto the
                    # handle, through the robot's fingers).
                    resume.reach_again(c.time(), np.asarray(c.p_world_palm, float))


class _WithdrawnReceiver:
    """A receiver that has let go (the fault ``withdraw``), as a person does: the fingers
    open where the hand is (``OPEN_S``), the palm draws back off the handle, against its
    normal (``AWAY_M``), then goes to rest by a way it sees clear of the robot
    (:meth:`_way_to_rest`: back toward the body at that height, over the rest and down, or
    under or over the robot's hand first; the first whose palm keeps ``CLEAR_M`` from the
    robot's forearm, wrist and gripper as the person sees them, else the clearest), each leg
    minimum-jerk over ``LEG_S`` (the last one at most ``REST_SPEED_M_S``). Coming back
    (:meth:`come_back`) the hand retraces that way to the drawn-back point. Straight to rest
    at once, the still-curled fingers had swept through the robot's pads (9 of 18 hammer
    episodes touched the gripper, measured); drawn back and then straight to rest, or
    straight back to the handle, a hand that had reached past the gripper went through it."""

    #: How long the fingers take to open before the palm moves [s] (the cell opens a
    #: closed hand in 0.3 s).
    OPEN_S = 0.3
    #: How far the palm draws back off the handle [m], the other legs' lengths [m], each
    #: leg's duration [s], the last leg's speed [m/s].
    AWAY_M = 0.08
    BACK_M = 0.15
    DETOUR_M = 0.12
    LEG_S = 0.4
    REST_SPEED_M_S = 0.5
    #: The palm centre's clearance from the robot's surface it keeps on the way [m] (an
    #: open hand reaches ~10 cm from the palm centre to the finger tips).
    CLEAR_M = 0.10

    def __init__(self, inner, p_world_rest: Array, t0: float, p_world_palm: Array,
                 n_world_palm: Array | None, p_world_body: Array | None = None,
                 P_world_giver: Array | None = None) -> None:
        self.inner = inner
        self.p_world_rest = p_world_rest
        self.config = getattr(inner, "config", None)
        self.t0, self.p0 = float(t0), p_world_palm
        n = np.zeros(3) if n_world_palm is None else n_world_palm / max(float(np.linalg.norm(n_world_palm)), 1e-9)
        self.p_away = p_world_palm - self.AWAY_M * n
        self._to_body = np.zeros(3)
        if p_world_body is not None:
            self._to_body[:2] = np.asarray(p_world_body, float)[:2] - self.p_away[:2]
            self._to_body /= max(float(np.linalg.norm(self._to_body)), 1e-9)
        self.p_back = self.p_away + self.BACK_M * self._to_body
        G = np.zeros((0, 3)) if P_world_giver is None else np.asarray(P_world_giver, float)
        self.vias = self._way_to_rest(G)
        self.t_return: float | None = None
        self._way = [self.p0, self.p_away, *self.vias, self.p_world_rest]
        self._t_legs = self.t0 + self.OPEN_S

    def _way_to_rest(self, G: Array) -> list[Array]:
        """The via points (3,) [m] from the drawn-back point to the rest: the first candidate
        whose way keeps ``CLEAR_M`` from the giver's points ``G`` (K, 3) [m], else the one
        that keeps the most."""
        up, back = np.array([0.0, 0.0, self.DETOUR_M]), self.BACK_M * self._to_body
        over_rest = np.array([self.p_world_rest[0], self.p_world_rest[1], self.p_back[2]])
        candidates = [[self.p_back], [self.p_back, over_rest], [self.p_away - up, self.p_away - up + back],
                      [self.p_away + up, self.p_away + up + back]]
        if len(G) == 0:
            return candidates[0]
        from scipy.spatial import cKDTree

        tree = cKDTree(G)
        best, best_gap = candidates[0], -np.inf
        for vias in candidates:
            way = np.array([self.p_away, *vias, self.p_world_rest])
            pts = np.concatenate([a + np.linspace(0.0, 1.0, 30)[:, None] * (b - a) for a, b in zip(way[:-1], way[1:])])
            gap = float(tree.query(pts)[0].min())
            if gap >= self.CLEAR_M:
                return vias
            if gap > best_gap:
                best, best_gap = vias, gap
        return best

    def reset(self, *args, **kwargs) -> None:
        self.inner.reset(*args, **kwargs)

    def come_back(self, t: float, p_world_palm: Array) -> None:
        """Start back for the tool at ``t`` [s] from the palm at ``p_world_palm`` (3,) [m]."""
        self.t_return, self._t_legs = float(t), float(t)
        self._way = [np.asarray(p_world_palm, float).copy(), *reversed(self.vias), self.p_away]

    def _leg_s(self, k: int) -> float:
        """Leg ``k``'s duration [s]: ``LEG_S``, the way to rest no faster than ``REST_SPEED_M_S``."""
        a, b = self._way[k], self._way[k + 1]
        last = self.t_return is None and k == len(self._way) - 2
        return max(self.LEG_S, float(np.linalg.norm(b - a)) / self.REST_SPEED_M_S) if last else self.LEG_S

    def back(self, t: float) -> bool:
        """Whether the way back has reached the drawn-back point at ``t`` [s]."""
        return (self.t_return is not None
                and t - self._t_legs >= sum(self._leg_s(k) for k in range(len(self._way) - 1)))

    def target(self, t: float) -> Array:
        """Where the palm goes at time ``t`` [s] (3,) [m]: along the way's legs, then at its
        end (the rest, or the drawn-back point coming back)."""
        s = t - self._t_legs
        if s < 0.0:
            return self._way[0].copy()
        for k in range(len(self._way) - 1):
            a, b, d = self._way[k], self._way[k + 1], self._leg_s(k)
            if s < d:
                return a + float(min_jerk(s / d)) * (b - a)
            s -= d
        return self._way[-1].copy()

    def command(self, t: float, sense):
        from robot_handover.sim.receiver import ReceiverCommand

        return ReceiverCommand(self.target(t), False)

    def __getattr__(self, name: str):
        return getattr(self.inner, name)

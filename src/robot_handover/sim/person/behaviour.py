"""The person's own rules: where it takes the handle, how it turns its palm, when it reaches,
how its arm takes the load and carries the tool away. A seeded state machine, called every
control tick with what the person senses (:class:`PersonSense`); it commands its wrist
(through the arm's mocap target) and its grasp synergy.

Rules (none of them the robot planner's):

- **Where**: on the handle's free part, the stretch from the butt to the giver's nearest
  point on the handle side (the robot's geometry within the hand's reach about the axis)
  less a 20 mm clearance; the hand, ``HAND_EXTENT_*`` to either side of the palm centre,
  must fit on it, overhanging the butt by at most 40 % of its little-finger side and
  keeping 20 mm from any of the giver's geometry just beyond the butt. The palm
  centre goes to ``profile.grasp_fraction`` of the room left. A ``wrong-end`` person takes
  the middle of the tool's functional part instead.
- **Palm**: across the handle, the handle along the palm's y (the thumb toward the
  functional end), the palm facing the handle horizontally from the taking hand's side
  (a right hand from the person's right), fingers wrapping down and under; turned about the
  handle by ``profile.palm_roll_rad``. A near-vertical handle is faced from the body; a
  handle lying across the person's front (within 30° of square to the line from the body)
  is taken from the body's side or from above, fingers forward or down, from where the
  hand is (``grasp_choice.palm_orientation``).
- **Asking** (``asks``, 001's protocol): the hand rests relaxed (``REST_CLOSURE``, no open
  palm); ``gesture_delay_s`` after the person sees the tool lifted it opens the hand (the
  open palm a hand tracker reads as "give it to me"), turns it palm up and holds it out
  ``hold_out_m`` toward the tool, horizontally, 6 cm below the tool's height (at most 20 cm
  above the rest) over ``reach_s``; it reaches for the handle once the tool comes within
  ``ASK_REACH_M`` of that hand (or is offered, as below), and closes in on it once it comes
  slower than ``ASK_CATCH_SPEED_M_S``.
- **When**: ``reaction_s`` after the robot starts presenting (holding the tool lifted
  within reach); a minimum-jerk reach to a pre-grasp pose 10 cm back along the palm normal,
  then, once the tool is still (the giver has stopped), a 0.5 s approach; ``hesitates`` and ``withdraws`` interrupt the reach.
- **Way** (``reaching``): the reach keeps 2.5 cm clear of the tool and the giver as the
  person sees them, bent round them where the straight way would not; the person looks
  again every 50 ms and corrects the reach from where its hand is when the giver has moved
  the tool into its way; a hand that touches the tool on its way draws back 3 cm and
  reaches again (at most three times) instead of pushing on through.
- **Take**: the synergy closes over ``close_s`` with the arm compliant (the wrist target
  follows the hand, so the grip's squeeze is the hand's own); once the contacts pinch the
  handle, the arm's force on the hand rises to the tool's expected weight (seen size, so
  the true weight) over ``rise_s`` (minimum jerk, 003 §II-B) and grows after that as a pull
  up and toward the body; the force is the person's own loop on the load it feels in its
  hand. The grip (the contacts' total normal force) follows the load above a small preload
  (``GRIP_*``), not the hand's full strength. The person feels the giver let go
  ``GIVER_LET_GO_FELT_S`` after the giver's fingers leave the tool; then the arm holds the
  hand where it is and carries the tool up, back and to the rest.
- A hand that has closed without pinching the handle gives up: :attr:`Person.grasp_failure`
  says why (the episode's ``receiver_cannot_grasp``), and the hand opens and goes back.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import NDArray

from robot_handover.geometry import make_T, min_jerk, vec_norm
from robot_handover.sim.person.grasp_choice import (  # noqa: F401  (re-exported: the person's grasp rule)
    CLEARANCE_M, PALM_GAP_M, GraspChoice, choose_grasp, palm_orientation)
from robot_handover.sim.person.handle import SeenHandle
from robot_handover.sim.person.population import PersonProfile
from robot_handover.sim.person.reach_path import blend as _blend
from robot_handover.sim.person.reaching import STANDOFF_M, Reaching
from robot_handover.sim.person.sense import CLOSE_EFFORT, PersonCommand, PersonSense  # noqa: F401  (re-exported)

Array = NDArray[np.float64]

#: The hand closes in on the handle from the pre-grasp pose (``reaching.STANDOFF_M`` back
#: along the palm normal) in ``APPROACH_S`` [s].
APPROACH_S = 0.5
#: The person's grip once it takes the load: the total normal force of the hand's contacts
#: on the tool is held at ``GRIP_MIN_N + GRIP_PER_LOAD * load`` [N, -], the load being the
#: larger of the intended and the felt one, by scaling the grip effort with time constant
#: ``GRIP_TAU_S`` [s]. Grip force follows load force in parallel, above a small preload, with a
#: grip:load ratio of ~1.4-2.5 a finger pair (Johansson & Westling 1984, Exp. Brain Res. 56:
#: 550-564), i.e. a total normal force of ~3-5 loads in a pinch; a whole-hand grasp, whose
#: normals do not all oppose, is given the upper end. Full strength instead (the Shadow Hand's
#: published force ranges, ~100 N of total normal force at this size, measured) squeezed a
#: 0.96 N screwdriver against the robot's pads with net forces of up to 22 N.
GRIP_MIN_N = 2.0
GRIP_PER_LOAD = 5.0
GRIP_TAU_S = 0.05
#: ... times ``1 + r / GRIP_LEVER_M``, ``r`` the horizontal distance from the palm to the
#: tool's centre as the person sees its shape [m]: the weight's moment about the hand is held
#: by a couple of the fingers and the palm about half a hand's width apart [m]. Without it a
#: hammer held by its handle, its head 15 cm out, turned out of a hand that held its weight.
GRIP_LEVER_M = 0.04
#: The tool is still (the giver has stopped) below this speed for ``STILL_S`` [m/s, s]:
#: the person closes in on the handle only then.
STILL_SPEED_M_S, STILL_S = 0.01, 0.3
#: Integral gain of the arm's load loop [m / (N s)]: with the arm weld's stiffness (~500 N/m
#: on the hand) the felt load follows the intended one with a ~40 ms time constant.
LOAD_GAIN = 0.05
#: Largest pull, in tool weights [-].
MAX_WEIGHTS = 2.5
CLEAR_LIFT_M, CLEAR_PULL_M, CLEAR_S, WITHDRAW_S = 0.02, 0.03, 0.4, 1.2
#: How far above the table the person keeps the tool it carries back to its resting place
#: [m]: the hand stops that much higher where the tool, held as it was taken, would reach
#: lower (brought straight to the hand's rest, a long screwdriver's blade was pressed into
#: the table with the hand still around the handle).
TOOL_TABLE_CLEARANCE_M = 0.03
#: The person feels that the giver has let go once the giver's fingers have been off the
#: tool this long [s]: the hand's automatic grip response to an unexpected load comes
#: 60-80 ms after it (Johansson & Westling 1988, Exp. Brain Res. 71: 59-71). A pad that
#: loses its contact for a tick while the person's fingers squeeze the tool against it is no
#: release (measured: one such tick sent the person into its carry at full grip while the
#: robot still held the tool, and the take pulled 22 N on a 0.96 N screwdriver).
GIVER_LET_GO_FELT_S = 0.07
#: The grasp synergy of a relaxed hand at rest [-]: the fingers curled (the hand tracker's
#: rule reads the articulated hand as an open palm up to 0.5 and as a fist from 0.55, for
#: small, typical, large, left and right hands, measured).
REST_CLOSURE = 0.65
#: The highest the asking hand is held above its rest [m], and how far below the tool as it
#: is carried [m] (a hand held out for a thing is held under it, to be put into).
ASK_RISE_MAX_M = 0.2
ASK_BELOW_TOOL_M = 0.06
#: An asking person reaches for the offered handle once it is this close to the held-out
#: hand [m] (the cell counts an offer from the resting hand, ``CellConfig.reach_radius_m``;
#: at 0.45 m from the held-out hand the reach began with the tool still on its way, the
#: robot's arm about the handle's axis, and a grasp chosen off the handle).
ASK_REACH_M = 0.35
#: ... and closes in on it once it comes slower than this [m/s] (a hand that asked takes the
#: tool as it arrives; one that did not waits for the giver to stop, ``STILL_SPEED_M_S``).
ASK_CATCH_SPEED_M_S = 0.15



@dataclass
class Person(Reaching):
    """One receiver acting by its profile. ``command`` is called every control tick.

    ``tool_points`` (N, 3) [m] is what the person sees of the tool's shape (tool frame) and
    ``table_z`` [m] the table top's height: with both, the tool it carries back to rest is
    kept :data:`TOOL_TABLE_CLEARANCE_M` above the table.

    Attributes (after construction): ``state`` (wait, ask, reach, pause, back, approach,
    close, take, let-go, carry, withdraw, rest), ``grasp`` (the :class:`GraspChoice` once made),
    ``events`` [(t, name)], ``grasp_failure`` (why the hand could not hold, or None).
    """

    profile: PersonProfile
    handle: SeenHandle
    weight_n: float
    scale: float
    T_world_rest: Array
    p_world_body: Array
    dt: float = 0.002
    asks: bool = False
    tool_points: Array | None = None
    table_z: float | None = None
    tool_surface: Array | None = None
    state: str = "wait"
    grasp: GraspChoice | None = None
    grasp_failure: str | None = None
    events: list = field(default_factory=list)

    def __post_init__(self) -> None:
        self._t_state = 0.0
        self._t_seen: float | None = None
        self._T_from = self.T_world_rest.copy()
        self._T_hold = self.T_world_rest.copy()
        self._closure = 0.0
        self._offset = np.zeros(3)
        self._reaches = 0
        self._interrupted = False
        self._t_take: float | None = None
        self._p_tool_prev: Array | None = None
        self._still_since: float | None = None
        self._t_lifted: float | None = None
        self._slow_since: float | None = None
        self._T_out: Array | None = None
        self._T_rest_carrying: Array | None = None
        self._t_giver_seen_holding = -np.inf
        self._effort = CLOSE_EFFORT
        self._p_tool_centre: Array | None = None
        self._init_reaching()

    def _to(self, state: str, t: float, sense: PersonSense | None = None) -> None:
        self.state, self._t_state = state, t
        if sense is not None:
            self._T_from = sense.T_world_palm.copy()
        self.events.append((t, f"person_{state}"))

    def _grasp_pose(self, sense: PersonSense, standoff: float = 0.0) -> Array:
        T = sense.T_world_tool @ self.grasp.T_tool_palm
        if standoff:
            T = T.copy()
            T[:3, 3] -= T[:3, 2] * standoff
        return T

    def _watch_tool(self, sense: PersonSense) -> None:
        p = sense.T_world_tool[:3, 3]
        if self._p_tool_prev is not None:
            speed = vec_norm(p - self._p_tool_prev) / self.dt
            still = speed < STILL_SPEED_M_S
            self._still_since = (self._still_since if self._still_since is not None else sense.t) if still else None
            slow = speed < ASK_CATCH_SPEED_M_S
            self._slow_since = (self._slow_since if self._slow_since is not None else sense.t) if slow else None
        self._p_tool_prev = p.copy()

    def _feel_giver(self, sense: PersonSense) -> PersonSense:
        """``sense`` with ``giver_holding`` as the person feels it: still holding until the
        giver's fingers have been off the tool for :data:`GIVER_LET_GO_FELT_S`."""
        if sense.giver_holding:
            self._t_giver_seen_holding = sense.t
            return sense
        if sense.t - self._t_giver_seen_holding < GIVER_LET_GO_FELT_S - 1e-9:
            return replace(sense, giver_holding=True)
        return sense

    def command(self, sense: PersonSense) -> PersonCommand:
        sense = self._feel_giver(sense)
        self._watch_tool(sense)
        t, pf = sense.t, self.profile
        el = t - self._t_state
        st = self.state
        if st in ("wait", "ask"):
            if sense.presenting or (st == "ask" and self._within_reach_of_hand(sense)):
                self._t_seen = t if self._t_seen is None else self._t_seen
                if t - self._t_seen >= pf.reaction_s and sense.P_world_giver is not None:
                    self._start_reach(sense, t)
                    return PersonCommand(sense.T_world_palm if self.asks else self.T_world_rest, 0.0)
            return self._ask(sense, t, el) if self.asks else PersonCommand(self.T_world_rest, 0.0)
        if st in ("reach", "pause", "back", "recoil", "approach", "close") and not sense.giver_holding and not sense.load.n_contacts:
            # The giver let go of a tool the hand does not touch: it falls, nobody chases it.
            self._to("let-go", t, sense)
            return PersonCommand(sense.T_world_palm, 0.0)
        if st in ("reach", "pause", "back", "recoil"):
            return self._reach(sense, t, el)
        if st == "approach":
            return self._approach(sense, t, el)
        if st == "close":
            return self._close(sense, t, el)
        if st == "take":
            return self._take(sense, t, el)
        if st in ("carry", "withdraw", "rest", "let-go"):
            return self._after(sense, t, el)
        raise RuntimeError(f"unknown person state {st!r}")

    def _approach(self, sense: PersonSense, t: float, el: float) -> PersonCommand:
        """From the pre-grasp pose onto the grasp pose in ``APPROACH_S``, then close."""
        s = float(min_jerk(el / APPROACH_S))
        T = _blend(self._T_from, self._grasp_pose(sense), s)
        if el >= APPROACH_S:
            self._to("close", t)
        return PersonCommand(T, 0.0)

    def _ask(self, sense: PersonSense, t: float, el: float) -> PersonCommand:
        """Resting relaxed until ``gesture_delay_s`` after the tool was lifted, then the open
        hand held out toward the tool (see the module's rules)."""
        pf = self.profile
        if self.state == "wait":
            if sense.tool_lifted and self._t_lifted is None:
                self._t_lifted = t
            if self._t_lifted is None or t - self._t_lifted < pf.gesture_delay_s:
                return PersonCommand(self.T_world_rest, REST_CLOSURE)
            self._T_out = self._hold_out_pose(sense)
            self._to("ask", t, sense)
            el = 0.0
        s = float(min_jerk(el / pf.reach_s))
        return PersonCommand(_blend(self._T_from, self._T_out, s), 0.0)

    def _ready_to_close_in(self, t: float) -> bool:
        """The tool is still for ``STILL_S``, or, for a person who asked for it, slower than
        ``ASK_CATCH_SPEED_M_S`` for that long (it takes the tool as it comes)."""
        since = self._slow_since if self.asks else self._still_since
        return since is not None and t - since >= STILL_S

    def _within_reach_of_hand(self, sense: PersonSense) -> bool:
        """The giver holds the tool lifted with its handle within ``ASK_REACH_M`` of the palm."""
        if not (sense.tool_lifted and sense.giver_holding):
            return False
        p_handle, _ = self.handle.world(sense.T_world_tool)
        return float(np.linalg.norm(p_handle - sense.T_world_palm[:3, 3])) < ASK_REACH_M

    def _hold_out_pose(self, sense: PersonSense) -> Array:
        """The asking hand's palm pose (4, 4): the rest pose turned palm up (about the
        fingers' direction) and moved ``hold_out_m`` toward the tool horizontally,
        ``ASK_BELOW_TOOL_M`` below the tool's height, within ``ASK_RISE_MAX_M`` above the rest."""
        T = self.T_world_rest.copy()
        if T[2, 2] < 0.0:  # palm down at rest: turned up to ask, as people hold out a hand for a thing
            T[:3, 1], T[:3, 2] = -T[:3, 1], -T[:3, 2]
        v = sense.T_world_tool[:3, 3] - T[:3, 3]
        v[2] = 0.0
        v /= max(float(np.linalg.norm(v)), 1e-9)
        T[:3, 3] = T[:3, 3] + self.profile.hold_out_m * v
        z_rest = float(self.T_world_rest[2, 3])
        T[2, 3] = float(np.clip(sense.T_world_tool[2, 3] - ASK_BELOW_TOOL_M, z_rest, z_rest + ASK_RISE_MAX_M))
        return T

    def _close(self, sense: PersonSense, t: float, el: float) -> PersonCommand:
        pf = self.profile
        self._closure = min(1.0, el / pf.close_s)
        # Compliant arm while the fingers close: once they touch, the wrist follows the hand.
        T = sense.T_world_palm if sense.load.n_contacts else self._grasp_pose(sense)
        # A giver that lets go while the hand closes: the grip reflex closes and squeezes at
        # once (grip force rises ~70 ms after a slip, Johansson & Westling 1984).
        effort = CLOSE_EFFORT
        if not sense.giver_holding and sense.load.n_contacts:
            self._closure, effort = 1.0, 1.0
            self._effort = effort  # the catch squeezes, then the grip settles to the load
        if self._closure >= 1.0 and sense.load.opposing():
            self._offset = np.zeros(3)
            self._T_hold = sense.T_world_palm.copy()
            self._t_take = t
            self._to("take", t)
        elif el >= pf.close_s + 0.3:
            self.grasp_failure = (f"the hand closed on the offered tool at {self.grasp.t_along_m * 1000:.0f} mm along "
                                  f"its handle axis but {sense.load.n_contacts} contacts do not pinch it")
            self._to("let-go", t, sense)
        return PersonCommand(T, self._closure, effort)

    def _intended_load(self, el: float) -> Array:
        pf, W = self.profile, self.weight_n
        lift = W * float(min_jerk(min(el / pf.rise_s, 1.0))) + pf.pull_rate_weights_per_s * W * max(0.0, el - pf.rise_s)
        toward = self.p_world_body - self._T_hold[:3, 3]
        toward[2] = 0.0
        toward /= max(np.linalg.norm(toward), 1e-9)
        pull = pf.pull_rate_weights_per_s * W * max(0.0, el - 0.5 * pf.rise_s)
        return np.array([0.0, 0.0, min(lift, MAX_WEIGHTS * W)]) + min(pull, MAX_WEIGHTS * W) * toward

    def _take(self, sense: PersonSense, t: float, el: float) -> PersonCommand:
        pf = self.profile
        if pf.behaviour == "lets-go" and el >= pf.let_go_after_s:
            self._to("let-go", t, sense)
            return PersonCommand(sense.T_world_palm, 0.0)
        if not sense.giver_holding:
            self._to("carry", t, sense)
            return PersonCommand(sense.T_world_palm, 1.0, self._grip_effort(sense))
        # The arm's load loop: the wrist target leads the hand by an offset that grows
        # while the felt load is short of the intended one.
        intended = self._intended_load(el)
        self._offset += LOAD_GAIN * (intended - sense.load.force_world_n) * self.dt
        T = sense.T_world_palm.copy()
        T[:3, 3] = sense.T_world_palm[:3, 3] + self._offset
        return PersonCommand(T, 1.0, self._grip_effort(sense, float(np.linalg.norm(intended))))

    def _lever_m(self, sense: PersonSense) -> float:
        """Horizontal distance [m] from the palm to the centre of the tool's seen shape (0
        when the person is not given the shape)."""
        if self.tool_points is None:
            return 0.0
        if self._p_tool_centre is None:
            self._p_tool_centre = np.asarray(self.tool_points, float).mean(axis=0)
        c = sense.T_world_tool[:3, :3] @ self._p_tool_centre + sense.T_world_tool[:3, 3]
        d = c - sense.T_world_palm[:3, 3]
        return float(np.hypot(d[0], d[1]))

    def _grip_effort(self, sense: PersonSense, intended_n: float | None = None) -> float:
        """The grip effort [0, 1] that holds the hand's total contact normal force at
        ``GRIP_MIN_N + GRIP_PER_LOAD * load``, the load [N] the larger of ``intended_n``
        (the tool's weight when None: it is carried) and the felt one. Without contact the
        grip tightens at the same rate (a hand that feels the tool slip squeezes)."""
        load_n = max(self.weight_n if intended_n is None else intended_n, vec_norm(sense.load.force_world_n))
        target_n = GRIP_MIN_N + GRIP_PER_LOAD * load_n * (1.0 + self._lever_m(sense) / GRIP_LEVER_M)
        sum_n = float(np.sum(sense.load.forces_n))
        ratio = target_n / sum_n if sum_n > 1e-6 else 2.0
        self._effort = float(np.clip(self._effort * ratio ** (self.dt / GRIP_TAU_S), CLOSE_EFFORT, 1.0))
        return self._effort

    def _after(self, sense: PersonSense, t: float, el: float) -> PersonCommand:
        if (self.profile.behaviour == "lets-go" and self.state == "carry" and self._t_take is not None
                and t - self._t_take >= self.profile.let_go_after_s):
            # Lets go whether or not the giver still holds: the case a release must survive.
            self._to("let-go", t, sense)
            return PersonCommand(sense.T_world_palm, 0.0)
        if self.state == "let-go":
            s = float(min_jerk(el / WITHDRAW_S))
            back = self._T_from.copy()
            back[:3, 3] -= back[:3, 2] * STANDOFF_M
            T = _blend(self._T_from, back, min(1.0, 2 * s)) if s < 0.5 else _blend(back, self.T_world_rest, 2 * s - 1)
            return PersonCommand(T, 0.0)
        if self.state == "carry":
            toward = self.p_world_body - self._T_from[:3, 3]
            toward[2] = 0.0
            toward /= max(np.linalg.norm(toward), 1e-9)
            T = self._T_from.copy()
            T[:3, 3] += float(min_jerk(el / CLEAR_S)) * (np.array([0.0, 0.0, CLEAR_LIFT_M]) + CLEAR_PULL_M * toward)
            if el >= CLEAR_S:
                self._to("withdraw", t)
                self._T_from = T
                self._T_rest_carrying = self._rest_carrying(sense, T)
            return PersonCommand(T, 1.0, self._grip_effort(sense))
        rest = self._T_rest_carrying if self._T_rest_carrying is not None else make_T(
            self._T_from[:3, :3], self.T_world_rest[:3, 3])
        if self.state == "withdraw":
            # To the resting place, the tool kept as it was taken.
            T = _blend(self._T_from, rest, float(min_jerk(el / WITHDRAW_S)))
            if el >= WITHDRAW_S:
                self._to("rest", t)
            return PersonCommand(T, 1.0, self._grip_effort(sense))
        return PersonCommand(rest, 1.0, self._grip_effort(sense))

    def _rest_carrying(self, sense: PersonSense, T_world_palm_from: Array) -> Array:
        """The palm's resting pose (4, 4) with the tool in hand: the rest position with the
        palm turned as it is now, raised where the tool, held as it is now, would come
        within :data:`TOOL_TABLE_CLEARANCE_M` of the table."""
        T = make_T(T_world_palm_from[:3, :3], self.T_world_rest[:3, 3])
        if self.tool_points is None or self.table_z is None:
            return T
        T_palm_tool = np.linalg.inv(sense.T_world_palm) @ sense.T_world_tool
        T_world_tool = T @ T_palm_tool
        z_low = float(np.min(self.tool_points @ T_world_tool[2, :3] + T_world_tool[2, 3]))
        T[2, 3] += max(0.0, self.table_z + TOOL_TABLE_CLEARANCE_M - z_low)
        return T

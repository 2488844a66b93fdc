"""The person's reach for the offered handle (the rule **Way** in
:mod:`robot_handover.sim.person.behaviour`): a minimum-jerk reach to the pre-grasp pose on a
path that keeps clear of the tool and the giver as the person sees them
(:mod:`~robot_handover.sim.person.reach_path`), corrected when the giver moves the tool into
the hand's way; a hand that touches the tool on its way draws back and reaches again
instead of pushing on through. A mixin of :class:`~robot_handover.sim.person.behaviour.Person`
(its state, profile and clock)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from robot_handover.geometry import min_jerk
from robot_handover.sim.person.grasp_choice import choose_grasp
from robot_handover.sim.person.reach_path import ReachPath, blend, plan_reach, recoil_direction, remaining_clearance
from robot_handover.sim.person.sense import PersonCommand, PersonSense

Array = NDArray[np.float64]

#: The pre-grasp pose lies this far back along the palm normal; the hand closes in on the
#: handle from there in ``behaviour.APPROACH_S`` [m] (far enough that the hanging fingers pass
#: beside the handle's butt on the way).
STANDOFF_M = 0.10
#: The reaching person looks at its hand's way every ``CHECK_EVERY_S`` [s]; where the rest
#: of the path, with the tool and the giver where they are now, comes nearer to them than
#: ``CORRECT_BELOW_M`` [m], it corrects the reach from where the hand is, in the time the
#: reach had left and at least ``CORRECTION_MIN_S`` [s] (a corrective submovement).
CHECK_EVERY_S = 0.05
CORRECT_BELOW_M = 0.025
CORRECTION_MIN_S = 0.4
#: A hand that touches the tool on its way draws back ``RECOIL_M`` [m] in ``RECOIL_S`` [s]
#: and reaches again in ``CORRECTION_S`` [s], at most ``MAX_RECOILS`` times a handover (then
#: it goes on; a person who keeps touching does not keep starting over).
RECOIL_M, RECOIL_S, CORRECTION_S, MAX_RECOILS = 0.03, 0.2, 0.5, 3


class Reaching:
    """The reach states of :class:`~robot_handover.sim.person.behaviour.Person`: reach,
    pause and back (a person who hesitates or withdraws), recoil."""

    def _init_reaching(self) -> None:
        self._path = ReachPath()
        self._path_for: float | None = None
        self._giver_seen: Array | None = None
        self._t_reach, self._reach_s = 0.0, self.profile.reach_s
        self._recoils = 0
        self._T_recoil = self.T_world_rest.copy()

    def _start_reach(self, sense: PersonSense, t: float) -> None:
        self.grasp = choose_grasp(sense.T_world_tool, self.handle, self.profile, self.scale, self.p_world_body,
                                  sense.P_world_giver, sense.T_world_palm[:3, 3])
        self._reaches += 1
        self._to_reach(sense, t)

    def _to_reach(self, sense: PersonSense, t: float, duration_s: float | None = None) -> None:
        """A reach (or its correction, ``duration_s`` the time left to it) from the palm where it is."""
        self._to("reach", t, sense)
        if duration_s is None:
            self._t_reach, self._reach_s = t, self.profile.reach_s
        else:
            self._reach_s = duration_s

    def _seen_obstacles(self, sense: PersonSense) -> Array:
        """What the person sees in its hand's way (N, 3) [m]: the tool's surface where the
        tool is now and the giver's points last seen."""
        P = [np.zeros((0, 3))]
        if self.tool_surface is not None:
            R, p = sense.T_world_tool[:3, :3], sense.T_world_tool[:3, 3]
            P.append(np.asarray(self.tool_surface, float) @ R.T + p)
        if self._giver_seen is not None:
            P.append(self._giver_seen)
        return np.concatenate(P)

    def _plan_path(self, sense: PersonSense, T_goal: Array) -> None:
        """This reach's path round what the person sees in the way (``reach_path``)."""
        self._path_for = self._t_state
        self._path = plan_reach(self._T_from, T_goal, sense.T_world_tool, self._seen_obstacles(sense), self.scale)
        if self._path.c_tool is not None:
            self.events.append((sense.t, "person_reach_around"))

    def _reach(self, sense: PersonSense, t: float, el: float) -> PersonCommand:
        pf = self.profile
        goal = self._grasp_pose(sense, STANDOFF_M)
        if sense.P_world_giver is not None:
            self._giver_seen = sense.P_world_giver
        if self.state == "back":
            s = float(min_jerk(el / 0.5))
            if el >= 0.5 + pf.pause_s:
                self._to_reach(sense, t)
            return PersonCommand(blend(self._T_from, self.T_world_rest, s), 0.0)
        if self.state == "pause":
            if el >= pf.pause_s:
                self._to_reach(sense, t)
            return PersonCommand(self._T_from, 0.0)
        if self.state == "recoil":
            return self._recoil(sense, t, el)
        if self._path_for != self._t_state:
            self._plan_path(sense, goal)
        first = self._reaches == 1 and not self._interrupted
        s, s_all = el / self._reach_s, (t - self._t_reach) / pf.reach_s
        if first and pf.behaviour == "hesitates" and s_all >= 0.5:
            self._interrupted = True
            self._to("pause", t, sense)
        elif first and pf.behaviour == "withdraws" and s_all >= 0.6:
            self._interrupted = True
            self._to("back", t, sense)
        elif s >= 1.0 and self._ready_to_close_in(t):
            if sense.P_world_giver is not None:
                self.grasp = choose_grasp(sense.T_world_tool, self.handle, pf, self.scale, self.p_world_body,
                                          sense.P_world_giver, sense.T_world_palm[:3, 3])
            self._to("approach", t, sense)
        elif sense.load.n_contacts and self._recoils < MAX_RECOILS:
            return self._start_recoil(sense, t)
        elif s < 1.0 and self._path_blocked(sense, goal, s):
            self._to_reach(sense, t, max(CORRECTION_MIN_S, (1.0 - s) * self._reach_s))
            self._plan_path(sense, goal)
            self.events.append((t, "person_reach_corrected"))
            el, s = 0.0, 0.0
        # The hand turns to its grasp orientation early in the reach (people shape the hand
        # on the way, Jeannerod 1984), so its fingers do not lead into the handle.
        return PersonCommand(self._path.pose(self._T_from, goal, sense.T_world_tool, float(min_jerk(s)),
                                             float(min_jerk(s / 0.4))), 0.0)

    def _path_blocked(self, sense: PersonSense, T_goal: Array, s: float) -> bool:
        """Every ``CHECK_EVERY_S`` of a reach, and ``CORRECTION_MIN_S`` after the last
        correction at the soonest: the rest of its path, the tool and the giver where they
        are now, comes nearer to them than ``CORRECT_BELOW_M`` and than 80 % of where it
        ends (the giver moved the tool into the hand's way)."""
        if int(round(sense.t / self.dt)) % max(1, int(round(CHECK_EVERY_S / self.dt))):
            return False
        if sense.t - self._t_state < CORRECTION_MIN_S - 1e-9 and self._t_state > self._t_reach:
            return False
        clear, end = remaining_clearance(self._path, self._T_from, T_goal, sense.T_world_tool,
                                         self._seen_obstacles(sense), self.scale, s)
        return clear < min(CORRECT_BELOW_M, 0.8 * end)

    def _start_recoil(self, sense: PersonSense, t: float) -> PersonCommand:
        """The hand touched the tool before it meant to: it stops and draws back
        ``RECOIL_M`` from what it touched (a person does not push on through)."""
        self._recoils += 1
        self._to("recoil", t, sense)
        self._T_recoil = self._T_from.copy()
        self._T_recoil[:3, 3] += RECOIL_M * recoil_direction(self._T_from[:3, 3], self._seen_obstacles(sense))
        return PersonCommand(self._T_from, 0.0)

    def _recoil(self, sense: PersonSense, t: float, el: float) -> PersonCommand:
        """Drawing back after a touch, then reaching again from there on a new path."""
        if el >= RECOIL_S:
            self._to_reach(sense, t, CORRECTION_S)
            return PersonCommand(self._T_recoil, 0.0)
        return PersonCommand(blend(self._T_from, self._T_recoil, float(min_jerk(el / RECOIL_S))), 0.0)

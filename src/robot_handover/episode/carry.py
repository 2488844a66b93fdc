"""The carry to the receiver (002's reactive transport behind the
``TransportController`` seam, the follower under the speed-and-separation rule, the goal
brought to the held-out hand, 001): the :class:`Carry` part of
:class:`robot_handover.episode.runner.Episode`.
"""

from __future__ import annotations

import time

import numpy as np
from numpy.typing import NDArray

from robot_handover.control.wrist_drift import WristDriftMonitor
from robot_handover.episode.constants import G, MAX_EXTENDED_FINGERS_HOLDING, STEADY_ACCEL_M_S2
from robot_handover.episode.failures import EpisodeFailure, Failure
from robot_handover.perception.hand import FINGERS, finger_extended
from robot_handover.planning.handle_first import palm_centre
from robot_handover.geometry import transform_points
from robot_handover.planning.held_out_hand import (
    MOVED_GOAL_MAX_LIFT_M,
    MOVED_GOAL_SHARES,
    handle_point_over_palm,
    handle_radius_m,
    palm_facing,
    points_to_spheres_m,
    seen_hand_spheres,
)
from robot_handover.planning.receiver_hand import HandleGeometry
from robot_handover.signals import Wrench
from robot_handover.tools.model import ToolModel

Array = NDArray[np.float64]

#: How far every tracked keypoint of the receiver's hand must be from the tool and the
#: gripper [m] for the wrist's drift check to count a tick. A hand touching the tool or the
#: gripper (both below the wrist sensor) moves the reading; 0.08 m keeps a tracker's error
#: of 1-2 cm and the gaps of the tool's surface sample (2-3 cm) out of it. The palm alone
#: 0.15 m from the handle's centre was not enough: a physical person whose hand went past
#: the handle, 2-6 cm from the robot, and pried at the tool with 12-23 N read as a drift
#: (default physical seed 1, honest time). 0.15 m from every keypoint left too few ticks
#: before the receiver's hand came near to find a 2 N/s drift (default seed 3).
WRIST_CHECK_AWAY_M = 0.08
#: Points of the gripper in the TCP frame [m] the hand is kept from: the pads at the TCP
#: and the fingers' and coupler's links up toward the flange along -z.
GRIPPER_POINTS_TCP_M = ((0.0, 0.0, 0.0), (0.0, 0.0, -0.05), (0.0, 0.0, -0.10))


def handle_centre(tool: ToolModel) -> tuple[Array, Array]:
    """The tool's handle centre (3,) [m] and axis (3,) in the tool frame."""
    from robot_handover.planning.planner import handle_centre_and_axis

    return handle_centre_and_axis(tool)


class Carry:
    """The carry (methods of :class:`~robot_handover.episode.runner.Episode`, which holds
    the state they use)."""

    def _transport(self) -> None:
        assert self.present is not None and self.grasp is not None
        T_goal = self.present.T_world_tcp_present
        self._begin("transport")
        self._turn()
        self._configure_transport(T_goal)
        try:
            self.transport.reset(self.ik.fk(self.q_cmd), T_goal, self.cell.time())
        except ValueError as exc:
            raise EpisodeFailure(Failure.TRANSPORT_REFUSED, str(exc)) from None
        wants_force = "f_ext_world_n" in getattr(self.transport.step, "__code__", type("c", (), {"co_varnames": ()})).co_varnames
        self.tare_carry = self._carry_tare()
        t0 = self.cell.time()
        t_limit = t0 + self.config.transport_timeout_s
        c_tool, _ = handle_centre(self.tool)
        p_tcp_handle = (np.linalg.inv(self.grasp.T_tool_tcp) @ np.append(c_tool, 1.0))[:3]
        self._hand_goal_moved = False
        self._pending_goal: tuple[float, Array | None] | None = None
        while True:
            hand = self.hand
            T_goal = self._goal_now(self._goal_to_held_out_hand(T_goal, hand, p_tcp_handle))
            if wants_force:
                f_ext = self.cell.wrist_wrench().force - self.tare_carry.force
                cmd = self.transport.step(self.cell.time(), hand, T_goal, f_ext_world_n=f_ext)
            else:
                cmd = self.transport.step(self.cell.time(), hand, T_goal)
            lagging = self._follow_with_speed_rule(cmd.T_world_tcp_desired, p_tcp_handle, cmd.v_world_tcp_desired)
            lagging = self._track_carry() or lagging
            self._tick()
            w = self.cell.wrist_wrench()
            p_now = self.tcp_target[:3, 3].copy()
            if self.tare_empty is not None and self._steady_carry(p_now):
                load = float(self.tare_empty.force[2] - w.force[2])
                self._carry_loads.append(load)
                self._check_wrist(load, hand)
            if not self._held():
                raise self._lost_grip("during transport")
            if cmd.done and not lagging:
                break
            met = not lagging and self._met_on_the_way(cmd, hand, p_tcp_handle, t0)
            if met or self._taken_on_the_way(cmd, w, t0):
                self._event("met_before_goal" if met else "taking_before_goal",
                            distance_to_goal_m=float(np.linalg.norm(self.tcp_target[:3, 3] - T_goal[:3, 3])))
                break
            if self.cell.time() > t_limit:
                raise EpisodeFailure(Failure.TIMEOUT, f"transport did not reach the handover pose within "
                                                f"{self.config.transport_timeout_s:.0f} s")
        self._come_to_rest(p_tcp_handle)

    def _check_wrist(self, load_n: float, hand) -> None:
        """The wrist sensor's drift check (:mod:`robot_handover.control.wrist_drift`) on a
        tick with the tool held at rest or in steady motion, ``load_n`` [N] against the
        empty gripper's reading, while every tracked keypoint of the receiver's hand is
        :data:`WRIST_CHECK_AWAY_M` or more from the tool (a fixed sample of its surface) and
        the gripper (an untracked hand may be at the tool: no check). A drift found stops
        the arm holding the tool (``sensor_fault``)."""
        cfg = self.config.wrist_drift
        if cfg is None or self.tare_empty is None or self.grasp is None or not hand.valid:
            return
        if self._drift is None:
            if self._lifted_wrench is None:
                return
            self._drift = WristDriftMonitor(cfg, float(self.tare_empty.force[2] - self._lifted_wrench.force[2]))
            T_tcp_tool = np.linalg.inv(np.asarray(self.grasp.T_tool_tcp, float))
            tool = self._tool_surface()[::30] @ T_tcp_tool[:3, :3].T + T_tcp_tool[:3, 3]
            self._drift_p_tcp_near = np.vstack([tool, np.asarray(GRIPPER_POINTS_TCP_M)])
        d = self._drift
        near = self._drift_p_tcp_near @ self.tcp_target[:3, :3].T + self.tcp_target[:3, 3]
        kp = np.asarray(hand.keypoints_world, float)
        gap = np.min(np.linalg.norm(kp[:, None, :] - near[None, :, :], axis=2))
        if float(gap) < WRIST_CHECK_AWAY_M:
            return
        if d.update(self.cell.time(), load_n):
            self._event("wrist_drift", departure_n=d.departure_n, tolerance_n=d.tolerance_n, weight_n=d.weight_n)
            raise EpisodeFailure(Failure.SENSOR_FAULT, f"the wrist read {d.departure_n:+.2f} N off the {d.weight_n:.2f} N "
                                 f"it read after the lift (tolerance {d.tolerance_n:.2f} N) with nobody near the tool: "
                                 "a drifting force sensor, the arm stops, the tool held")

    def _hand_held_out_nearer(self, T_goal: Array, hand, p_tcp_handle: Array) -> bool:
        """Whether the goal is to move to the hand now: once per carry, with the gesture
        start, not for a handle-first plan, the tracked palm still for ``hand_goal_still_s``
        and ``hand_goal_min_move_m`` or more nearer the planned handle than at planning."""
        cfg = self.config
        if (self._hand_goal_moved or cfg.hand_goal_max_move_m <= 0.0 or not cfg.gesture_start or not hand.valid
                or self._palm_at_plan is None or self.present.strategy == "handle_first"
                or self._t_palm_still is None or self.cell.time() - self._t_palm_still < cfg.hand_goal_still_s):
            return False
        palm = palm_centre(hand.keypoints_world)
        c_goal = T_goal[:3, :3] @ p_tcp_handle + T_goal[:3, 3]
        return float(np.linalg.norm(self._palm_at_plan - c_goal) - np.linalg.norm(palm - c_goal)) >= cfg.hand_goal_min_move_m

    def _search_moved_goal(self, T_goal: Array, c_goal: Array, hand) -> tuple[Array | None, Array, str]:
        """The first moved goal (4, 4) that passes :meth:`_moved_goal_clear` (None: none
        does), its shift (3,) [m] and the last refusal: toward the point over the palm by
        each of :data:`MOVED_GOAL_SHARES`, each lifted off the palm by what a gap lacks."""
        cfg = self.config
        handle = self._handle_geometry()
        try:
            target = handle_point_over_palm(hand.keypoints_world, c_goal, handle_radius_m(handle), cfg.hand_goal_offset_m)
            up = palm_facing(hand.keypoints_world, c_goal)
        except ValueError:
            target, up = c_goal, np.zeros(3)  # a degenerate palm: no move
        why = ""
        for share in MOVED_GOAL_SHARES:
            lift = 0.0
            while True:
                shift = share * (target - c_goal) + lift * up
                n = float(np.linalg.norm(shift))
                if n > cfg.hand_goal_max_move_m:
                    shift *= cfg.hand_goal_max_move_m / n
                T_try = T_goal.copy()
                T_try[:3, 3] = T_goal[:3, 3] + shift
                why, short_m = self._moved_goal_clear(T_goal, T_try, hand, handle)
                if not why or short_m <= 0.0 or lift + short_m > MOVED_GOAL_MAX_LIFT_M:
                    break
                lift += short_m + 0.005  # off the palm by what the gap lacks, and 5 mm
            if not why:
                return T_try, shift, ""
        return None, np.zeros(3), why

    def _carry_tare(self) -> Wrench:
        """The wrist reading the release measures the load against: the one at rest after
        the lift (the gesture wait's), else one taken now."""
        if self.tare_still is not None:
            return self.tare_still
        if self.config.release_tare == "carry":
            # At rest before the carry, the release's reference: the arm settles first (a tare
            # taken while it still rings after the turn was biased by ~0.1 N, enough for a
            # load-following release to let go before the receiver had closed the hand).
            self._wait(self.config.settle_s)
            return self._average_wrench(0.1)
        return self._average_wrench(0.02)

    def _configure_transport(self, T_goal: Array) -> None:
        """Give a transport that takes them the carry's settings: the handle's point in the
        TCP frame, the plan's share of the turn, and, with the gesture start, the receiver's
        distance ``d0`` (002 eq 10) and the coupling's grace."""
        configure = getattr(self.transport, "configure", None)
        if configure is None:
            return
        c, _ = handle_centre(self.tool)
        p_tcp_h = (np.linalg.inv(self.grasp.T_tool_tcp) @ np.append(c, 1.0))[:3]
        settings = [{"p_tcp_handover_point": tuple(float(x) for x in p_tcp_h)},
                    # the share of the way the plan turns over (a combined way), or all of it
                    {"orientation_share": float(self.present.info.get("turn_share", 1.0))}]
        if self.config.gesture_start and self._palm_at_plan is not None:
            # The interaction started from the receiver's resting hand (who then asked for
            # the tool and may already hold the hand out): d0 of 002's eq (10) is that palm's
            # distance to where the handle will be handed over; the carry starts on the
            # receiver's request (see DMPTransportConfig.coupling_grace_s).
            p_goal_handle = T_goal[:3, :3] @ p_tcp_h + T_goal[:3, 3]
            settings += [{"d0_m": float(np.linalg.norm(self._palm_at_plan - p_goal_handle))},
                         {"coupling_grace_s": self.config.gesture_coupling_grace_s},
                         {"coupling_onset_s": self.config.gesture_coupling_onset_s}]
        for kw in settings:
            try:
                configure(**kw)
            except ValueError:
                pass  # a transport without that setting

    def _steady_carry(self, p_target: Array) -> bool:
        """Whether the commanded TCP (``p_target`` (3,) [m] this tick) and the measured one
        accelerate by less than :data:`STEADY_ACCEL_M_S2`: the wrist then reads the held tool's weight (at
        2.5 m/s^2 it read up to 2.3 N for a 0.96 N screwdriver, the arm's own dynamics
        in the reading), the carry's load median is taken over those ticks."""
        dt = self.cell.control_dt
        hist = self._carry_p
        hist.append(p_target)
        if len(hist) < 3:
            return False
        a = np.linalg.norm(hist[-1] - 2.0 * hist[-2] + hist[-3]) / dt ** 2
        # The measured TCP's too (the arm tracks the command with a lag and rings after a
        # change: the commanded test alone left a stick's median 33 % high in one episode).
        return bool(a < STEADY_ACCEL_M_S2 and float(np.linalg.norm(self.tcp_accel)) < STEADY_ACCEL_M_S2)

    def _goal_to_held_out_hand(self, T_goal: Array, hand, p_tcp_handle: Array) -> Array:
        """001: the handle is brought to the hand. The plan put the handover where the
        receiver's resting hand would reach; a receiver who asked with the open palm
        (``gesture_start``) and holds the hand out, still, ``hand_goal_min_move_m`` or more
        nearer the planned handle, wants the tool there: the goal moves once, by a
        translation of at most ``hand_goal_max_move_m``, so that the handle comes over the
        seen palm, ``hand_goal_offset_m`` off its surface
        (:func:`planning.held_out_hand.handle_point_over_palm`). Only where the arm reaches
        the moved pose (IK, the wrist off its singularity, the tool above the table) and the
        robot keeps ``hand_gap_m`` from the seen hand there and on the way, and from the hand
        the planner predicts closing on the handle (:meth:`_moved_goal_clear`); else a
        move lifted off the palm by what a gap to the seen hand lacks (up to
        ``MOVED_GOAL_MAX_LIFT_M``: a tool whose other parts reach over the fingers) and shorter
        moves (:data:`MOVED_GOAL_SHARES`) are tried, else the planned goal stays. Not for
        a handle-first plan, whose grasp of the tool's far end leaves no gap for the hand
        once moved (the 5-seed study: ladle and mallet carries pushed into the hand,
        300-500 N on the wrist, the receiver unable to take them)."""
        if not self._hand_held_out_nearer(T_goal, hand, p_tcp_handle):
            return T_goal
        palm = palm_centre(hand.keypoints_world)
        c_goal = T_goal[:3, :3] @ p_tcp_handle + T_goal[:3, 3]
        wall0 = time.perf_counter()
        T_new, moved, why = self._search_moved_goal(T_goal, c_goal, hand)
        # The carry goes on toward the planned goal while the check computes (no hold in
        # mid-carry): the moved goal applies once its computing time has passed.
        delay = self._compute_delay_s(time.perf_counter() - wall0, "goal_check")
        self._hand_goal_moved = True  # decided once, whatever the check finds
        self._pending_goal = (self.cell.time() + delay, T_new)
        self._event("goal_to_hand", moved=T_new is not None, shift_m=[float(x) for x in moved],
                    p_world_handle_m=[float(x) for x in (c_goal + moved)], p_world_palm_m=[float(x) for x in palm],
                    refused=why if T_new is None else "", compute_s=delay)
        return T_goal

    def _tool_surface(self) -> Array:
        """Points (N, 3) [m, tool frame] on the tool's surface, a fixed sample of 1500 (some
        3-5 mm apart on a hand tool's 0.01-0.03 m^2), computed once per episode."""
        if self._tool_points is None:
            import trimesh

            pts, _ = trimesh.sample.sample_surface(self.tool.mesh(), 1500, seed=0)
            self._tool_points = np.asarray(pts, float)
        return self._tool_points

    def _handle_geometry(self) -> HandleGeometry:
        """The tool's handle (the planner's model of it), computed once per episode."""
        if self._handle_geom is None:
            self._handle_geom = HandleGeometry.of(self.tool)
        return self._handle_geom

    def _moved_goal_clear(self, T_goal: Array, T_new: Array, hand, handle: HandleGeometry) -> tuple[str, float]:
        """Why the moved goal ``T_new`` (4, 4) is refused, or "", and by how much [m] a gap to
        the seen hand falls short (0 for other reasons): the arm must reach it (IK,
        the wrist ``sin(q5)`` >= sin 6 deg off its singularity) with the tool 5 cm above
        the table, and the robot must keep ``PresentationConfig.hand_gap_m`` from the seen
        hand (:func:`planning.held_out_hand.seen_hand_spheres`) at it and halfway from the
        planned goal ``T_goal``, and from the hand the planner predicts closing on the
        handle from the seen palm (``presentation.hand_robot_gap``)."""
        from robot_handover.episode.lift_turn import lowest_point_m
        from robot_handover.planning.presentation import PresentationConfig, hand_robot_gap, spheres_to_robot

        pc = PresentationConfig()
        seeds = [self.present.q_present] if self.present.q_present is not None else None
        sol = self.ik.solve(T_new, seeds)
        if not sol.ok or abs(np.sin(sol.q[4])) < np.sin(np.radians(6.0)):
            return "the arm does not reach the moved goal", 0.0
        if lowest_point_m(T_new, np.linalg.inv(self.grasp.T_tool_tcp), self._tool_hull()) <= self.table_height_m + 0.05:
            return "the tool would come within 5 cm of the table", 0.0
        P, r = seen_hand_spheres(hand.keypoints_world)
        width = float(self.grasp.width_m)
        T_half = T_new.copy()
        T_half[:3, 3] = 0.5 * (T_goal[:3, 3] + T_new[:3, 3])
        half = self.ik.solve(T_half, [sol.q])
        for q in ([sol.q] + ([half.q] if half.ok else [])):
            gap, near = spheres_to_robot(self.ik, q, width, P, r, pc.hand_gap_m)
            if gap < pc.hand_gap_m:
                return f"{near} would come {gap * 1000:.0f} mm from the seen hand", pc.hand_gap_m - gap
        T_tcp_tool = np.linalg.inv(self.grasp.T_tool_tcp)
        for T in (T_new, T_half):
            gap = points_to_spheres_m(transform_points(T @ T_tcp_tool, self._tool_surface()), P, r)
            if gap < pc.hand_gap_m:
                return f"the tool would come {gap * 1000:.0f} mm from the seen hand", pc.hand_gap_m - gap
        body = getattr(self.cell, "p_world_receiver_body", None)
        if body is not None:
            T_world_tool = T_new @ np.linalg.inv(self.grasp.T_tool_tcp)
            gap, near = hand_robot_gap(self.ik, sol.q, width, T_world_tool, handle, palm_centre(hand.keypoints_world),
                                       np.asarray(body, float), pc)
            if gap < pc.hand_gap_m:
                return f"{near} would come {gap * 1000:.0f} mm from the hand closing on the handle", 0.0
        return "", 0.0

    def _goal_now(self, T_goal: Array) -> Array:
        """The goal in force: a moved one (:meth:`_goal_to_held_out_hand`) once its check
        has computed, else ``T_goal``."""
        pending = self._pending_goal
        if pending is None or self.cell.time() + 1e-9 < pending[0]:
            return T_goal
        self._pending_goal = None
        return T_goal if pending[1] is None else pending[1]

    def _come_to_rest(self, p_tcp_handle: Array, max_s: float = 0.5) -> None:
        """Brake the carry's follower to a stop where it is (at ``follow_accel_m_s2``) before
        the transfer holds the pose: holding at once from the follower's last speed had
        put 35-110 N of the gripper's inertia on the wrist for a tick, measured."""
        if self.config.speed_separation is None:
            return
        T_hold = self.tcp_target.copy()
        for _ in range(int(max_s / self.cell.control_dt)):
            if float(np.linalg.norm(self._follower.v)) < 1e-3:
                break
            self._follow_with_speed_rule(T_hold, p_tcp_handle)
            self._track_carry()
            self._tick()
        self._follower.reset()

    def speed_limit_m_s(self, distance_m: float, hand_speed_m_s: float = 0.0) -> float:
        """The speed-and-separation rule: the TCP speed cap [m/s] at ``distance_m`` [m]
        between the held handle and the receiver's palm, the palm approaching at
        ``hand_speed_m_s`` [m/s] (see :class:`EpisodeConfig`); inf when the rule is off."""
        rule = self.config.speed_separation
        return np.inf if rule is None else rule.limit_m_s(distance_m, hand_speed_m_s)

    def _palm_velocity(self) -> Array | None:
        """The tracked palm's velocity (3,) [m/s]: a line fit over the last five tracker
        frames (~0.15 s at 30 Hz); None with fewer than three, or when the newest is older
        than 0.2 s."""
        track = self._palm_track
        if len(track) < 3 or self.cell.time() - track[-1][0] > 0.2:
            return None
        t = np.array([x[0] for x in track])
        P = np.array([x[1] for x in track])
        t = t - t.mean()
        if float(np.dot(t, t)) < 1e-9:
            return None
        return (t @ (P - P.mean(axis=0))) / float(np.dot(t, t))

    def _palm_approach_speed_m_s(self, p_handle: Array) -> float:
        """The tracked palm's speed toward ``p_handle`` (3,) [m] [m/s] (>= 0; 0 when its
        velocity is unknown: the transport itself holds on a lost hand)."""
        v = self._palm_velocity()
        if v is None:
            return 0.0
        u = p_handle - self._palm_track[-1][1]
        n = float(np.linalg.norm(u))
        return 0.0 if n < 1e-9 else max(0.0, float(v @ u) / n)

    def _follow_with_speed_rule(self, T_desired: Array, p_tcp_handle: Array, v_desired: Array | None = None) -> bool:
        """Set the TCP target toward ``T_desired`` moving at ``v_desired`` (3,) [m/s] (None:
        held): its position advances no faster than the speed rule allows near the palm (the
        last tracked one while the hand is lost) and its velocity changes by at most
        ``follow_accel_m_s2`` (:class:`control.carry_follower.CarryFollower`). Returns True
        while the target lags the desired position by > 1 mm."""
        c = self.config
        if c.speed_separation is None:
            self.tcp_target = T_desired
            return False
        p_prev = self.tcp_target[:3, 3]
        palm = self._p_palm_seen
        if palm is None:
            v_cap = self.speed_limit_m_s(0.0)  # no hand seen yet: as if it were at the handle
        else:
            p_handle = self.tcp_target[:3, :3] @ p_tcp_handle + p_prev
            v_h = self._palm_approach_speed_m_s(p_handle)
            v_cap = self.speed_limit_m_s(float(np.linalg.norm(p_handle - palm)), v_h)
            if c.gripper_gap_rule:
                v_cap = min(v_cap, self._gripper_gap_cap_m_s(v_h))
        v_d = np.zeros(3) if v_desired is None else np.asarray(v_desired, float)
        T = T_desired.copy()
        T[:3, 3] = self._follower.step(p_prev, T_desired[:3, 3], v_d, v_cap, self.cell.control_dt)
        self.tcp_target = T
        return float(np.linalg.norm(T_desired[:3, 3] - T[:3, 3])) > 1e-3

    def _gripper_gap_cap_m_s(self, hand_speed_m_s: float) -> float:
        """The speed cap [m/s] from the gap between the robot (the gripper closed on the tool
        and the arm, at the commanded configuration) and the last seen hand, approaching at
        ``hand_speed_m_s`` [m/s] (:meth:`SpeedSeparationConfig.gap_limit_m_s`), the gap
        measured once per tracker frame. The handle-to-palm rule lets the carry close in at the hand's contact speed
        (0.68 m/s) because the handle is meant to meet the palm; a hand that rose 2.5 cm
        toward the handle after the goal's clearance check then met the gripper's pads at
        0.5 m/s (460-530 N on a palm that does not yield; hammer seed 6, tracker dropouts)."""
        hand = self._last_valid_hand
        if hand is None:
            return np.inf
        if self._gap_frame_t != float(hand.t):
            from robot_handover.planning.presentation import spheres_to_robot

            P, r = seen_hand_spheres(hand.keypoints_world)
            self._gap_m, _ = spheres_to_robot(self.ik, self.q_cmd, float(self.grasp.width_m), P, r, 0.05)
            self._gap_frame_t = float(hand.t)
        return self.config.speed_separation.gap_limit_m_s(self._gap_m, hand_speed_m_s)

    def _arm_still(self, settle_s: float = 0.1) -> bool:
        """The arm has held the handover pose for ``settle_s`` [s] since the carry ended
        (003's load estimate is quasi-static: right after a stop the wrist reading rings with
        ~1-3 N of the gripper's inertia, which read as a pull had let a release fire before
        the receiver closed the hand, measured). A time gate, not a speed one: a receiver's
        pull moves the compliant arm too."""
        return self._transfer_t0 is not None and self.cell.time() - self._transfer_t0 >= settle_s

    def _hand_at_handle(self) -> bool:
        """The tracked palm was within ``met_distance_m`` of the held handle's axis segment
        at its last valid observation, no older than 0.2 s (the release interlock: no
        let-go without the receiver's hand on the handle)."""
        if self.grasp is None or self._p_palm_seen is None or self._t_palm_seen is None:
            return False
        if self.cell.time() - self._t_palm_seen > 0.2:
            return False
        if self._handle_segment is None:
            try:
                h = HandleGeometry.of(self.tool)
            except ValueError:
                return False
            half = float(np.max(np.abs((h.vertices - h.center) @ h.axis)))
            self._handle_segment = (h.center, h.axis, half)
        c, a, half = self._handle_segment
        T_tool = self.ik.fk(self.cell.joint_state().q) @ np.linalg.inv(self.grasp.T_tool_tcp)
        p_tool = T_tool[:3, :3].T @ (self._p_palm_seen - T_tool[:3, 3])  # palm in the tool frame
        s = float(np.clip((p_tool - c) @ a, -half, half))
        return float(np.linalg.norm(p_tool - (c + s * a))) < self.config.met_distance_m

    def _hand_wraps(self) -> bool:
        """The receiver's last tracked frame (no older than 0.2 s) shows its fingers curled
        (at most :data:`MAX_EXTENDED_FINGERS_HOLDING` straight and pointing away): a hand
        that holds the handle, not an open hand under or against the tool (the release
        interlock, with :meth:`_hand_at_handle`). An open hand pushing the tool up and
        sideways reads on the wrist as a pull; let go on it, the tool falls off the palm."""
        h = self._last_valid_hand
        if h is None or self._t_palm_seen is None or self.cell.time() - self._t_palm_seen > 0.2:
            return False
        k = np.asarray(h.keypoints_world, float)
        n = sum(finger_extended(k, f) for f in FINGERS)
        return n <= MAX_EXTENDED_FINGERS_HOLDING

    def _taken_on_the_way(self, cmd, w: Wrench, t0: float) -> bool:
        """The receiver has started to take the tool before the goal: with the hand at the
        handle, the wrist sees a quarter of the tool's weight gone (against the carry tare,
        averaged over 50 ms) while the commanded TCP has nearly stopped, or half of it
        whatever the transport does, so the transfer starts where they met (002)."""
        self._recent_fz.append(float(w.force[2]))
        if self.tare_carry is None or self.cell.time() - t0 < 0.5 or len(self._recent_fz) < 25:
            return False
        taken = float(np.mean(self._recent_fz) - self.tare_carry.force[2])  # +: the receiver lifts
        W = self.tool.mass_kg * G
        slow = float(np.linalg.norm(cmd.v_world_tcp_desired)) <= self.config.met_speed_m_s
        # Half the weight taken ends the carry even while the transport still moves: its
        # virtual compliance (002 eq 11) follows the receiver's pull, so the commanded speed
        # need not fall (a receiver and the robot had dragged the tool along for 9 s).
        return (taken > 0.5 * W or (slow and taken > 0.25 * W)) and self._hand_at_handle()

    def _met_on_the_way(self, cmd, hand, p_tcp_handle: Array, t0: float) -> bool:
        """A reactive transport may stop short of the planned location when the receiver's
        hand is already on the handle (paper 002: the handover happens where they meet).
        True when the commanded TCP has nearly stopped and the palm is at the handle."""
        if self.cell.time() - t0 < 0.5 or not hand.valid:
            return False
        if float(np.linalg.norm(cmd.v_world_tcp_desired)) > self.config.met_speed_m_s:
            return False
        p_handle = self.tcp_target[:3, :3] @ p_tcp_handle + self.tcp_target[:3, 3]
        return float(np.linalg.norm(palm_centre(hand.keypoints_world) - p_handle)) < self.config.met_distance_m

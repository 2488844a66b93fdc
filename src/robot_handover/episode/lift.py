"""The grasp, the lift and the turn into the delivery orientation (001 §V-B) of an
episode: the :class:`LiftAndTurn` part of :class:`robot_handover.episode.runner.Episode`.

The turn starts during the lift once the tool clears the table; a turn planned in joint
space, or a Cartesian one the joints would stretch, runs in joint space
(:mod:`robot_handover.episode.lift_turn` holds the motion's kernels).
"""

from __future__ import annotations

import time

import numpy as np
from numpy.typing import NDArray

from robot_handover.episode.constants import G, MIN_JERK_PEAK, SPEED_SHARE_JOINT_TURN
from robot_handover.episode.failures import EpisodeFailure, Failure
from robot_handover.episode.lift_turn import lift_turn_pose
from robot_handover.geometry import angle_between_rotations

Array = NDArray[np.float64]
#: Time given the squeeze to rise from the gripper's default to the hold's [s].
HOLD_RISE_S = 0.1
#: After the lift the wrist reads the tool's weight (65 lifts of the Workshop tools at
#: held-out seeds: within 0.03 N of it); a reading above ``CAUGHT_LOAD_FACTOR`` times the
#: weight plus ``CAUGHT_LOAD_MARGIN_N`` [N] is the tool or the gripper pressing on
#: something (the Workshop pliers at seed 2001 turned 23 deg in the pads and leaned on the
#: forearm: 28-70 N for 6.2 N from one run to the next). The bound leaves room for a model
#: mass estimated too low from a bare mesh's hull: 3 times too low it trips only for tools
#: over 8 N by the model (pass ``--mass``).
CAUGHT_LOAD_FACTOR = 2.0
CAUGHT_LOAD_MARGIN_N = 8.0


class LiftAndTurn:
    """Grasp, lift and turn (methods of :class:`~robot_handover.episode.runner.Episode`,
    which holds the state they use)."""

    def _grasp(self) -> None:
        assert self.grasp is not None
        g, cfg = self.grasp, self.config
        self._begin("approach")
        self.tare_empty = self._average_wrench(0.05)
        self._move_joints(g.info["q_pregrasp"])
        self._begin("descend")
        self._move_line(g.T_world_tcp_grasp)
        self._begin("close")
        self.grip_close = 1.0
        self._wait(cfg.close_s)
        if not self._held():
            raise EpisodeFailure(Failure.GRASP_FAILED, f"the pads closed to {self.cell.gripper_state().opening_m * 1000:.1f} mm "
                                                 f"on a {g.width_m * 1000:.1f} mm part")
        hold = self._hold_squeeze_limit_n()
        if hold is not None:
            # The squeeze rises once the pads touch: closed at the hold's force, the cell's
            # force-limited fingers struck the Workshop pliers at 264 N on the wrist.
            self.grip_limit = hold
            self._wait(HOLD_RISE_S)
        self._begin("lift")
        if not self._lift_and_turn():
            T_lift = g.T_world_tcp_grasp.copy()
            T_lift[2, 3] += cfg.lift_height_m
            self._move_line(T_lift, check_held=True, speed_m_s=cfg.lift_speed_m_s)
        w = self._average_wrench(0.1, check_drift=self._held())
        self._lifted_wrench = w
        load = float(self.tare_empty.force[2] - w.force[2])
        self._event("lifted", load_n=load, expected_n=self.tool.mass_kg * G, tare_z=float(self.tare_empty.force[2]), w_z=float(w.force[2]))
        W = self.tool.mass_kg * G
        if not self._held() or load < 0.3 * W:
            raise EpisodeFailure(Failure.GRASP_FAILED, f"after lifting the wrist sees {load:.2f} N of the tool's {W:.2f} N")
        if load > CAUGHT_LOAD_FACTOR * W + CAUGHT_LOAD_MARGIN_N:
            raise EpisodeFailure(Failure.GRASP_FAILED, f"after lifting the wrist reads {load:.1f} N where the tool weighs "
                                                 f"{W:.2f} N: the tool or the gripper presses on something (the tool "
                                                 "turned in the pads onto the arm, or is caught); the arm stops, the "
                                                 "tool held")

    def _hold_squeeze_limit_n(self) -> float | None:
        """The squeeze to hold the tool with until the transfer [N]: the gripper's default
        (None) unless the grasp needs more (``planning.grasp_hold``: the tool's weight and its
        lever about the closing axis), then that, up to what the gripper gives at the width."""
        from robot_handover.planning.grasp_hold import hold_need

        g = self.grasp
        h = hold_need(self.tool.mass_kg, self.tool.com_tool_m, g.T_tool_tcp, g.width_m)
        default = self.cell.gripper_state().force_limit_n
        if not h.needed_n > default:
            return None
        self._event("hold_squeeze", needed_n=h.needed_n, default_n=default, max_n=h.most_n)
        return min(h.needed_n, h.most_n)

    def _lift_and_turn(self) -> bool:
        """With ``turn_while_lifting`` and a Cartesian turn planned: lift and turn into the
        delivery orientation in one motion, the turn starting once the tool clears the table
        (:func:`episode.lift_turn.earliest_turn_start_s`). Returns False (nothing moved)
        where it does not apply: the plain lift and the turn after it run instead."""
        from robot_handover.episode.lift_turn import earliest_turn_start_s, timed_turn_s, turn_duration_s

        cfg, g, pres = self.config, self.grasp, self.present
        if not cfg.turn_while_lifting or pres is None or self._turned or not pres.constraints.get("z_rotation_only"):
            return False
        if pres.info.get("q_turn") is not None:
            return self._lift_and_joint_turn()
        T0 = self.ik.fk(self.q_cmd)
        R_goal = pres.T_world_tcp_present[:3, :3]
        speed = cfg.cartesian_speed_m_s if cfg.lift_speed_m_s is None else cfg.lift_speed_m_s
        lift_s = max(0.4, MIN_JERK_PEAK * cfg.lift_height_m / speed)
        turn_s = turn_duration_s(angle_between_rotations(T0[:3, :3], R_goal), cfg.turn_speed_rad_s)
        hull, T_tcp_tool = self._tool_hull(), np.linalg.inv(g.T_tool_tcp)
        wall0 = time.perf_counter()
        t_turn = earliest_turn_start_s(T0, cfg.lift_height_m, R_goal, lift_s, turn_s, T_tcp_tool, hull,
                                       self.table_height_m, cfg.turn_clearance_m)
        if t_turn is None:
            return self._no_combined_turn(wall0)
        turn_s_fast = turn_s
        turn_s = timed_turn_s(self.ik, self.q_cmd, T0, cfg.lift_height_m, R_goal, lift_s, t_turn, turn_s,
                              self.kin.dq_max)
        if turn_s > turn_s_fast:
            q_turn = self._faster_joint_turn(T0, R_goal, lift_s, t_turn, turn_s, hull, T_tcp_tool)
            if q_turn is not None:
                self._charge(time.perf_counter() - wall0, "lift_turn")
                self._event("turn_in_joint_space", cartesian_turn_s=turn_s)
                return self._lift_and_joint_turn(q_turn)
            # A slower turn sweeps otherwise: check the table again.
            t_turn = earliest_turn_start_s(T0, cfg.lift_height_m, R_goal, lift_s, turn_s, T_tcp_tool, hull,
                                           self.table_height_m, cfg.turn_clearance_m)
            if t_turn is None:
                return self._no_combined_turn(wall0)
        self._charge(time.perf_counter() - wall0, "lift_turn")
        t0, end = self.cell.time(), max(lift_s, t_turn + turn_s)
        while True:
            t = self.cell.time() - t0
            self.tcp_target = lift_turn_pose(T0, cfg.lift_height_m, R_goal, min(t, end), lift_s, t_turn, turn_s)
            self._ik_track()
            self._tick()
            if not self._held():
                raise self._lost_grip("during the lift and turn")
            if t >= end:
                break
        self._event("turned", joint_space=False, during_lift=True, turn_start_s=t_turn, turn_s=turn_s)
        self._turned = True
        return True

    def _no_combined_turn(self, wall0_s: float) -> bool:
        """No turn during the lift clears the table: the compute since ``wall0_s``
        [perf_counter s] charged, the reason recorded, False (the plain lift runs, then the
        turn the planner checked)."""
        self._charge(time.perf_counter() - wall0_s, "lift_turn")
        self._event("turn_after_lift", reason="no turn during the lift keeps the tool clear of the table")
        return False

    def _lift_and_joint_turn(self, q_turn: Array | None = None) -> bool:
        """:meth:`_lift_and_turn` for a plan that turns in joint space (the planner's
        ``q_turn`` from its lift configuration ``q_lift``): both in joint space, the turn
        starting once the tool clears the table, no joint above :data:`SPEED_SHARE_JOINT_TURN`
        of its limit (the lift's and the turn's speeds added, measured along the motion),
        the turn alone not above ``turn_speed_rad_s``. ``q_turn`` (6,) [rad]: the turned
        configuration, default the planner's (:meth:`_faster_joint_turn` passes its own)."""
        from robot_handover.episode.lift_turn import (earliest_joint_turn_start_s, joint_lift_turn_q,
                                                      joint_lift_turn_speed_ratio, joint_turn_duration_s)

        cfg, g, pres = self.config, self.grasp, self.present
        q_lift = pres.info.get("q_lift")
        if q_lift is None:
            return False
        q_turn = pres.info["q_turn"] if q_turn is None else q_turn
        q0, q_lift, q_turn = self.q_cmd.copy(), np.asarray(q_lift, float), np.asarray(q_turn, float)
        speed = cfg.cartesian_speed_m_s if cfg.lift_speed_m_s is None else cfg.lift_speed_m_s
        lift_s = max(0.4, MIN_JERK_PEAK * cfg.lift_height_m / speed)
        dq_max = np.asarray(self.kin.dq_max, float)
        turn_s = joint_turn_duration_s(q_lift, q_turn, np.minimum(SPEED_SHARE_JOINT_TURN * dq_max, cfg.turn_speed_rad_s))
        wall0 = time.perf_counter()
        hull, T_tcp_tool = self._tool_hull(), np.linalg.inv(g.T_tool_tcp)
        for _ in range(4):  # the lift's joint speeds add to the turn's where they overlap
            t_turn = earliest_joint_turn_start_s(self.ik.fk, q0, q_lift, q_turn, lift_s, turn_s, T_tcp_tool, hull,
                                                 self.table_height_m, cfg.turn_clearance_m)
            if t_turn is None:
                return self._no_combined_turn(wall0)
            ratio = joint_lift_turn_speed_ratio(q0, q_lift, q_turn, lift_s, t_turn, turn_s, dq_max) / SPEED_SHARE_JOINT_TURN
            if ratio <= 1.0:
                break
            turn_s *= min(ratio, 2.0)
        self._charge(time.perf_counter() - wall0, "lift_turn")
        t0, end = self.cell.time(), max(lift_s, t_turn + turn_s)
        while True:
            t = self.cell.time() - t0
            self.q_cmd = joint_lift_turn_q(q0, q_lift, q_turn, min(t, end), lift_s, t_turn, turn_s)
            self.tcp_target = self.ik.fk(self.q_cmd)
            self._tick()
            if not self._held():
                raise self._lost_grip("during the lift and turn")
            if t >= end:
                break
        self._event("turned", joint_space=True, during_lift=True, turn_start_s=t_turn, turn_s=turn_s)
        self._turned = True
        return True

    def _faster_joint_turn(self, T0: Array, R_goal: Array, lift_s: float, t_turn: float, turn_s: float,
                           hull: Array, T_tcp_tool: Array) -> Array | None:
        """For a Cartesian lift and turn that the joints stretch (``turn_s`` [s], timed by
        :func:`episode.lift_turn.timed_turn_s`: a turn whose straight path in the task space
        is a long way in joint space, the wrist winding near its singularity): the
        configuration (6,) [rad] that motion arrives in, to be reached by the joint-space
        turn instead, when that turn is at least 20 % faster and its sweep passes the
        planner's joint-turn checks (the tool and the wrist above the table, the tool off
        the arm, the elbow unfolded); else None. The end pose is the Cartesian motion's own
        (its configuration, each joint taken the nearer way round), so the carry the planner
        checked from there sweeps the same space."""
        from robot_handover.episode.lift_turn import joint_turn_duration_s, nearest_equivalent_q, tracked_lift_turn
        from robot_handover.planning.presentation import PresentationConfig, check_joint_turn

        cfg, pres = self.config, self.present
        q_lift = pres.info.get("q_lift")
        if q_lift is None:
            return None
        q_lift = np.asarray(q_lift, float)
        _, q_end = tracked_lift_turn(self.ik, self.q_cmd, T0, cfg.lift_height_m, R_goal, lift_s, t_turn, turn_s,
                                     np.asarray(self.kin.dq_max, float))
        T_end = self.ik.fk(q_end)
        T_want = lift_turn_pose(T0, cfg.lift_height_m, R_goal, max(lift_s, t_turn + turn_s), lift_s, t_turn, turn_s)
        if (np.linalg.norm(T_end[:3, 3] - T_want[:3, 3]) > 1e-3
                or angle_between_rotations(T_end[:3, :3], T_want[:3, :3]) > np.radians(0.5)):
            return None  # the tracker did not converge onto the turned pose
        # The same pose with each joint the nearer way round (a revolute joint at q + 2 pi
        # puts the arm where q does): the Cartesian tracker had wound the wrist 3.75 rad
        # one way where 2.53 rad the other way arrive in the same pose.
        q_end = nearest_equivalent_q(q_end, q_lift, self.kin.q_min, self.kin.q_max)
        peak = np.minimum(SPEED_SHARE_JOINT_TURN * np.asarray(self.kin.dq_max, float), cfg.turn_speed_rad_s)
        if joint_turn_duration_s(q_lift, q_end, peak) > 0.8 * turn_s:
            return None
        ok, _ = check_joint_turn(self.ik, q_lift, q_end, PresentationConfig(), T_tcp_tool, hull, self.table_height_m)
        return q_end if ok else None

    def _tool_hull(self) -> Array:
        """The tool's convex-hull vertices (N, 3) [m, tool frame], computed once."""
        if self._hull_tool is None:
            self._hull_tool = np.asarray(self.tool.mesh().convex_hull.vertices, float)
        return self._hull_tool

    def _turn(self) -> None:
        """001 §V-B: take the delivery orientation first, above the grasp and away from the
        person (the carry then rotates about world z only). With the gesture start this runs
        while the robot waits for the receiver, so the person does not wait for it."""
        assert self.present is not None
        if self._turned or not self.present.constraints.get("z_rotation_only"):
            return
        T_goal = self.present.T_world_tcp_present
        q_turn = self.present.info.get("q_turn")
        if q_turn is not None:
            # The planner found the Cartesian turn in place untrackable (joint speed, wrist
            # near the table) and checked a joint-space turn to this configuration instead.
            self._move_joints(np.asarray(q_turn, float))
            if not self._held():
                raise self._lost_grip("during the turn")
        else:
            T_re = self.ik.fk(self.q_cmd)
            T_re[:3, :3] = T_goal[:3, :3]
            self._move_line(T_re, check_held=True, turn_speed_rad_s=self.config.turn_speed_rad_s)
        self._event("turned", joint_space=q_turn is not None)
        self._turned = True

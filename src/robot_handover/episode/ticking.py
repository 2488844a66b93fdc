"""The episode's control tick and its book-keeping: the :class:`Ticking` part of
:class:`robot_handover.episode.runner.Episode`.

One tick commands the joints and the gripper, steps the cell, reads the joints, the wrist
and the gripper, observes the receiver's hand (the tracker's frames at its rate, the
gesture vote on each new one), samples the trace and checks the monitor and the tracking
error. Time the robot computes is time the person waits (``charge_compute_time``): the
robot holds still, ticking, for as long as perception and planning took.
"""

from __future__ import annotations

import time

import numpy as np
from numpy.typing import NDArray

from robot_handover.episode.constants import MOTION_TIMING_BUDGET_S, STALE_JOINT_STATE_S
from robot_handover.episode.failures import EpisodeFailure, Failure
from robot_handover.episode.result import PHASES
from robot_handover.geometry import R_to_quat, vec_norm
from robot_handover.planning.handle_first import palm_centre

Array = NDArray[np.float64]


class Ticking:
    """The tick, the hand's observation, compute charges, phases and events (methods of
    :class:`~robot_handover.episode.runner.Episode`, which holds the state they use)."""

    def _tick(self) -> None:
        c = self.cell
        c.command_joints(self.q_cmd)
        c.command_gripper(self.grip_close, self.grip_limit)
        c.step()
        js = c.joint_state()
        if c.time() - js.t > STALE_JOINT_STATE_S:
            raise EpisodeFailure(Failure.ROBOT_FAULT, f"the joint state is {1000 * (c.time() - js.t):.0f} ms old: the arm "
                                                "stops, holding what it holds")
        w = c.wrist_wrench()
        g = c.gripper_state()
        hand = self._observe_hand()
        p_palm = palm_centre(hand.keypoints_world) if hand.valid else np.full(3, np.nan)
        if hand.valid:
            if self._p_palm_seen is None or vec_norm(p_palm - self._p_palm_anchor) > self.config.hand_still_m:
                self._p_palm_anchor, self._t_palm_still = p_palm, js.t  # moved: still from now on
            if not self._palm_track or hand.t > self._palm_track[-1][0]:
                self._palm_track.append((float(hand.t), p_palm))
            self._p_palm_seen = p_palm
            self._t_palm_seen = js.t
            self._last_valid_hand = hand
        T_tcp = self.ik.fk(js.q)
        self._update_accel(T_tcp[:3, 3], js.t)
        row = dict(t=c.time(), q=js.q, q_cmd=self.q_cmd.copy(), tcp_pos=T_tcp[:3, 3], tcp_quat=R_to_quat(T_tcp[:3, :3]),
                   tcp_target_pos=self.tcp_target[:3, 3].copy(), wrench_force=w.force, wrench_torque=w.torque,
                   gripper_opening=g.opening_m, gripper_cmd=g.command, palm_pos=p_palm,
                   phase=PHASES.index(self.phase))
        if self.tare_empty is not None:
            added = w.force - self.tare_empty.force
            self._peak_added_force = max(self._peak_added_force, vec_norm(added))
            row["added_force_z"] = float(added[2])
        else:
            row["added_force_z"] = 0.0
        if self.monitor is not None:
            T_tool = self.monitor.tool_pose()
            if T_tool is not None:
                row["tool_pos"] = T_tool[:3, 3].copy()
                row["tool_quat"] = R_to_quat(T_tool[:3, :3])
            row.update({f"truth_{k}": v for k, v in self.monitor.sample().items()})
            v = self.monitor.violation()
            if v is not None:
                self.trace.add(**row)
                raise EpisodeFailure(*v)
        self.trace.add(**row)
        if self.frame_hook is not None:
            self.frame_hook(self)
        err = vec_norm(T_tcp[:3, 3] - self.tcp_target[:3, 3])
        if err > self.config.max_tracking_error_m and self.phase in ("descend", "lift", "transport", "retract", "home"):
            raise EpisodeFailure(Failure.IK_FAILED, f"TCP tracking error {err * 1000:.0f} mm in phase {self.phase}")

    def _observe_hand(self) -> "HandObservation":
        """The receiver's hand as the episode sees it this tick: the cell's observation, or
        the hand tracker's at its frame rate (held between frames, with its own stamp)."""
        if self.hand_tracker is None:
            self.hand = self.cell.receiver_hand()
            self._count_gesture(self.hand)
            return self.hand
        t = self.cell.time()
        if t + 1e-9 >= self._next_hand_t or self.hand is None:
            self.hand = self.hand_tracker.track(t, None, self.cell.receiver_hand())
            self._next_hand_t = t + 1.0 / self.config.hand_rate_hz
            self._count_gesture(self.hand)
        return self.hand

    def _count_gesture(self, h: "HandObservation") -> None:
        """Vote on each new tracked frame whether it shows the open palm (001 §V-A), from the
        lift on: the robot watches the receiver while it lifts and turns the tool
        (:class:`~robot_handover.perception.gesture_vote.GestureVote`)."""
        if not self.config.gesture_start or self.phase not in ("lift", "gesture") or h.t == self._gesture_frame_t:
            return
        from robot_handover.perception.hand import OPEN_PALM, classify_gesture

        self._gesture_frame_t = h.t
        self._gesture.update(h.valid, h.valid and classify_gesture(h.keypoints_world) == OPEN_PALM)

    def _charge(self, wall_s: float, what: str) -> None:
        """Hold still, ticking, for ``wall_s`` [s] of computation (honest time)."""
        wall_s = self._compute_delay_s(wall_s, what)
        if wall_s <= 0:
            return
        n = int(np.ceil(wall_s / self.cell.control_dt))
        for _ in range(n):
            self._tick()
        self.compute_charged_s += n * self.cell.control_dt
        self._event("compute_charged", stage=what, wall_s=float(wall_s))

    def _compute_delay_s(self, wall_s: float, what: str) -> float:
        """The simulated time [s] a computation of ``wall_s`` [s] of wall time costs: the
        measured one, the replayed one (``compute_charges_s``, in order) or the budget's;
        recorded for replay. 0 when compute time is not charged."""
        if not self.config.charge_compute_time:
            return 0.0
        given = self.config.compute_charges_s
        budget = self.config.compute_budget_s
        if budget is not None:
            wall_s = float(budget[0] if what == "perception" else budget[1] if what == "planning" else MOTION_TIMING_BUDGET_S)
        elif given is not None:
            k = self._n_charges
            wall_s = float(given[k]) if k < len(given) else 0.0
        self._n_charges += 1
        self.charges_s.append(float(wall_s))
        return float(wall_s)

    def _update_accel(self, p: Array, t: float) -> None:
        """TCP acceleration (3,) [m/s^2] from the measured joint positions' forward
        kinematics, by finite differences low-passed at ~25 Hz (a real arm would use an
        accelerometer at the wrist or the joint encoders the same way)."""
        dt = self.cell.control_dt
        if self._p_prev is not None:
            v = (p - self._p_prev) / dt
            if self._v_prev is not None:
                a = (v - self._v_prev) / dt
                alpha = dt / (dt + 1.0 / (2 * np.pi * 25.0))
                self.tcp_accel = self.tcp_accel + alpha * (a - self.tcp_accel)
            self._v_prev = v
        self._p_prev = p.copy()

    def _begin(self, phase: str) -> None:
        now = self.cell.time()
        if self.phases:
            self.phases[-1]["end_s"] = now
        self.phases.append({"name": phase, "start_s": now, "end_s": now, "wall_start": time.perf_counter()})
        self.phase = phase

    def _event(self, name: str, **info) -> None:
        self.events.append({"t": self.cell.time(), "event": name, **info})

    def _held(self) -> bool:
        """The robot still holds the tool: the pads stopped on it rather than closing fully."""
        assert self.grasp is not None
        opening = self.cell.gripper_state().opening_m
        return opening > self.config.hold_opening_ratio * self.grasp.width_m

    def _lost_grip(self, during: str) -> EpisodeFailure:
        """The failure for the tool leaving the gripper ``during`` a stage (e.g. "during
        transport"): ``pulled_out`` where the cell's monitor sees the receiver holding the
        tool (it drew the tool out of the fingers before the robot let go), else
        ``dropped``. The monitor only names the outcome; what the robot does is the same."""
        if self.monitor is not None and self.monitor.receiver_holds_tool():
            return EpisodeFailure(Failure.PULLED_OUT, f"the receiver drew the tool out of the gripper {during}")
        return EpisodeFailure(Failure.DROPPED, f"the tool slipped out of the gripper {during}")

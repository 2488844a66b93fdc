"""The episode's arm motions: joint moves (minimum-jerk or S-curve), straight TCP lines
tracked by IK within the joints' speed limits, waits and wrist averages: the
:class:`Motions` part of :class:`robot_handover.episode.runner.Episode`."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from robot_handover.episode.constants import MIN_JERK_PEAK
from robot_handover.episode.lift_turn import RAMP_SHARE, s_curve
from robot_handover.geometry import angle_between_rotations, make_T, min_jerk, quat_slerp, quat_to_R, R_to_quat
from robot_handover.signals import Wrench

Array = NDArray[np.float64]


class Motions:
    """Arm motions (methods of :class:`~robot_handover.episode.runner.Episode`, which holds
    the state they use)."""

    def _move_joints(self, q_goal: Array, speed_rad_s: float | None = None) -> None:
        q0 = self.q_cmd.copy()
        dist = float(np.max(np.abs(q_goal - q0)))
        speed = self.config.approach_speed_rad_s if speed_rad_s is None else speed_rad_s
        if self.config.joint_profile == "s-curve":
            duration, profile = max(0.5, dist / (speed * (1.0 - RAMP_SHARE))), s_curve
        else:
            duration, profile = max(0.5, MIN_JERK_PEAK * dist / speed), min_jerk
        t0 = self.cell.time()
        while True:
            s = (self.cell.time() - t0) / duration
            self.q_cmd = q0 + float(profile(min(s, 1.0))) * (q_goal - q0)
            self.tcp_target = self.ik.fk(self.q_cmd)
            self._tick()
            if s >= 1.0:
                break
        for _ in range(int(0.1 / self.cell.control_dt)):
            self._tick()

    def _move_line(self, T_goal: Array, check_held: bool = False, speed_m_s: float | None = None,
                   turn_speed_rad_s: float = 1.0) -> None:
        T0 = self.ik.fk(self.q_cmd)
        p0, q0 = T0[:3, 3], R_to_quat(T0[:3, :3])
        dist = float(np.linalg.norm(T_goal[:3, 3] - p0))
        ang = angle_between_rotations(T0[:3, :3], T_goal[:3, :3])
        speed = self.config.cartesian_speed_m_s if speed_m_s is None else speed_m_s
        duration = max(0.4, MIN_JERK_PEAK * dist / speed, MIN_JERK_PEAK * ang / turn_speed_rad_s)
        qg = R_to_quat(T_goal[:3, :3])
        s = 0.0
        while True:
            a = float(min_jerk(s))
            self.tcp_target = make_T(quat_to_R(quat_slerp(q0, qg, a)), p0 + a * (T_goal[:3, 3] - p0))
            over = self._ik_track()
            self._tick()
            if check_held and not self._held():
                raise self._lost_grip(f"during {self.phase}")
            if s >= 1.0:
                break
            # Where the joints cannot keep up (a pose near the wrist's singularity asks for more
            # than pi rad/s), the line's clock slows by as much: the TCP stays on the line at
            # the speed the arm can give, instead of falling behind its target (a 0.4 m/s
            # retreat from such a pose had ended ik_failed 50 mm behind, measured).
            s = min(1.0, s + self.cell.control_dt / duration / max(over, 1.0))

    def _ik_track(self) -> float:
        """Two IK steps toward ``tcp_target``; the joint change of the tick is scaled down
        as a whole (its direction kept, so the TCP stays on its path) to within each joint's
        speed limit: two steps of the largest joint's limit had commanded up to 3.4 rad/s
        on the UR5e's pi-rad/s wrist in a fast turn. Returns the factor by which the tick's
        joint change was too fast (<= 1: none)."""
        dt = self.cell.control_dt
        max_dq = float(np.max(self.kin.dq_max)) * dt
        q0 = self.q_cmd
        q = q0
        for _ in range(2):
            q, _, _ = self.ik.step(q, self.tcp_target, max_dq)
        dq = q - q0
        over = float(np.max(np.abs(dq) / (np.asarray(self.kin.dq_max, float) * dt)))
        self.q_cmd = q0 + dq / over if over > 1.0 else q
        return over

    def _track_carry(self) -> bool:
        """:meth:`_ik_track` for the carry's follower: where the joints cannot keep up
        (a path near the wrist's singularity asks for more than its limit), the target is
        taken back to where the joints got and the follower's speed scaled down, so that
        the carry slows down along its path instead of leaving the TCP behind its target
        (which had ended hammer carries ``ik_failed`` with the arm stopped holding 4.7 N).
        Returns True when it slowed the carry."""
        over = self._ik_track()
        if over <= 1.0:
            return False
        T = self.tcp_target.copy()
        T[:3, 3] = self.ik.fk(self.q_cmd)[:3, 3]
        self.tcp_target = T
        self._follower.scale(1.0 / over)
        return True

    def _wait(self, seconds: float) -> None:
        for _ in range(int(round(seconds / self.cell.control_dt))):
            self._tick()

    def _average_wrench(self, seconds: float, check_drift: bool = False) -> Wrench:
        """The wrist reading averaged over ``seconds`` [s] of ticks; with ``check_drift``
        (the tool held at rest) each tick also goes to the wrist's drift check."""
        fs, ts = [], []
        for _ in range(max(1, int(seconds / self.cell.control_dt))):
            self._tick()
            w = self.cell.wrist_wrench()
            fs.append(w.force)
            ts.append(w.torque)
            if check_drift and self.tare_empty is not None:
                self._check_wrist(float(self.tare_empty.force[2] - w.force[2]), self.hand)
        return Wrench(self.cell.time(), np.mean(fs, axis=0), np.mean(ts, axis=0))

"""The hand-off: the release controller run until it lets go (003), the gripper opened
clear of the receiver's hand and checked, the retreat: the :class:`Handoff` part of
:class:`robot_handover.episode.runner.Episode`.
"""

from __future__ import annotations

import numpy as np

from robot_handover.control.parts import ReleaseInputs
from robot_handover.episode.constants import OPEN_CLEAR_PER_SIDE_M, OPEN_ENOUGH_SHARE
from robot_handover.episode.failures import EpisodeFailure, Failure
from robot_handover.geometry import make_T, min_jerk
from robot_handover.planning.receiver_hand import HandleGeometry
from robot_handover.planning.release_opening import release_shift, release_shift_direction


class Handoff:
    """Release, open, retreat (methods of :class:`~robot_handover.episode.runner.Episode`,
    which holds the state they use)."""

    def _transfer(self) -> None:
        assert self.present is not None
        cfg = self.config
        self._begin("transfer")
        self._transfer_t0 = self.cell.time()
        if cfg.release_tare == "carry" and self.tare_carry is not None:
            # The load is measured against the carry's tare: no settling or new tare here, the
            # release follows the load from the first tick (003's controller runs through the
            # transfer; a receiver who already pulls is not kept waiting 0.25 s).
            self.tare_holding = self.tare_carry
        else:
            self._wait(cfg.settle_s)
            self.tare_holding = self._average_wrench(0.1)
        set_moment = getattr(self.release, "set_grasp_moment", None)
        if set_moment is not None:
            from robot_handover.robot.description import PAD_TORSIONAL_FRICTION_M

            set_moment(self._grasp_moment_arm(), PAD_TORSIONAL_FRICTION_M)
        est = getattr(self.release, "load_estimator", None)
        if est is not None and hasattr(est, "set_lever_arm"):
            # Load from a joint's torque (no wrist sensor, 003 eq 2): its lever arm at this pose.
            J = self.ik.jacobian(self.cell.joint_state().q)
            est.set_lever_arm(float(J[2, est.config.joint_index]))
        if est is not None and getattr(est, "name", "wrist") != "wrist":
            # A joint's torque (or position error) is tared at the release's first reading,
            # the whole weight held then: taken while the just-stopped arm still rang, the
            # tare was off by the ringing and the settled arm read as the load gone (a release
            # with nobody holding the tool, measured). The arm settles first.
            self._wait(cfg.settle_s)
        self.release.reset(self.tool.mass_kg, self.cell.time())
        t_end = self.cell.time() + cfg.transfer_timeout_s
        # The handover location is wherever the transport ended (the planned pose, or
        # where the receiver met the tool on the way).
        T_goal = self.tcp_target.copy()
        last_fault = ""
        while self.cell.time() < t_end:
            js = self.cell.joint_state()
            T_tcp = self.ik.fk(js.q)
            near = float(np.linalg.norm(T_tcp[:3, 3] - T_goal[:3, 3])) < cfg.near_goal_tol_m
            inp = ReleaseInputs(self.cell.time(), self.cell.wrist_wrench(), self.tare_holding, js,
                                self.cell.gripper_state(), near, self.tcp_accel.copy(),
                                self._hand_at_handle() and self._arm_still()
                                and (self._hand_wraps() or not cfg.release_needs_holding_hand))
            rc = self.release.step(inp)
            if rc.fault and rc.fault != last_fault:  # once per fault, not once per tick
                self._event("release_fault", fault=rc.fault)
            last_fault = rc.fault or ""
            self.grip_close = rc.close
            self.grip_limit = rc.force_limit_n
            self._tick()
            if rc.released:
                self.released_at = self.cell.time()
                self._event("released", by=getattr(self.release, "released_by", ""))
                break
            if not self._held() and self.monitor is not None and self.monitor.receiver_holds_tool() is False:
                raise EpisodeFailure(Failure.DROPPED, "the tool slipped out of the gripper while waiting for the receiver")
        else:
            raise EpisodeFailure(Failure.TIMEOUT, f"the receiver did not take the tool within {cfg.transfer_timeout_s:.1f} s")
        self._open_clear_of_hand(cfg.open_s)
        self._check_opened()

    def _check_opened(self, timeout_s: float = 0.6, share: float = 0.8) -> None:
        """Wait up to ``timeout_s`` [s] for the fingers to reach ``share`` of the full opening;
        a gripper that does not open (stalled) would otherwise retreat with the tool in its
        fingers and drag the receiver's hand: the arm stops instead (``gripper_fault``)."""
        w_open = share * float(self.kin.gripper_max_opening_m)
        for _ in range(int(round(timeout_s / self.cell.control_dt))):
            if self.cell.gripper_state().opening_m >= w_open:
                return
            self._tick()
        w = self.cell.gripper_state().opening_m
        raise EpisodeFailure(Failure.GRIPPER_FAULT, f"the gripper opened to {1000 * w:.0f} mm of the {1000 * w_open:.0f} mm "
                                              "it was told to: the arm stops, the tool still gripped")

    def _open_clear_of_hand(self, seconds: float) -> None:
        """Open the gripper for ``seconds`` [s]; where the handle runs out past a pad toward
        the receiver's hand (``planning.release_opening``), the TCP follows the measured
        opening along the closing axis away from the hand, so the finger on the hand's side
        stays where it was (the presentation planner checks the same motion)."""
        T0 = self.ik.fk(self.q_cmd)
        w0 = self.cell.gripper_state().opening_m
        direction = np.zeros(3)
        if self.grasp is not None and self._p_palm_seen is not None:
            try:
                handle = HandleGeometry.of(self.tool)
            except ValueError:
                handle = None
            if handle is not None:
                T_world_tool = T0 @ np.linalg.inv(np.asarray(self.grasp.T_tool_tcp, float))
                direction = release_shift_direction(T0, self._p_palm_seen, T_world_tool[:3, :3] @ handle.axis, w0)
        shift = bool(np.any(direction))
        if shift:
            self._event("release_shift", direction=[float(v) for v in direction])
        w_open = float(self.kin.gripper_max_opening_m)
        # Wide enough to back out: 80 % of the opening and the held part's width plus 10 mm a
        # side, never beyond 98 % of the opening (else the whole opening time is waited).
        w_clear = max(OPEN_ENOUGH_SHARE * w_open, w0 + 2.0 * OPEN_CLEAR_PER_SIDE_M)
        w_clear = w_clear if w_clear <= 0.98 * w_open else np.inf
        n = int(round(seconds / self.cell.control_dt))
        for i in range(n):
            if shift:
                # The opening eases over the first 3/4 of the time (minimum jerk, the command
                # read as a linear opening): a step would open the fingers at full speed and
                # the TCP, following them, would jerk the gripper's mass (a 37-46 N
                # wrist-force spike for 10 ms, measured).
                w_des = w0 + (w_open - w0) * float(min_jerk((i + 1) / (0.75 * n)))
                self.grip_close = float(np.clip(1.0 - w_des / w_open, 0.0, 1.0))
                T = T0.copy()
                T[:3, 3] = T0[:3, 3] + release_shift(direction, w0, self.cell.gripper_state().opening_m)
                self.tcp_target = T
                self._ik_track()
            else:
                self.grip_close = 0.0
            self._tick()
            if not shift and self.cell.gripper_state().opening_m >= w_clear:
                # Open enough to back out past the part: the retreat starts now instead of
                # after the whole opening time (a receiver lifting the tool out had met the
                # waiting pad with the blade, a 2-4 N knock that their hand felt).
                break
        self.grip_close = 0.0

    def _grasp_moment_arm(self) -> float:
        """Lever arm [m] of the tool's weight about the pads' closing axis, at the current pose."""
        assert self.grasp is not None
        T_tcp = self.ik.fk(self.cell.joint_state().q)
        T_tool = T_tcp @ np.linalg.inv(self.grasp.T_tool_tcp)
        r = T_tool[:3, :3] @ np.asarray(self.tool.com_tool_m, float) + T_tool[:3, 3] - T_tcp[:3, 3]
        y = T_tcp[:3, 1]
        moment_per_newton = np.cross(r, np.array([0.0, 0.0, -1.0]))
        return float(abs(np.dot(moment_per_newton, y)))

    def _go_home(self, speed_rad_s: float | None) -> None:
        """Home along a joint-space route clear of the robot itself
        (:func:`planning.home_route.home_route`); where there is none the arm stays where the
        retreat left it, clear of the receiver, and says so (``home_blocked``)."""
        from robot_handover.planning.home_route import home_route

        route = home_route(self.ik, self.q_cmd, self.kin.q_home)
        if route is None:
            self._event("home_blocked", q=self.q_cmd.tolist())
            return
        if len(route) > 1:
            self._event("home_detour", legs=len(route))
        for q in route:
            self._move_joints(q, speed_rad_s=speed_rad_s)

    def _retract(self) -> None:
        cfg = self.config
        self._begin("retract")
        from robot_handover.planning.presentation import retreat_points

        T = self.ik.fk(self.q_cmd)
        for p in retreat_points(T, self.kin.p_world_base, cfg.retract_back_m, cfg.retract_m, 0.05):
            if float(np.linalg.norm(p - self.tcp_target[:3, 3])) > 1e-6:
                self._move_line(make_T(T[:3, :3], p), speed_m_s=cfg.retract_speed_m_s)
        self._begin("home")
        self._go_home(cfg.home_speed_rad_s)
        if self.monitor is not None:
            if self.monitor.tool_dropped():
                raise EpisodeFailure(Failure.DROPPED, "the tool fell after the release")
            if self.monitor.receiver_holds_tool() is False:
                raise EpisodeFailure(Failure.RELEASED_WITHOUT_RECEIVER, "the gripper opened but the receiver does not hold the tool")

"""One handover as a sequence of stages, run against the ``robot`` interfaces.

Stages: perceive → plan → approach → descend → close → lift → transport →
transfer → retract. The plan, the transport and the release are replaceable
parts (``planning``, :class:`TransportController`, :class:`ReleasePolicy`).
This module never imports the simulator: the same episode drives a real robot.
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass, field, is_dataclass

import numpy as np
from numpy.typing import NDArray

from robot_handover.kinematics.ik import DampedLeastSquaresIK
from robot_handover.control.parts import ReleaseInputs, ReleasePolicy, TransportController
from robot_handover.episode.failures import EpisodeFailure
from robot_handover.perception.locator import ToolLocator
from robot_handover.geometry import make_T, min_jerk, quat_slerp, quat_to_R, R_to_quat, angle_between_rotations
from robot_handover.planning.grasp_topdown import TopDownGraspConfig
from robot_handover.planning.handle_first import HandoverPointConfig, palm_centre
from robot_handover.planning.planner import HandleFirstPlanner, HandoverPlanner, PlanningContext
from robot_handover.planning.plans import GraspPlan, PresentationPlan
from robot_handover.planning.receiver_hand import HandleGeometry
from robot_handover.planning.release_opening import release_shift, release_shift_direction
from robot_handover.robot.interface import CellMonitor, RobotCell
from robot_handover.signals import Wrench
from robot_handover.tools.model import ToolModel

Array = NDArray[np.float64]
G = 9.81
PHASES: tuple[str, ...] = ("perceive", "plan", "approach", "descend", "close", "lift", "transport", "transfer", "retract")


@dataclass(frozen=True)
class EpisodeConfig:
    """Timing and geometry of one handover.

    Attributes:
        handover_point_m: fixed handover location [m]; None: on the base→palm line at the
            safety distance (001 §V-B).
        handover: handover-location rule. grasp: grasp rule (of the default planner).
        task: the receiver's next task (for task-oriented planners), or None.
        T_world_manipulandum: the manipulandum's pose (4x4 nested tuples) when known (level III).
        approach_speed_rad_s: mean joint speed of joint-space moves [rad/s].
        cartesian_speed_m_s: mean TCP speed of straight-line moves [m/s].
        close_s: time given to the gripper to close [s].
        lift_height_m: lift above the grasp before transport [m].
        settle_s: still time at the handover pose before the tare [s].
        transfer_timeout_s: longest wait at the handover pose for the receiver [s].
        open_s: time for the gripper to open after the release [s].
        retract_m: retreat of the TCP after the release [m].
        near_goal_tol_m: TCP distance to the handover pose counted as "near the goal" [m].
        hold_opening_ratio: the tool counts as held while the pad opening stays above this
            share of the grasped width [-].
        max_tracking_error_m: TCP tracking error that stops the arm [m].
        transport_timeout_s: longest transport [s].
        met_speed_m_s / met_distance_m: the transport ends early when the commanded TCP
            speed is below ``met_speed_m_s`` [m/s] while the palm is within
            ``met_distance_m`` [m] of the handle (the receiver met the tool on the way).
    """

    handover_point_m: tuple[float, float, float] | None = None
    handover: HandoverPointConfig = HandoverPointConfig()
    grasp: TopDownGraspConfig = TopDownGraspConfig()
    task: str | None = None
    T_world_manipulandum: tuple | None = None
    approach_speed_rad_s: float = 1.4
    cartesian_speed_m_s: float = 0.15
    close_s: float = 0.6
    lift_height_m: float = 0.12
    settle_s: float = 0.15
    transfer_timeout_s: float = 8.0
    open_s: float = 0.4
    retract_m: float = 0.12
    near_goal_tol_m: float = 0.02
    hold_opening_ratio: float = 0.6
    max_tracking_error_m: float = 0.05
    transport_timeout_s: float = 20.0
    met_speed_m_s: float = 0.02
    met_distance_m: float = 0.06


@dataclass
class EpisodeResult:
    """Everything an episode produced (written to disk by :mod:`robot_handover.eval.record`)."""

    success: bool
    failure: str | None
    failure_detail: str
    metrics: dict[str, float]
    phases: list[dict]
    events: list[dict]
    trace: dict[str, Array]
    plans: dict
    config: dict


def _handle_centre(tool: ToolModel) -> tuple[Array, Array]:
    from robot_handover.planning.planner import handle_centre_and_axis

    return handle_centre_and_axis(tool)


class _Trace:
    """Per-tick samples, appended to Python lists (cheap) and stacked at the end."""

    def __init__(self) -> None:
        self.cols: dict[str, list] = {}

    def add(self, **values) -> None:
        for k, v in values.items():
            self.cols.setdefault(k, []).append(v)

    def arrays(self) -> dict[str, Array]:
        return {k: np.asarray(v) for k, v in self.cols.items()}


def _config_dict(obj) -> dict:
    if is_dataclass(obj):
        return {k: _config_dict(v) for k, v in asdict(obj).items()}
    if isinstance(obj, dict):
        return {k: _config_dict(v) for k, v in obj.items()}
    if isinstance(obj, (tuple, list)):
        return [_config_dict(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, (np.floating, np.integer)):
        return obj.item()
    return obj


class Episode:
    """Runs one handover. Construct, then :meth:`run` once."""

    def __init__(self, cell: RobotCell, tool: ToolModel, locator: ToolLocator, transport: TransportController,
                 release: ReleasePolicy, monitor: CellMonitor | None = None, config: EpisodeConfig = EpisodeConfig(),
                 table_height_m: float = 0.75, frame_hook=None, planner: HandoverPlanner | None = None) -> None:
        self.cell = cell
        self.tool = tool
        self.locator = locator
        self.transport = transport
        self.release = release
        self.monitor = monitor
        self.config = config
        self.table_height_m = table_height_m
        self.kin = cell.kinematics()
        self.ik = DampedLeastSquaresIK(self.kin)
        self.trace = _Trace()
        self.phases: list[dict] = []
        self.events: list[dict] = []
        self.phase = ""
        self.q_cmd = cell.joint_state().q_cmd.copy()
        self.grip_close = 0.0
        self.grip_limit: float | None = None
        self.tcp_target = self.ik.fk(self.q_cmd)
        self.tare_empty: Wrench | None = None
        self.tare_holding: Wrench | None = None
        self.grasp: GraspPlan | None = None
        self.present: PresentationPlan | None = None
        self.released_at: float | None = None
        self.frame_hook = frame_hook
        self.planner = planner if planner is not None else HandleFirstPlanner(config.grasp)
        self._peak_added_force = 0.0
        self._p_prev: Array | None = None
        self._v_prev: Array | None = None
        self.tcp_accel = np.zeros(3)
        self.tare_carry: Wrench | None = None
        self._carry_loads: list[float] = []
        self._p_palm_seen: Array | None = None

    # ------------------------------------------------------------------ ticking
    def _tick(self) -> None:
        c = self.cell
        c.command_joints(self.q_cmd)
        c.command_gripper(self.grip_close, self.grip_limit)
        c.step()
        js = c.joint_state()
        w = c.wrist_wrench()
        g = c.gripper_state()
        hand = c.receiver_hand()
        p_palm = palm_centre(hand.keypoints_world) if hand.valid else np.full(3, np.nan)
        if hand.valid:
            self._p_palm_seen = p_palm
        T_tcp = self.ik.fk(js.q)
        self._update_accel(T_tcp[:3, 3], js.t)
        row = dict(t=js.t, q=js.q, q_cmd=self.q_cmd.copy(), tcp_pos=T_tcp[:3, 3], tcp_quat=R_to_quat(T_tcp[:3, :3]),
                   tcp_target_pos=self.tcp_target[:3, 3].copy(), wrench_force=w.force, wrench_torque=w.torque,
                   gripper_opening=g.opening_m, gripper_cmd=g.command, palm_pos=p_palm,
                   phase=PHASES.index(self.phase))
        if self.tare_empty is not None:
            added = w.force - self.tare_empty.force
            self._peak_added_force = max(self._peak_added_force, float(np.linalg.norm(added)))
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
        err = float(np.linalg.norm(T_tcp[:3, 3] - self.tcp_target[:3, 3]))
        if err > self.config.max_tracking_error_m and self.phase in ("descend", "lift", "transport", "retract"):
            raise EpisodeFailure("ik_failed", f"TCP tracking error {err * 1000:.0f} mm in phase {self.phase}")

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

    # ------------------------------------------------------------------ motions
    def _move_joints(self, q_goal: Array) -> None:
        q0 = self.q_cmd.copy()
        dist = float(np.max(np.abs(q_goal - q0)))
        duration = max(0.5, 1.875 * dist / self.config.approach_speed_rad_s)
        t0 = self.cell.time()
        while True:
            s = (self.cell.time() - t0) / duration
            self.q_cmd = q0 + float(min_jerk(s)) * (q_goal - q0)
            self.tcp_target = self.ik.fk(self.q_cmd)
            self._tick()
            if s >= 1.0:
                break
        for _ in range(int(0.1 / self.cell.control_dt)):
            self._tick()

    def _move_line(self, T_goal: Array, check_held: bool = False) -> None:
        T0 = self.ik.fk(self.q_cmd)
        p0, q0 = T0[:3, 3], R_to_quat(T0[:3, :3])
        dist = float(np.linalg.norm(T_goal[:3, 3] - p0))
        ang = angle_between_rotations(T0[:3, :3], T_goal[:3, :3])
        duration = max(0.4, 1.875 * dist / self.config.cartesian_speed_m_s, 1.875 * ang / 1.0)
        t0 = self.cell.time()
        qg = R_to_quat(T_goal[:3, :3])
        while True:
            s = (self.cell.time() - t0) / duration
            a = float(min_jerk(s))
            self.tcp_target = make_T(quat_to_R(quat_slerp(q0, qg, a)), p0 + a * (T_goal[:3, 3] - p0))
            self._ik_track()
            self._tick()
            if check_held and not self._held():
                raise EpisodeFailure("dropped", f"the tool slipped out of the gripper during {self.phase}")
            if s >= 1.0:
                break

    def _ik_track(self) -> None:
        max_dq = float(np.max(self.kin.dq_max)) * self.cell.control_dt
        for _ in range(2):
            self.q_cmd, _, _ = self.ik.step(self.q_cmd, self.tcp_target, max_dq)

    def _wait(self, seconds: float) -> None:
        for _ in range(int(round(seconds / self.cell.control_dt))):
            self._tick()

    def _average_wrench(self, seconds: float) -> Wrench:
        fs, ts = [], []
        for _ in range(max(1, int(seconds / self.cell.control_dt))):
            self._tick()
            w = self.cell.wrist_wrench()
            fs.append(w.force)
            ts.append(w.torque)
        return Wrench(self.cell.time(), np.mean(fs, axis=0), np.mean(ts, axis=0))

    # ------------------------------------------------------------------ stages
    def _perceive(self):
        self._begin("perceive")
        est = self.locator.locate(self.cell, self.tool)
        info: dict = {k: v for k, v in est.info.items() if isinstance(v, (int, float, str))}
        truth = self.monitor.tool_pose() if self.monitor is not None else None
        if est.ok:
            info["T_world_tool_est"] = np.asarray(est.T_world_tool, float).round(6).tolist()
        if truth is not None and est.ok:
            info["T_world_tool_true"] = np.asarray(truth, float).round(6).tolist()
            info["pose_error_m"] = float(np.linalg.norm(est.T_world_tool[:3, 3] - truth[:3, 3]))
            info["pose_error_deg"] = float(np.degrees(angle_between_rotations(est.T_world_tool[:3, :3], truth[:3, :3])))
        self._event("tool_located", ok=bool(est.ok), **info)
        if not est.ok:
            raise EpisodeFailure("perception_failed", est.reason)
        return est

    def _plan(self, T_world_tool: Array) -> None:
        self._begin("plan")
        cfg = self.config
        hand = self.cell.receiver_hand()
        if not hand.valid:
            raise EpisodeFailure("receiver_lost", "the receiver's hand is not tracked at planning time")
        ctx = PlanningContext(self.tool, T_world_tool, palm_centre(hand.keypoints_world),
                              None if cfg.handover_point_m is None else np.asarray(cfg.handover_point_m, float),
                              self.table_height_m, self.kin, self.ik, cfg.task,
                              None if cfg.T_world_manipulandum is None else np.asarray(cfg.T_world_manipulandum, float),
                              cfg.handover, getattr(self.cell, "p_world_receiver_body", None))
        t0 = time.perf_counter()
        g, pres = self.planner.plan(ctx)
        self._event("planned", wall_s=time.perf_counter() - t0, strategy=pres.strategy, level=pres.level)
        self.grasp, self.present = g, pres
        if not g.feasible:
            raise EpisodeFailure(g.failure, g.reason)
        if not pres.feasible:
            raise EpisodeFailure(pres.failure, pres.reason)
        configure = getattr(self.transport, "configure", None)
        if pres.constraints and configure is not None:
            configure(**pres.constraints)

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
            raise EpisodeFailure("grasp_failed", f"the pads closed to {self.cell.gripper_state().opening_m * 1000:.1f} mm "
                                                 f"on a {g.width_m * 1000:.1f} mm part")
        self._begin("lift")
        T_lift = g.T_world_tcp_grasp.copy()
        T_lift[2, 3] += cfg.lift_height_m
        self._move_line(T_lift, check_held=True)
        w = self._average_wrench(0.1)
        load = float(self.tare_empty.force[2] - w.force[2])
        self._event("lifted", load_n=load, expected_n=self.tool.mass_kg * G, tare_z=float(self.tare_empty.force[2]), w_z=float(w.force[2]))
        if not self._held() or load < 0.3 * self.tool.mass_kg * G:
            raise EpisodeFailure("grasp_failed", f"after lifting the wrist sees {load:.2f} N of the tool's "
                                                 f"{self.tool.mass_kg * G:.2f} N")

    def _transport(self) -> None:
        assert self.present is not None and self.grasp is not None
        T_goal = self.present.T_world_tcp_present
        if self.present.constraints.get("z_rotation_only"):
            # Paper 001 §V-B: take the delivery orientation first, then move with rotations
            # about world z only; the turn happens above the grasp, away from the person.
            self._begin("transport")
            q_turn = self.present.info.get("q_turn")
            if q_turn is not None:
                # The planner found the Cartesian turn in place untrackable (joint speed, wrist
                # near the table) and checked a joint-space turn to this configuration instead.
                self._move_joints(np.asarray(q_turn, float))
                if not self._held():
                    raise EpisodeFailure("dropped", "the tool slipped out of the gripper during the turn")
            else:
                T_re = self.ik.fk(self.q_cmd)
                T_re[:3, :3] = T_goal[:3, :3]
                self._move_line(T_re, check_held=True)
            self._event("turned", joint_space=q_turn is not None)
        else:
            self._begin("transport")
        configure = getattr(self.transport, "configure", None)
        if configure is not None:
            c, _ = _handle_centre(self.tool)
            p_tcp_h = (np.linalg.inv(self.grasp.T_tool_tcp) @ np.append(c, 1.0))[:3]
            try:
                configure(p_tcp_handover_point=tuple(float(x) for x in p_tcp_h))
            except ValueError:
                pass  # a transport without that setting
        try:
            self.transport.reset(self.ik.fk(self.q_cmd), T_goal, self.cell.time())
        except ValueError as exc:
            raise EpisodeFailure("transport_refused", str(exc)) from None
        wants_force = "f_ext_world_n" in getattr(self.transport.step, "__code__", type("c", (), {"co_varnames": ()})).co_varnames
        self.tare_carry = self._average_wrench(0.02)
        t0 = self.cell.time()
        t_limit = t0 + self.config.transport_timeout_s
        c_tool, _ = _handle_centre(self.tool)
        p_tcp_handle = (np.linalg.inv(self.grasp.T_tool_tcp) @ np.append(c_tool, 1.0))[:3]
        while True:
            hand = self.cell.receiver_hand()
            if wants_force:
                f_ext = self.cell.wrist_wrench().force - self.tare_carry.force
                cmd = self.transport.step(self.cell.time(), hand, T_goal, f_ext_world_n=f_ext)
            else:
                cmd = self.transport.step(self.cell.time(), hand, T_goal)
            self.tcp_target = cmd.T_world_tcp_desired
            self._ik_track()
            self._tick()
            w = self.cell.wrist_wrench()
            if self.tare_empty is not None:
                self._carry_loads.append(float(self.tare_empty.force[2] - w.force[2]))
            if not self._held():
                raise EpisodeFailure("dropped", "the tool slipped out of the gripper during transport")
            if cmd.done:
                break
            if self._met_on_the_way(cmd, hand, p_tcp_handle, t0):
                self._event("met_before_goal", distance_to_goal_m=float(np.linalg.norm(
                    self.tcp_target[:3, 3] - T_goal[:3, 3])))
                break
            if self.cell.time() > t_limit:
                raise EpisodeFailure("timeout", f"transport did not reach the handover pose within "
                                                f"{self.config.transport_timeout_s:.0f} s")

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

    def _transfer(self) -> None:
        assert self.present is not None
        cfg = self.config
        self._begin("transfer")
        self._wait(cfg.settle_s)
        self.tare_holding = self._average_wrench(0.1)
        set_moment = getattr(self.release, "set_grasp_moment", None)
        if set_moment is not None:
            from robot_handover.robot.description import PAD_TORSIONAL_FRICTION_M

            set_moment(self._grasp_moment_arm(), PAD_TORSIONAL_FRICTION_M)
        self.release.reset(self.tool.mass_kg, self.cell.time())
        t_end = self.cell.time() + cfg.transfer_timeout_s
        # The handover location is wherever the transport ended (the planned pose, or
        # where the receiver met the tool on the way).
        T_goal = self.tcp_target.copy()
        while self.cell.time() < t_end:
            js = self.cell.joint_state()
            T_tcp = self.ik.fk(js.q)
            near = float(np.linalg.norm(T_tcp[:3, 3] - T_goal[:3, 3])) < cfg.near_goal_tol_m
            inp = ReleaseInputs(self.cell.time(), self.cell.wrist_wrench(), self.tare_holding, js,
                                self.cell.gripper_state(), near, self.tcp_accel.copy())
            rc = self.release.step(inp)
            if rc.fault:
                self._event("release_fault", fault=rc.fault)
            self.grip_close = rc.close
            self.grip_limit = rc.force_limit_n
            self._tick()
            if rc.released:
                self.released_at = self.cell.time()
                self._event("released")
                break
            if not self._held() and self.monitor is not None and self.monitor.receiver_holds_tool() is False:
                raise EpisodeFailure("dropped", "the tool slipped out of the gripper while waiting for the receiver")
        else:
            raise EpisodeFailure("timeout", f"the receiver did not take the tool within {cfg.transfer_timeout_s:.1f} s")
        self._open_clear_of_hand(cfg.open_s)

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

    def _retract(self) -> None:
        cfg = self.config
        self._begin("retract")
        T = self.ik.fk(self.q_cmd)
        back = T[:3, 3] - self.kin.p_world_base
        back[2] = 0.0
        back = -back / max(np.linalg.norm(back), 1e-9)
        T_r = T.copy()
        T_r[:3, 3] += cfg.retract_m * back + np.array([0, 0, 0.05])
        self._move_line(T_r)
        self._move_joints(self.kin.q_home)
        if self.monitor is not None:
            if self.monitor.tool_dropped():
                raise EpisodeFailure("dropped", "the tool fell after the release")
            if self.monitor.receiver_holds_tool() is False:
                raise EpisodeFailure("released_without_receiver", "the gripper opened but the receiver does not hold the tool")

    # ------------------------------------------------------------------ run
    def run(self) -> EpisodeResult:
        wall0 = time.perf_counter()
        failure, detail = None, ""
        plan_wall = 0.0
        try:
            est = self._perceive()
            self._plan(est.T_world_tool)
            plan_wall = time.perf_counter() - wall0
            self._grasp()
            self._transport()
            self._transfer()
            self._retract()
        except EpisodeFailure as f:
            failure, detail = f.reason, f.detail
            self._event("failure", reason=f.reason, detail=f.detail)
            # Fail safe: stop the arm where it is and keep holding whatever is held.
            self.q_cmd = self.cell.joint_state().q.copy()
            if plan_wall == 0.0:
                plan_wall = time.perf_counter() - wall0
        if self.phases:
            self.phases[-1]["end_s"] = self.cell.time()
        wall = time.perf_counter() - wall0
        for p in self.phases:
            p["duration_s"] = p["end_s"] - p["start_s"]
            p.pop("wall_start", None)
        metrics = self._metrics(wall, plan_wall)
        plans = {}
        if self.grasp is not None:
            plans["grasp"] = {"feasible": self.grasp.feasible, "reason": self.grasp.reason, "part": self.grasp.part,
                              "width_m": self.grasp.width_m, "T_tool_tcp": self.grasp.T_tool_tcp.tolist(),
                              "T_world_tcp_grasp": self.grasp.T_world_tcp_grasp.tolist()}
        if self.present is not None:
            plans["presentation"] = {"feasible": self.present.feasible, "reason": self.present.reason,
                                     "strategy": self.present.strategy,
                                     "p_world_handover_m": self.present.p_world_handover.tolist(),
                                     "T_world_tool_present": self.present.T_world_tool_present.tolist()}
        return EpisodeResult(failure is None, failure, detail, metrics, self.phases, self.events,
                             self.trace.arrays(), plans, _config_dict(self.config))

    def _metrics(self, wall: float, plan_wall: float) -> dict[str, float]:
        sim_t = self.cell.time()
        m: dict[str, float] = {
            "episode_sim_time_s": sim_t,
            "episode_wall_time_s": wall,
            "planning_wall_time_s": plan_wall,
            "execution_wall_time_s": wall - plan_wall,
            "real_time_factor": sim_t / max(wall - plan_wall, 1e-9),
            "peak_wrist_force_n": self._peak_added_force,
            "tool_weight_n": self.tool.mass_kg * G,
        }
        for p in self.phases:
            m[f"phase_{p['name']}_s"] = p["duration_s"]
        if self._carry_loads:
            m["carry_load_median_n"] = float(np.median(self._carry_loads))
        tr = self.trace.cols
        if self.released_at is not None and self.tare_empty is not None and "added_force_z" in tr:
            t = np.asarray(tr["t"])
            after = np.asarray(tr["added_force_z"])[t > self.released_at + self.config.open_s * 0.75]
            if after.size:
                m["post_release_load_n"] = float(-np.median(after))
        if self.released_at is not None:
            m["release_time_s"] = self.released_at
        if self.monitor is not None:
            m.update(self.monitor.summary())
        return m

"""One handover as a sequence of stages, run against the ``robot`` interfaces.

Stages: perceive → plan → approach → descend → close → lift → gesture →
transport → transfer → retract. The plan, the transport, the release and the hand
tracker are replaceable parts (``planning``, :class:`TransportController`,
:class:`ReleasePolicy`, ``perception.hand_backends.HandTracker``). This module never
imports the simulator: the same episode drives a real robot.

Time the robot computes is time the person waits (``charge_compute_time``): the
robot holds still, ticking, for as long as perception and planning took in wall time,
so the simulated clock (and the receiver, who lives on it) sees the delay.

With ``gesture_start`` the robot, holding the lifted tool, waits for the receiver's
open palm (001 §V-A: the handover starts on the person's gesture) before it carries
the tool; the hand as the episode sees it is the tracker's (noise, latency, dropouts),
read at the tracker's frame rate.
"""

from __future__ import annotations

import time
from collections import deque
from dataclasses import asdict, dataclass, is_dataclass

import numpy as np
from numpy.typing import NDArray

from robot_handover.kinematics.ik import DampedLeastSquaresIK
from robot_handover.control.parts import ReleasePolicy, TransportController
from robot_handover.control.carry_follower import CarryFollower
from robot_handover.control.speed_separation import SpeedSeparationConfig
from robot_handover.control.wrist_drift import WristDriftConfig, WristDriftMonitor
from robot_handover.episode.carry import Carry
from robot_handover.episode.constants import G, MIN_JERK_PEAK, MOTION_TIMING_BUDGET_S, STALE_JOINT_STATE_S
from robot_handover.episode.failures import EpisodeFailure, Failure
from robot_handover.episode.handoff import Handoff
from robot_handover.episode.lift import LiftAndTurn
from robot_handover.episode.lift_turn import RAMP_SHARE, s_curve
from robot_handover.perception.gesture_vote import GestureVote
from robot_handover.perception.locator import ToolEstimate, ToolLocator
from robot_handover.geometry import make_T, min_jerk, quat_slerp, quat_to_R, R_to_quat, angle_between_rotations
from robot_handover.planning.grasp_topdown import TopDownGraspConfig
from robot_handover.planning.handle_first import HandoverPointConfig, palm_centre
from robot_handover.planning.planner import HandleFirstPlanner, HandoverPlanner, PlanningContext
from robot_handover.planning.plans import GraspPlan, PresentationPlan
from robot_handover.planning.receiver_hand import HandleGeometry
from robot_handover.robot.interface import CellMonitor, RobotCell
from robot_handover.signals import Wrench
from robot_handover.tools.model import ToolModel

Array = NDArray[np.float64]
#: The episode's phases in order ("retract": the retreat from the receiver's hand; "home":
#: the joint move back to the home configuration, away from the person).
PHASES: tuple[str, ...] = ("perceive", "plan", "approach", "descend", "close", "lift", "gesture", "transport", "transfer",
                           "retract", "home")


@dataclass(frozen=True)
class EpisodeConfig:
    """Timing and geometry of one handover.

    Attributes:
        handover_point_m: fixed handover location [m]; None: on the base→palm line at the
            safety distance (001 §V-B).
        handover: handover-location rule. grasp: grasp rule (of the default planner).
        task: the receiver's next task (for task-oriented planners), or None.
        T_world_manipulandum: the manipulandum's pose (4x4 nested tuples) when known (level III).
        approach_speed_rad_s: peak joint speed of joint-space moves [rad/s].
        joint_profile: the speed profile of joint-space moves: "min-jerk" (peak 1.875 x the
            mean speed) or "s-curve" (raised-cosine ramps over 30 % of the time each, then
            cruise: peak 1.43 x the mean, so ~24 % shorter at the same peak speed).
        cartesian_speed_m_s: mean TCP speed of straight-line moves [m/s].
        close_s: time given to the gripper to close [s].
        lift_height_m: lift above the grasp before transport [m].
        settle_s: still time at the handover pose before the tare [s].
        transfer_timeout_s: longest wait at the handover pose for the receiver [s].
        open_s: time for the gripper to open after the release [s].
        retract_m: retreat of the TCP after the release [m] (toward the base, 5 cm up).
        retract_back_m: before it, the TCP backs out of the grasp along its approach axis
            by this [m] (``planning.presentation.retreat_points``).
        near_goal_tol_m: TCP distance to the handover pose counted as "near the goal" [m].
        hold_opening_ratio: the tool counts as held while the pad opening stays above this
            share of the grasped width [-].
        max_tracking_error_m: TCP tracking error that stops the arm [m].
        transport_timeout_s: longest transport [s].
        met_speed_m_s / met_distance_m: the transport ends early when the commanded TCP
            speed is below ``met_speed_m_s`` [m/s] while the palm is within
            ``met_distance_m`` [m] of the handle (the receiver met the tool on the way).
        lift_speed_m_s: mean TCP speed of the lift [m/s] (None: ``cartesian_speed_m_s``).
        turn_speed_rad_s: peak rotation speed of the turn into the delivery orientation
            above the grasp, far from the person [rad/s].
        turn_while_lifting: start the (Cartesian) turn during the lift, as soon as the tool
            clears the table by ``turn_clearance_m`` [m] (:mod:`episode.lift_turn`), rather
            than after it: the receiver, who asks for the tool once it leaves the table,
            waits less.
        retract_speed_m_s: mean TCP speed of the retreat from the hand [m/s] (None:
            ``cartesian_speed_m_s``); the speed rule below caps it near the hand.
        home_speed_rad_s: joint speed of the move home after the retreat [rad/s] (None:
            ``approach_speed_rad_s``).
        charge_compute_time: the robot waits in simulated time for as long as perception
            and planning computed in wall time (honest time: the person waits for it).
        compute_charges_s: charge these durations [s], in order, instead of the measured
            ones (a replay takes them from the record, so the episode repeats exactly;
            measured wall times differ from run to run).
        compute_budget_s: (perception, planning) [s]: charge these fixed durations for each
            perception frame and each plan instead of the measured ones (a benchmark whose
            results must not depend on the machine's load or the number of workers).
        perception_attempts: frames the tool is located on before the episode gives up
            (a refused pose is re-observed on a new frame).
        gesture_start: wait, holding the lifted tool, for the receiver's open palm (001).
        gesture_frames / gesture_window_frames: the open palm must show on ``gesture_frames``
            of the last ``gesture_window_frames`` tracked frames [-] (a vote: the per-frame
            classifier flickers on the tracker's 5 mm keypoint noise; frames without a
            detection are skipped, more than ``gesture_frames`` of them in a row clear it).
        gesture_timeout_s: longest wait for the gesture [s]; then ``no_gesture``, the tool held.
        hand_rate_hz: the hand tracker's frame rate [Hz] (a 30 Hz RGB-D camera).
        hand_wait_s: longest wait for a tracked hand at planning time [s].
        speed_separation: the speed cap near the receiver (None: off): ISO/TS 15066's
            speed-and-separation distance far from the hand, its power-and-force limit for
            the hand near it (:mod:`robot_handover.control.speed_separation`), at the
            distance between the held handle and the tracked palm and the palm's tracked
            approach speed.
        gripper_gap_rule: with the speed rule, also cap the speed by the gap between the
            robot's own parts (gripper, arm) and the last seen hand, without the contact-range
            allowance (:meth:`SpeedSeparationConfig.gap_limit_m_s`).
        follow_accel_m_s2: with the speed rule, the largest change of the commanded TCP
            velocity [m/s^2] (2.5: above the DMP carry's ~1.5 m/s^2 peak; the gripper and
            tool, ~1.5 kg, feel at most ~4 N of it).
        hand_goal_max_move_m / hand_goal_min_move_m / hand_goal_offset_m / hand_goal_still_s /
            hand_still_m: the goal moved to a held-out hand (001; 0: off): the palm
            ``hand_goal_min_move_m`` [m] or more nearer the planned handle than at planning and
            within ``hand_still_m`` [m] for ``hand_goal_still_s`` [s]; the goal moves by at most
            ``hand_goal_max_move_m`` [m] so that the handle comes over the seen palm, its
            surface ``hand_goal_offset_m`` [m] off the palm's
            (:mod:`robot_handover.planning.held_out_hand`).
        gesture_coupling_grace_s: with ``gesture_start``, how long a reactive transport runs
            uncoupled after the carry starts [s] (``DMPTransportConfig.coupling_grace_s``):
            the receiver's reaction to the robot's start (visual choice reaction ~0.3-0.5 s)
            before their reach shows in the hand's motion.
        gesture_coupling_onset_s: ... and how long its coupling then takes to come in fully [s]
            (``DMPTransportConfig.coupling_onset_s``; 0: at once).
        release_tare: the wrist reading the release measures the load against: "transfer"
            (taken at the handover pose before the release starts) or "carry" (taken at
            rest holding the tool before the carry, nobody touching it, so a receiver who
            took part of the load on the way is seen; the "transfer" tare would count that
            part as the tool's weight and never see the load leave).
        wrist_drift: the check of the wrist sensor against the lifted load, at rest after
            the lift and in the carry (:mod:`robot_handover.control.wrist_drift`); a drift
            found stops the arm, the tool held (``sensor_fault``). None: no check.
    """

    handover_point_m: tuple[float, float, float] | None = None
    handover: HandoverPointConfig = HandoverPointConfig()
    grasp: TopDownGraspConfig = TopDownGraspConfig()
    task: str | None = None
    T_world_manipulandum: tuple | None = None
    approach_speed_rad_s: float = 1.4
    joint_profile: str = "min-jerk"
    cartesian_speed_m_s: float = 0.15
    close_s: float = 0.6
    lift_height_m: float = 0.12
    settle_s: float = 0.15
    transfer_timeout_s: float = 8.0
    open_s: float = 0.4
    retract_m: float = 0.12
    retract_back_m: float = 0.05
    near_goal_tol_m: float = 0.02
    hold_opening_ratio: float = 0.6
    max_tracking_error_m: float = 0.05
    transport_timeout_s: float = 20.0
    met_speed_m_s: float = 0.02
    met_distance_m: float = 0.06
    lift_speed_m_s: float | None = None
    turn_speed_rad_s: float = 1.0
    turn_while_lifting: bool = False
    turn_clearance_m: float = 0.01
    retract_speed_m_s: float | None = None
    home_speed_rad_s: float | None = None
    charge_compute_time: bool = True
    compute_charges_s: tuple[float, ...] | None = None
    compute_budget_s: tuple[float, float] | None = None
    perception_attempts: int = 3
    gesture_start: bool = False
    gesture_frames: int = 3
    gesture_window_frames: int = 4
    gesture_timeout_s: float = 15.0
    hand_rate_hz: float = 30.0
    hand_wait_s: float = 2.0
    speed_separation: SpeedSeparationConfig | None = None
    gripper_gap_rule: bool = True
    release_tare: str = "carry"
    follow_accel_m_s2: float = 2.5
    hand_goal_max_move_m: float = 0.0
    hand_goal_min_move_m: float = 0.05
    hand_goal_offset_m: float = 0.01
    hand_goal_still_s: float = 0.15
    hand_still_m: float = 0.015
    gesture_coupling_grace_s: float = 0.5
    gesture_coupling_onset_s: float = 0.3
    wrist_drift: WristDriftConfig | None = WristDriftConfig()

    def __post_init__(self) -> None:
        for name in ("approach_speed_rad_s", "cartesian_speed_m_s", "gesture_timeout_s", "hand_rate_hz",
                     "transfer_timeout_s", "transport_timeout_s"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v > 0):
                raise ValueError(f"EpisodeConfig.{name}={v!r} must be a positive number")
        for name in ("lift_speed_m_s", "retract_speed_m_s", "home_speed_rad_s"):
            v = getattr(self, name)
            if v is not None and not (np.isfinite(v) and v > 0):
                raise ValueError(f"EpisodeConfig.{name}={v!r} must be a positive number or None")
        if int(self.perception_attempts) < 1 or int(self.gesture_frames) < 1:
            raise ValueError(f"EpisodeConfig.perception_attempts={self.perception_attempts!r} and gesture_frames="
                             f"{self.gesture_frames!r} must be >= 1")
        if int(self.gesture_window_frames) < int(self.gesture_frames):
            raise ValueError(f"EpisodeConfig.gesture_window_frames={self.gesture_window_frames!r} must be >= "
                             f"gesture_frames={self.gesture_frames!r}")
        if self.joint_profile not in ("min-jerk", "s-curve"):
            raise ValueError(f"EpisodeConfig.joint_profile={self.joint_profile!r}; expected 'min-jerk' or 's-curve'")
        if self.release_tare not in ("transfer", "carry"):
            raise ValueError(f"EpisodeConfig.release_tare={self.release_tare!r}; expected 'transfer' or 'carry'")


@dataclass
class EpisodeResult:
    """Everything an episode produced (written to disk by :mod:`robot_handover.eval.record`)."""

    success: bool
    failure: Failure | None
    failure_detail: str
    metrics: dict[str, float]
    phases: list[dict]
    events: list[dict]
    trace: dict[str, Array]
    plans: dict
    config: dict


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


class Episode(LiftAndTurn, Carry, Handoff):
    """Runs one handover. Construct, then :meth:`run` once."""

    def __init__(self, cell: RobotCell, tool: ToolModel, locator: ToolLocator, transport: TransportController,
                 release: ReleasePolicy, monitor: CellMonitor | None = None, config: EpisodeConfig = EpisodeConfig(),
                 table_height_m: float = 0.75, frame_hook=None, planner: HandoverPlanner | None = None,
                 hand_tracker=None) -> None:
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
        self._carry_p: deque[Array] = deque(maxlen=3)  # the last commanded TCP positions of the carry
        self._p_palm_seen: Array | None = None
        self._last_valid_hand: "HandObservation | None" = None  # the last valid tracker frame
        self._gap_frame_t: float | None = None  # the frame the robot-hand gap was measured on
        self._gap_m = np.inf
        self.hand_tracker = hand_tracker
        self.hand = cell.receiver_hand() if hand_tracker is None else None
        self._next_hand_t = -np.inf
        self.compute_charged_s = 0.0
        self._n_charges = 0
        self.charges_s: list[float] = []
        self._gesture_seen_t: float | None = None
        self._gesture = GestureVote(self.config.gesture_frames, self.config.gesture_window_frames)
        self._gesture_frame_t: float | None = None
        self._turned = False
        self._hull_tool: Array | None = None
        self._palm_at_gesture: Array | None = None
        self._palm_at_plan: Array | None = None
        self._handle_segment: tuple | None = None
        self._follower = CarryFollower(self.config.follow_accel_m_s2)
        self._lifted_wrench: Wrench | None = None  # the wrist at rest after the lift
        self._transfer_t0: float | None = None
        self._t_palm_seen: float | None = None
        self._palm_track: deque[tuple[float, Array]] = deque(maxlen=5)  # the last tracked palms (t [s], p [m])
        self._p_palm_anchor: Array | None = None
        self._t_palm_still: float | None = None
        self._hand_goal_moved = False
        self._handle_geom: HandleGeometry | None = None
        self._tool_points: Array | None = None
        self._recent_fz: deque[float] = deque(maxlen=25)
        self.tare_still: Wrench | None = None
        self._drift: WristDriftMonitor | None = None  # the wrist's check in the carry
        self._drift_p_tcp_handle: Array | None = None  # the handle centre in the TCP frame (3,) [m]

    # ------------------------------------------------------------------ ticking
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
            if self._p_palm_seen is None or float(np.linalg.norm(p_palm - self._p_palm_anchor)) > self.config.hand_still_m:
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

    # ------------------------------------------------------------------ motions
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

    # ------------------------------------------------------------------ stages
    def _perceive(self, attempts: int | None = None):
        """Locate the tool; a refused pose is re-observed on a new frame (the camera's next
        frame, ~0.1 s later) up to ``perception_attempts`` times. The computation's wall
        time is charged to the clock."""
        if not self.phases or self.phase != "perceive":
            self._begin("perceive")
        n = self.config.perception_attempts if attempts is None else attempts
        for k in range(n):
            t0 = time.perf_counter()
            est = self.locator.locate(self.cell, self.tool)
            # The pipeline's own compute when it reports it: the simulator rendering the
            # camera image (and the renderer's first set-up) is no cost a real camera, which
            # streams frames anyway, puts on the robot.
            spent = est.info.get("total_s")
            self._charge(float(spent) if isinstance(spent, (int, float)) else time.perf_counter() - t0, "perception")
            if est.ok or k == n - 1:
                break
            self._event("tool_reobserve", attempt=k + 1, reason=est.reason)
            self._wait(0.1)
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
            raise EpisodeFailure(Failure.PERCEPTION_FAILED, est.reason)
        return est

    def _plan(self, est: ToolEstimate) -> None:
        """Plan from the located tool ``est``: its pose, error bound and equivalent poses."""
        self._begin("plan")
        cfg = self.config
        hand = self._wait_for_hand(cfg.hand_wait_s)
        if not hand.valid:
            raise EpisodeFailure(Failure.RECEIVER_LOST, f"the receiver's hand was not tracked within {cfg.hand_wait_s:.1f} s "
                                                  "at planning time")
        self._palm_at_plan = palm_centre(hand.keypoints_world)
        ctx = PlanningContext(self.tool, np.asarray(est.T_world_tool, float), palm_centre(hand.keypoints_world),
                              None if cfg.handover_point_m is None else np.asarray(cfg.handover_point_m, float),
                              self.table_height_m, self.kin, self.ik, cfg.task,
                              None if cfg.T_world_manipulandum is None else np.asarray(cfg.T_world_manipulandum, float),
                              cfg.handover, getattr(self.cell, "p_world_receiver_body", None),
                              est.error_bound_m, tuple(est.T_world_tool_equivalents))
        t0 = time.perf_counter()
        g, pres = self.planner.plan(ctx)
        wall = time.perf_counter() - t0
        extra = {k: pres.info[k] for k in ("equivalent_pose",) if k in pres.info}
        if "feasible_interval_m" in g.info:
            extra["grasp_s_m"] = float(g.info["s_m"])
            extra["grasp_feasible_interval_m"] = [float(v) for v in g.info["feasible_interval_m"]]
        self._event("planned", wall_s=wall, strategy=pres.strategy, level=pres.level, **extra)
        self._charge(wall, "planning")
        self.grasp, self.present = g, pres
        if not g.feasible:
            raise EpisodeFailure(g.failure, g.reason)
        if not pres.feasible:
            raise EpisodeFailure(pres.failure, pres.reason)
        configure = getattr(self.transport, "configure", None)
        if pres.constraints and configure is not None:
            configure(**pres.constraints)

    def _perceive_and_plan(self) -> None:
        """Locate the tool and plan; a grasp refused on a *located* pose is re-observed on a
        new frame and planned again (up to ``perception_attempts`` frames in all), so that a
        pose error (a shaft's slide along its axis under ICP) does not refuse a grasp the
        true pose allows. A refusal that repeats on every frame stands."""
        n = self.config.perception_attempts
        for k in range(n):
            est = self._perceive(attempts=n - k)
            try:
                self._plan(est)
                return
            except EpisodeFailure as f:
                located = est.info.get("source") not in (None, "ground_truth")
                if f.reason not in ("grasp_infeasible", "ik_failed") or not located or k == n - 1:
                    raise
                self._event("replan_on_new_frame", attempt=k + 1, reason=f.reason, detail=f.detail)
                self._begin("perceive")
                self._wait(0.1)

    def _wait_for_hand(self, seconds: float):
        """The first valid tracked hand within ``seconds`` [s] (ticking), else the last one."""
        hand = self._observe_hand()
        t_end = self.cell.time() + seconds
        while not hand.valid and self.cell.time() < t_end:
            self._tick()
            hand = self.hand
        return hand

    def _wait_gesture(self) -> None:
        """Turn the tool into its delivery orientation (001 §V-B) and hold it until the
        tracked hand shows the open palm on ``gesture_frames`` consecutive frames (001
        §V-A); ``no_gesture`` after the timeout, the tool still held (fail safe)."""
        cfg = self.config
        self._begin("gesture")
        turned_before = self._turned
        self._turn()
        t_end = self.cell.time() + cfg.gesture_timeout_s
        n_still = max(1, int(round(0.1 / self.cell.control_dt)))
        forces: deque[Array] = deque(maxlen=n_still)  # the last 0.1 s: the still tare at the gesture
        if turned_before and self._lifted_wrench is not None:
            # The arm has not moved since the lift check averaged the wrist at rest (0.1 s,
            # just before): that average is the still tare; a gesture already shown starts
            # the carry at once instead of after another 0.1 s.
            forces.extend([self._lifted_wrench.force] * n_still)
        while self.cell.time() < t_end:
            self._tick()
            w = self.cell.wrist_wrench()
            forces.append(w.force)
            if self.tare_empty is not None:
                self._check_wrist(float(self.tare_empty.force[2] - w.force[2]), self.hand)
            seen = self._t_palm_seen is not None and self.cell.time() - self._t_palm_seen <= 0.1
            if self._gesture.shown and len(forces) >= n_still and seen:
                # Frames counted since the lift (the robot watched while it lifted and
                # turned); the still tare needs 0.1 s at rest after the motion.
                self._gesture_seen_t = self.cell.time()
                self._palm_at_gesture = self._p_palm_seen.copy()
                self.tare_still = Wrench(self.cell.time(), np.mean(forces, axis=0), np.zeros(3))
                self._event("gesture_detected", frames=self._gesture.count)
                return
            if not self._held():
                raise self._lost_grip("while waiting for the gesture")
        raise EpisodeFailure(Failure.NO_GESTURE, f"the receiver did not show an open palm within {cfg.gesture_timeout_s:.0f} s; "
                                           "holding the tool")

    # ------------------------------------------------------------------ run
    def run(self) -> EpisodeResult:
        wall0 = time.perf_counter()
        failure, detail = None, ""
        plan_wall = 0.0
        try:
            self._perceive_and_plan()
            plan_wall = time.perf_counter() - wall0
            self._grasp()
            if self.config.gesture_start:
                self._wait_gesture()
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
        config = _config_dict(self.config)
        config["compute_charges_s"] = list(self.charges_s)  # what was charged: replays repeat it
        return EpisodeResult(failure is None, failure, detail, metrics, self.phases, self.events,
                             self.trace.arrays(), plans, config)

    def _metrics(self, wall: float, plan_wall: float) -> dict[str, float]:
        sim_t = self.cell.time()
        m: dict[str, float] = {
            "episode_sim_time_s": sim_t,
            "episode_wall_time_s": wall,
            "planning_wall_time_s": plan_wall,
            "execution_wall_time_s": wall - plan_wall,
            "real_time_factor": sim_t / max(wall - plan_wall, 1e-9),
            "peak_wrist_force_n": self._peak_added_force,
            "compute_charged_s": self.compute_charged_s,
            "tool_weight_n": self.tool.mass_kg * G,
        }
        for p in self.phases:
            m[f"phase_{p['name']}_s"] = p["duration_s"]
        if self._carry_loads:
            m["carry_load_median_n"] = float(np.median(self._carry_loads))
        if self._drift is not None:
            m["wrist_drift_max_departure_n"] = float(self._drift.max_departure_n)
            m["wrist_drift_found"] = float(self._drift.drifted)
        tr = self.trace.cols
        if self.released_at is not None and self.tare_empty is not None and "added_force_z" in tr:
            t = np.asarray(tr["t"])
            p = np.asarray(tr["tcp_pos"], float)
            speed = np.r_[0.0, np.linalg.norm(np.diff(p, axis=0), axis=1) / np.maximum(np.diff(t), 1e-9)]
            # Read at rest (TCP below 1 cm/s): a moving gripper's inertia is not a load. First
            # choice: the opened gripper still at the handover pose, from 50 ms after the
            # release to the retreat (the arm's stops between the retreat's legs and at home
            # read its deceleration, 0.1-0.3 N); else any rest after the opening time.
            t_retract = next((p["start_s"] for p in self.phases if p["name"] == "retract"), np.inf)
            at_rest = (t > self.released_at + 0.05) & (t < t_retract) & (speed < 0.01)
            if not np.any(at_rest):
                at_rest = (t > self.released_at + self.config.open_s * 0.75) & (speed < 0.01)
            after = np.asarray(tr["added_force_z"])[at_rest]
            if after.size:
                m["post_release_load_n"] = float(-np.median(after))
        if self.released_at is not None:
            m["release_time_s"] = self.released_at
        if self._gesture_seen_t is not None:
            m["gesture_detected_s"] = self._gesture_seen_t
        if self.monitor is not None:
            m.update(self.monitor.summary())
        return m

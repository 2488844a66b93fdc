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

The episode's parts, each a class of methods :class:`Episode` inherits (their names
importable from here too where they were before): the configuration
(:mod:`~robot_handover.episode.config`), the result and its trace
(:mod:`~robot_handover.episode.result`), the tick (:mod:`~robot_handover.episode.ticking`),
the arm's motions (:mod:`~robot_handover.episode.motions`), perception and planning
(:mod:`~robot_handover.episode.perceive_plan`), the wait for the gesture
(:mod:`~robot_handover.episode.gesture_wait`), the lift and turn
(:mod:`~robot_handover.episode.lift`), the carry (:mod:`~robot_handover.episode.carry`) and
the hand-off (:mod:`~robot_handover.episode.handoff`).
"""

from __future__ import annotations

import time
from collections import deque

import numpy as np
from numpy.typing import NDArray

from robot_handover.kinematics.ik import DampedLeastSquaresIK
from robot_handover.control.parts import ReleasePolicy, TransportController
from robot_handover.control.carry_follower import CarryFollower
from robot_handover.control.wrist_drift import WristDriftMonitor
# The episode's parts (their names importable from here too).
from robot_handover.episode.carry import Carry
from robot_handover.episode.config import EpisodeConfig
from robot_handover.episode.constants import G
from robot_handover.episode.failures import EpisodeFailure
from robot_handover.episode.gesture_wait import GestureWait
from robot_handover.episode.handoff import Handoff
from robot_handover.episode.lift import LiftAndTurn
from robot_handover.episode.motions import Motions
from robot_handover.episode.perceive_plan import PerceiveAndPlan
from robot_handover.episode.result import PHASES, EpisodeResult, _config_dict, _Trace
from robot_handover.episode.ticking import Ticking
from robot_handover.perception.gesture_vote import GestureVote
from robot_handover.perception.locator import ToolLocator
from robot_handover.planning.planner import HandleFirstPlanner, HandoverPlanner
from robot_handover.planning.plans import GraspPlan, PresentationPlan
from robot_handover.planning.receiver_hand import HandleGeometry
from robot_handover.robot.interface import CellMonitor, RobotCell
from robot_handover.signals import Wrench
from robot_handover.tools.model import ToolModel

#: Least stepped wall time [s] for which a real-time factor is reported.
MIN_RTF_WALL_S = 0.05

Array = NDArray[np.float64]


class Episode(Ticking, Motions, PerceiveAndPlan, GestureWait, LiftAndTurn, Carry, Handoff):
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
        self.frame_hook = frame_hook
        self.hand_tracker = hand_tracker
        self._init_motion_state(cell)
        self.planner = planner if planner is not None else HandleFirstPlanner(config.grasp)
        self._init_plan_state()
        self._init_hand_state(cell)
        self._init_carry_state()

    def _init_motion_state(self, cell: RobotCell) -> None:
        """The arm's kinematics and IK, the trace, the phases and events, the commands (from
        the cell's joint state: the arm stays where it is), the TCP's acceleration, the
        wrist's tares and peak and the compute charged."""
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
        self.tare_still: Wrench | None = None
        self._drift: WristDriftMonitor | None = None  # the wrist's check in the carry
        self._drift_p_tcp_near: Array | None = None  # tool and gripper points, TCP frame (N, 3) [m]
        self._peak_added_force = 0.0
        self._p_prev: Array | None = None
        self._v_prev: Array | None = None
        self.tcp_accel = np.zeros(3)
        self.compute_charged_s = 0.0
        self._n_charges = 0
        self.charges_s: list[float] = []

    def _init_plan_state(self) -> None:
        """The plans (none yet) and what is derived from them: the handle's geometry, the
        tool's points, the turn into the delivery orientation, the release time."""
        self.grasp: GraspPlan | None = None
        self.present: PresentationPlan | None = None
        self.released_at: float | None = None
        self._turned = False
        self._hull_tool: Array | None = None
        self._handle_segment: tuple | None = None
        self._handle_geom: HandleGeometry | None = None
        self._tool_points: Array | None = None

    def _init_hand_state(self, cell: RobotCell) -> None:
        """The receiver's hand as the episode sees it: the cell's observation without a
        tracker (the tracker's first frame comes with the first tick), the palm as last
        seen, tracked and held still, the robot-hand gap, and the gesture's vote."""
        self._p_palm_seen: Array | None = None
        self._last_valid_hand: "HandObservation | None" = None  # the last valid tracker frame
        self._gap_frame_t: float | None = None  # the frame the robot-hand gap was measured on
        self._gap_m = np.inf
        self.hand = cell.receiver_hand() if self.hand_tracker is None else None
        self._next_hand_t = -np.inf
        self._gesture_seen_t: float | None = None
        self._gesture = GestureVote(self.config.gesture_frames, self.config.gesture_window_frames)
        self._gesture_frame_t: float | None = None
        self._palm_at_gesture: Array | None = None
        self._palm_at_plan: Array | None = None
        self._t_palm_seen: float | None = None
        self._palm_track: deque[tuple[float, Array]] = deque(maxlen=5)  # the last tracked palms (t [s], p [m])
        self._p_palm_anchor: Array | None = None
        self._t_palm_still: float | None = None
        self._hand_goal_moved = False

    def _init_carry_state(self) -> None:
        """The carry: its follower, its tare and loads, its last commanded TCP positions,
        the wrist at rest after the lift, the transfer's start and the recent wrist forces."""
        self.tare_carry: Wrench | None = None
        self._carry_loads: list[float] = []
        self._carry_p: deque[Array] = deque(maxlen=3)  # the last commanded TCP positions of the carry
        self._follower = CarryFollower(self.config.follow_accel_m_s2)
        self._lifted_wrench: Wrench | None = None  # the wrist at rest after the lift
        self._transfer_t0: float | None = None
        self._recent_fz: deque[float] = deque(maxlen=25)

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

    def _metrics(self, wall: float, plan_wall: float) -> dict[str, float | None]:
        sim_t = self.cell.time()
        m: dict[str, float] = {
            "episode_sim_time_s": sim_t,
            "episode_wall_time_s": wall,
            "planning_wall_time_s": plan_wall,
            "execution_wall_time_s": wall - plan_wall,
            # Over the stepped execution only: an episode that ends at perception or planning
            # stepped for microseconds, and its quotient (1e4-1e5) says nothing of the cell.
            "real_time_factor": sim_t / (wall - plan_wall) if wall - plan_wall >= MIN_RTF_WALL_S else None,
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

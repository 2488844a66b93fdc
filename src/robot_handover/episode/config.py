"""An episode's configuration (:mod:`robot_handover.episode.runner`): the timing and the
geometry of one handover, its parts' settings, and how compute time is charged."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from robot_handover.control.speed_separation import SpeedSeparationConfig
from robot_handover.control.wrist_drift import WristDriftConfig
from robot_handover.planning.grasp_topdown import TopDownGraspConfig
from robot_handover.planning.handle_first import HandoverPointConfig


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
        release_needs_holding_hand: the release interlock also asks the receiver's tracked
            hand to show its fingers curled (``Carry._hand_wraps``); off, a release may let
            go to an open hand at the handle (what a release without guards does on a knock).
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
    release_needs_holding_hand: bool = True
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

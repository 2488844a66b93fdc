"""The presentation planner's settings (:class:`PresentationConfig`): the deviations tried
from the use orientations, the checks of the way there and back and their margins, the
receiver's hand kept clear (:mod:`robot_handover.planning.presentation`)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class PresentationConfig:
    """Attributes:
    deviation_step_rad: step of the rotations tried away from the use orientations [rad].
    max_deviation_rad: largest rotation from a use orientation accepted [rad]; beyond it
        the presentation is infeasible (the task orientation cannot be offered).
    table_clearance_m: lowest tool point above the table at the presentation [m].
    max_ik_failures: IK attempts that may fail before giving up (each costs ~15 ms).
    min_outward: smallest cosine between the TCP's approach axis (z) and the horizontal
        direction from the robot base to the TCP: a gripper pointing back at the base from
        arm's length is out of the UR5e's workspace (the elbow folds), so such poses are
        skipped before IK.
    n_ranked: IK-feasible candidates per deviation level ranked by joint distance.
    lift_height_m: the episode's lift above the grasp before the transport [m]
        (``EpisodeConfig.lift_height_m``).
    path_samples: samples of each leg of the way to the presentation.
    track_steps: control-rate IK steps toward each sample (the episode's tracker makes two
        per 2 ms tick, hundreds between two samples; six reach the sample's pose unless the
        arm is near a singularity).
    path_tol_m / path_tol_rad: largest tracking residual on the way [m] / [rad].
    wrist_singular_rad: least distance of the UR wrist joint (q5) from 0 and pi [rad]; near it
        the damped IK still tracks unless the target asks for the singular direction, which
        the tracking residual and the joint-speed test catch, so only a small band is refused.
    path_table_clearance_m: lowest tool point above the table on the way [m].
    elbow_max_rad: largest elbow angle |q3| on the way [rad]: in the cell the UR5e's
        forearm meets its upper arm at |q3| ~ 2.73 rad (an episode stalled there), so
        configurations beyond 2.68 rad are refused.
    arm_radius_m: radius of the capsules (shoulder to wrist 2) standing in for the UR5e's
        links when the held tool is checked against the arm on the way [m] (UR5e link
        tubes ~ 90-120 mm across, plus a margin).
    wrist_above_table_m: least height of the forearm's and wrists' origins above the
        table on the way [m] (UR5e wrist links ~ 90 mm across; a wrist 2 touched the
        table in the cell).
    hand_clear_wrist_m / hand_clear_gripper_m: least distance from the receiver's palm
        target at the presentation to the wrist links' and the gripper bodies' origins [m]
        (the hand's reach across the handle ~50 mm + finger radius, plus the links' own
        radius ~ 45 mm / the fingers' ~15 mm; the finger links' extent along the tool
        axis is kept off the hand by the grasp, ``TaskGraspConfig.gripper_half_width_m``).
    try_turn_first: when the combined turn-and-move way of a plan without
        ``z_rotation_only`` fails the checks, try turning in place above the grasp first
        (the plan then carries ``z_rotation_only``, which the episode executes that way).
    combined_turn_share: on a combined way, the share of the way over which the tool turns
        (the rest only translates): the turn ends before the tool nears the receiver, whose
        hand, held out toward the robot (001's gesture), the gripper had met still turning.
        The transport follows it (``DMPTransportConfig.orientation_share``, the plan's
        ``info["turn_share"]``).
    prefer_turn_first: try the turn in place above the grasp first, the combined way only
        when it fails (001 §V-B: the tool is re-oriented away from the person, and the
        carry toward the person only translates and turns about world z; a combined way
        that a reactive transport follows at its own pace had carried a hammer gripper
        first into the receiver's hand, still turning).
    transport_speed_m_s / transport_rot_speed_rad_s: the transport's mean speeds (the
        default min-jerk transport: 0.35 m/s, 1.2 rad/s) that set its duration.
    turn_rot_speed_rad_s: mean rotation speed of the episode's re-orientation in place
        (its straight-line moves: 1 rad/s).
    gripper_arm_clear_m: least distance from the gripper's bodies' origins (base, followers)
        to the arm's link chain from the upper arm to wrist 1 [m] (the forearm's collision
        tube is 38 mm in radius, the 2F-85 base ~42 mm: a folded wrist put the gripper base
        on the forearm at 64 mm and stalled a Workshop hammer's transport; ordinary
        presentations keep ~100 mm).
    retract_m / retract_up_m / retract_back_m: the episode's retreat after the release
        (:func:`retreat_points`): back out along the approach axis, then horizontally
        toward the base and up [m] (``EpisodeConfig.retract_m``, its 5 cm rise and
        ``EpisodeConfig.retract_back_m``);
        ``retract_speed_m_s``: its mean speed (the straight-line moves' 0.15 m/s). The
        retreat is checked like the way there: a presentation next to the wrist
        singularity may be reached and still leave the arm unable to back away from it.
    joint_turn: when neither the combined way nor the Cartesian turn in place passes the
        checks, try the re-orientation above the grasp as a joint-space move (the episode's
        ``_move_joints``: linear in joint space, min-jerk timed at ``joint_speed_rad_s``
        mean, ``EpisodeConfig.approach_speed_rad_s``) to an IK solution of the delivery
        orientation at the lift position, then the pure translation. A Cartesian turn in
        place asks the wrist for whatever joint motion keeps the TCP still, which near the
        wrist singularity exceeds the joint speed limits (a 90 deg turn of the stubby
        screwdriver asked joint 6 for 4.1 rad/s) or swings the wrist toward the table; a
        joint move is trackable by construction, so only its sweep is checked: the tool
        and the wrist above the table, the tool off the arm, the elbow unfolded
        (``joint_turn_samples`` samples). The turned configuration is sought at the lift
        position raised by each of ``joint_turn_rises_m`` [m] in turn (a long tool swept
        about the wrist at the lift height may reach the table). The plan's info carries
        ``q_turn``.
    handover_raise_m: at each deviation level, after the handover location, the same
        location raised by each of these [m] (within the arm's reach) is tried before a
        larger deviation: a use orientation that turns the top-down grasp over (a hammer
        presented for knocking from a grasp whose striking face looked up on the table)
        hangs the wrist 0.2-0.25 m below the gripper, and at the default height the way
        there brings the wrist to the table (a Workshop hammer: every candidate within
        60 deg refused at 1.03 m; at 1.19 m the exact use orientation is reached directly).
        The paper prefers the use orientation (least in-hand adjustment); 001 §V-B fixes the
        horizontal distance to the palm, which raising keeps.
    present_wrist_above_table_m: least height of the forearm's and wrists' origins above
        the table at the presentation itself [m], checked before the way (the way from
        above to a presentation with the wrist hanging lower passes it by the table: the
        presentations the checks of the way accept keep it >= 120 mm over the study's
        tools and tasks).
    present_wrist_singular_rad: least distance of q5 from 0 and pi at the presentation and
        over the retreat after the release [rad]: the retreat starts wherever the receiver's
        take left the arm (the tool pulled 20 mm in the pads), and a wrist 7 deg from its
        singularity there lagged its target by 50 mm (a Workshop hammer's safe episode).
    distinct_grasp_m / distinct_grasp_rad: grasps whose tool-in-gripper transforms differ
        by less than these [m] / [rad] from an earlier one are not tried again (the grasp
        search may return neighbours 1 mm apart).
    max_sample_jump_rad / max_substeps: a joint change larger than this between two
        samples of the way [rad] is followed again in up to ``max_substeps`` sub-steps, each
        checked for the elbow's fold and the wrist's singularity; a sign change of sin(q5)
        between two configurations is a pass through the wrist singularity (the episode's
        tracker moves continuously; 8 samples over a 0.8 m transport once leapt from q5 =
        33 to -72 deg, and the arm then stalled at q5 = 3 deg with the elbow folded).
    hand_gap_m: least gap between the receiver's hand volume (palm box and finger capsules,
        ``receiver_hand.hand_spheres_local``) and the robot's collision geometry from the
        forearm to the gripper (posed by the IK model with the gripper closed to the grasp's
        width; ``spheres_to_robot``: capsules exactly, meshes by their convex hulls' face
        planes, other geoms by their bounding boxes) at the presentation [m]. The
        hand is placed by the receiver's own rule (``receiver_hand.palm_orientation`` /
        ``palm_grasp_target``, as the cell does) and sampled with the fingers flat over the
        last ``hand_approach_m`` [m] of its straight reach from the palm's rest
        (``hand_approach_samples`` samples) and at the handle while the fingers close
        (``hand_curl_samples`` curls up to ``CURL_CLOSED``). The gap is a lower bound; 8 mm
        covers the tool's settling in the pads (a few mm). The same gap is kept over the
        last ``hand_way_samples`` samples of the way there (the receiver reaches for the
        moving handle and may hold it before the arm stops: a Workshop hammer's receiver
        touched a coupler link during the transport) and on the retreat after the release
        with the gripper open (``gripper_open_width_m``, the 2F-85's 85 mm) and the hand
        closed on the handle, where the robot let go and after the receiver's first
        withdrawal, ``hand_clear_lift_m`` up and ``hand_clear_pull_m`` toward the body (the
        receiver model's ``ReachGraspPullConfig.lift_m`` / ``pull_m``; a test checks they
        agree): a retreat toward the base once drew the open pads into the fingers.
    """

    deviation_step_rad: float = float(np.deg2rad(15.0))
    max_deviation_rad: float = float(np.deg2rad(60.0))
    table_clearance_m: float = 0.06
    max_ik_failures: int = 24
    min_outward: float = -0.2
    n_ranked: int = 4
    lift_height_m: float = 0.12
    path_samples: int = 8
    track_steps: int = 6
    try_turn_first: bool = True
    prefer_turn_first: bool = True
    combined_turn_share: float = 0.6
    path_tol_m: float = 0.004
    path_tol_rad: float = float(np.deg2rad(3.0))
    wrist_singular_rad: float = float(np.deg2rad(4.0))
    path_table_clearance_m: float = 0.01
    elbow_max_rad: float = 2.68
    arm_radius_m: float = 0.06
    wrist_above_table_m: float = 0.05
    hand_clear_wrist_m: float = 0.11
    hand_clear_gripper_m: float = 0.07
    transport_speed_m_s: float = 0.35
    transport_rot_speed_rad_s: float = 1.2
    turn_rot_speed_rad_s: float = 1.0
    retract_m: float = 0.12
    retract_up_m: float = 0.05
    retract_back_m: float = 0.05
    retract_speed_m_s: float = 0.15
    gripper_arm_clear_m: float = 0.08
    joint_turn: bool = True
    joint_turn_samples: int = 12
    joint_turn_rises_m: tuple[float, ...] = (0.0, 0.1)
    joint_speed_rad_s: float = 1.4
    handover_raise_m: tuple[float, ...] = (0.08, 0.16)
    present_wrist_above_table_m: float = 0.10
    present_wrist_singular_rad: float = float(np.deg2rad(10.0))
    distinct_grasp_m: float = 0.003
    distinct_grasp_rad: float = float(np.deg2rad(3.0))
    max_sample_jump_rad: float = 0.25
    max_substeps: int = 8
    hand_gap_m: float = 0.008
    hand_way_samples: int = 2
    gripper_open_width_m: float = 0.085
    hand_clear_lift_m: float = 0.02
    hand_clear_pull_m: float = 0.03
    hand_approach_m: float = 0.04
    hand_approach_samples: int = 3
    hand_curl_samples: int = 3
    waiting_hand_step_m: float = 0.01

"""Presentation configuration (paper 000 §II-E) and the handover position (001 §V-B).

The presented orientation of the tool is its start orientation of use,
``R_world_tool_usage = R_world_manipulandum R_manipulandum_tool_usage`` (from the skill,
:func:`robot_handover.skills.usage.skill_for`), so the receiver begins the task with
minimal in-hand adjustment. The tool is held rigidly, so the end-effector pose follows
from the fixed tool-in-gripper transform fixed at the grasp,

    T_world_ee = T_world_tool_present T_tool_ee,   T_tool_ee = T_world_tool_desk^-1 T_world_ee_grasp

(the paper writes the same relation the other way round, ``T_tool.present = T_ee.candidate
T_tool^ee``). Among the orientations the contact-pose class allows (the symmetry
candidates), the planner keeps the IK-feasible one with the smallest rotation from a use
orientation; candidates of equal deviation are ordered by the rotation they need from
the tool's orientation at the grasp (less arm motion). When no exact candidate is
reachable (or admissible, see ``admissible``), rotations of the candidates about the
world axes by growing angles (``deviation_step_rad`` up to ``max_deviation_rad``) are
tried in that order; the paper is silent on this case.

**Reachability of the way there** (the paper is silent; without it a candidate that is
IK-feasible at the end may need the wrist to pass its singularity on the way, and the
arm then lags its target). At each deviation level the IK-feasible candidates (up to
``n_ranked``) are ranked by the joint-space distance (largest joint change, as the
episode times a joint move) from the lift configuration, and each is accepted only if
the episode's motion to it tracks: the path is sampled (``path_samples`` points) as the
episode moves — a slerp/straight line from the lift pose to the presentation, or, with
``constraints["z_rotation_only"]``, first the re-orientation in place above the grasp
point and then a pure translation — and followed from the lift configuration with the
control-rate IK step (``ik.step``, as the episode's tracker); the candidate is refused
when the tracking residual exceeds ``path_tol_m`` / ``path_tol_rad``, when the wrist
comes within ``wrist_singular_rad`` of its singularity (q5 = 0 or pi), when the joint
speed the min-jerk timing asks for exceeds the arm's limit, or when the tool's lowest
point dips below the table on the way.

The handover position is where the receiver's hand will hold the tool: the handle
centre goes to the configured handover location or to the point on the base→palm line
at the safety distance (001 §V-B, :func:`robot_handover.planning.handle_first.handover_point`),
raised when needed so that the tool's lowest point clears the table. When no candidate
of a deviation level works there, the same location raised by ``handover_raise_m`` is
tried before the next deviation level (the use orientation is worth more than the height;
001's distance to the palm is horizontal and kept).

**The receiver's hand** (paper 000 is silent; 001 §V-B keeps the robot off the person):
the hand's volume, placed on the handle by the receiver's own rule
(:mod:`robot_handover.planning.receiver_hand`, the same functions the cell uses), is kept
``hand_gap_m`` from the robot's collision geometry at the presentation (approach and
closing), over the last samples of the way there and on the retreat with the gripper open,
which starts where the release left the TCP (``release_and_retract_way``: an along-axis
grasp opens with the hand's finger held in place, :mod:`robot_handover.planning.release_opening`).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, replace
from typing import Callable

import numpy as np
from numpy.typing import NDArray

from robot_handover.kinematics.ik import DampedLeastSquaresIK
from robot_handover.geometry import MIN_JERK_PEAK, R_from_axis_angle, angle_between_rotations, make_T, so3_exp, so3_log
from robot_handover.planning.plans import GraspPlan, PresentationPlan
from robot_handover.planning.release_opening import release_shift, release_shift_direction
from robot_handover.planning.receiver_hand import (
    CURL_CLOSED,
    ROBOT_HAND_CLEAR_ROOTS,
    HandleGeometry,
    default_receiver_body,
    gripper_limit_along_handle,
    hand_spheres_local,
    palm_grasp_target,
    palm_orientation,
    geom_ids_on_bodies,
    posed_geom_points,
)
from robot_handover.tools.model import ToolModel

Array = NDArray[np.float64]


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


@functools.lru_cache(maxsize=64)
def _hull_and_handle(tool: ToolModel) -> tuple[Array, Array]:
    """The tool's hull vertices (N, 3) and handle centre (3,) in the tool frame (cached: a
    tool model is immutable)."""
    return np.asarray(tool.mesh().convex_hull.vertices, float), handle_centre_tool(tool)


def handle_centre_tool(tool: ToolModel) -> Array:
    """Centre (3,) [m, tool frame] of the handle's bounding box (where the receiver's palm
    closes); the tool's bounding-box centre when it has no handle part."""
    hs = tool.parts_with_role("handle")
    V = np.concatenate([np.asarray(p.mesh.vertices) for p in (hs or tool.parts)])
    return 0.5 * (V.min(axis=0) + V.max(axis=0))


def _deviation_levels(R_use: Array, cfg: PresentationConfig):
    """Yield (deviation [rad], [(candidate index, R), ...]): first the exact candidates, then
    their rotations about the world x, y, z axes by growing multiples of the step."""
    yield 0.0, [(k, R) for k, R in enumerate(R_use)]
    n = int(round(cfg.max_deviation_rad / cfg.deviation_step_rad))
    for i in range(1, n + 1):
        a = i * cfg.deviation_step_rad
        level = []
        for k, R in enumerate(R_use):
            for axis in ((0, 0, 1), (1, 0, 0), (0, 1, 0)):
                for sgn in (1.0, -1.0):
                    level.append((k, R_from_axis_angle(axis, sgn * a) @ R))
        yield a, level


def place_tool(tool: ToolModel, R_world_tool: Array, p_world_handover: Array, table_height_m: float,
               cfg: PresentationConfig = PresentationConfig(), hull_tool: Array | None = None,
               c_tool_handle: Array | None = None) -> Array:
    """Tool pose (4, 4) with orientation ``R_world_tool`` and the handle centre at the
    handover location, raised until the lowest point clears the table. ``hull_tool``
    (N, 3) and ``c_tool_handle`` (3,) may be passed precomputed."""
    c = handle_centre_tool(tool) if c_tool_handle is None else c_tool_handle
    H = np.asarray(tool.mesh().convex_hull.vertices) if hull_tool is None else hull_tool
    p = np.asarray(p_world_handover, float) - R_world_tool @ c
    V = H @ R_world_tool.T + p
    low = float(V[:, 2].min())
    floor = table_height_m + cfg.table_clearance_m
    if low < floor:
        p = p + np.array([0.0, 0.0, floor - low])
    return make_T(R_world_tool, p)


def _slerp_R(R0: Array, R1: Array, a: float) -> Array:
    """Rotation a of the way from R0 to R1 (geodesic)."""
    return so3_exp(a * so3_log(R1 @ R0.T)) @ R0


def way_kinds(z_rotation_only: bool, cfg: PresentationConfig) -> list[tuple[bool, float]]:
    """The ways tried to a presentation, best first, as (turn first, turn share): with
    ``z_rotation_only`` only the turn in place; with ``prefer_turn_first`` the turn in
    place, then the combined way turning over ``combined_turn_share`` of it, then over all
    of it; else the combined way, then (``try_turn_first``) the turn in place."""
    if z_rotation_only:
        return [(True, 1.0)]
    share = float(cfg.combined_turn_share)
    if cfg.prefer_turn_first:
        return [(True, 1.0), (False, share)] + ([(False, 1.0)] if share < 1.0 else [])
    return [(False, share)] + ([(True, 1.0)] if cfg.try_turn_first else [])


def way_name(turn_first: bool, share: float) -> str:
    """A way of :func:`way_kinds` in words, for refusal reasons."""
    return "turning first" if turn_first else f"combined (turn over {share:.0%} of the way)"


def way_to_presentation(T_world_tcp_lift: Array, T_world_tcp_present: Array, z_rotation_only: bool,
                        cfg: PresentationConfig, turn_share: float | None = None) -> list[tuple[Array, float, str]]:
    """The TCP poses the episode passes through from the lift pose to the presentation
    (each with the time [s] the min-jerk timing gives the step to it from the previous one
    at its peak speed, and the leg: "turn" for the re-orientation in place, "move" for the
    motion toward the receiver): with ``z_rotation_only`` the re-orientation in place, then
    the translation; else one slerp/straight line, the slerp done over the first
    ``turn_share`` of it (default ``cfg.combined_turn_share``)."""
    n = cfg.path_samples
    out: list[tuple[Array, float, str]] = []
    R0, p0 = T_world_tcp_lift[:3, :3], T_world_tcp_lift[:3, 3]
    R1, p1 = T_world_tcp_present[:3, :3], T_world_tcp_present[:3, 3]
    ang = angle_between_rotations(R0, R1)
    dist = float(np.linalg.norm(p1 - p0))
    if z_rotation_only:
        T_turn = max(0.4, MIN_JERK_PEAK * ang / cfg.turn_rot_speed_rad_s)
        for i in range(1, n + 1):
            out.append((make_T(_slerp_R(R0, R1, i / n), p0), T_turn / (MIN_JERK_PEAK * n), "turn"))
        T_tr = max(1.0, MIN_JERK_PEAK * dist / cfg.transport_speed_m_s)
        for i in range(1, n + 1):
            out.append((make_T(R1, p0 + i / n * (p1 - p0)), T_tr / (MIN_JERK_PEAK * n), "move"))
    else:
        share = cfg.combined_turn_share if turn_share is None else float(turn_share)
        T_tr = max(1.0, MIN_JERK_PEAK * dist / cfg.transport_speed_m_s, MIN_JERK_PEAK * ang / (share * cfg.transport_rot_speed_rad_s))
        for i in range(1, n + 1):
            a = i / n
            out.append((make_T(_slerp_R(R0, R1, min(a / share, 1.0)), p0 + a * (p1 - p0)), T_tr / (MIN_JERK_PEAK * n), "move"))
    return out


def retreat_points(T_world_tcp: Array, p_world_base: Array, back_m: float, retract_m: float,
                   up_m: float) -> tuple[Array, Array]:
    """The retreat after the release, shared by the episode and the planner's check: the
    TCP first backs out of the grasp along its approach axis (-z of the TCP) by ``back_m``
    [m], so the open fingers slide off the part they held, then moves ``retract_m`` [m]
    horizontally toward the base and ``up_m`` [m] up. A retreat straight toward the base
    had dragged the open fingers along a hammer's neck into its 96 mm head (the 2F-85
    opens to 85 mm) and stopped the arm at 180 N. Returns the two TCP positions (3,) [m]."""
    p0 = np.asarray(T_world_tcp[:3, 3], float)
    p_back = p0 - back_m * np.asarray(T_world_tcp[:3, 2], float)
    away = p_back - np.asarray(p_world_base, float)
    away[2] = 0.0
    away = -away / max(float(np.linalg.norm(away)), 1e-9)
    return p_back, p_back + retract_m * away + np.array([0.0, 0.0, up_m])


def retract_way(T_world_tcp_present: Array, p_world_base: Array,
                cfg: PresentationConfig) -> list[tuple[Array, float, str]]:
    """The TCP poses of the episode's retreat after the release (as
    :func:`way_to_presentation`): :func:`retreat_points`' two straight legs, orientation kept."""
    p0 = T_world_tcp_present[:3, 3]
    p_back, p_end = retreat_points(T_world_tcp_present, p_world_base, cfg.retract_back_m, cfg.retract_m,
                                   cfg.retract_up_m)
    R = T_world_tcp_present[:3, :3]
    n = cfg.path_samples
    out = []
    for a, b in ((p0, p_back), (p_back, p_end)):
        dist = float(np.linalg.norm(b - a))
        if dist < 1e-9:
            continue
        T_leg = max(0.4, MIN_JERK_PEAK * dist / cfg.retract_speed_m_s)
        out += [(make_T(R, a + i / n * (b - a)), T_leg / (MIN_JERK_PEAK * n), "retract") for i in range(1, n + 1)]
    return out


def release_and_retract_way(T_world_tcp_present: Array, T_world_tool_present: Array,
                            handle: HandleGeometry | None, p_world_body: Array | None,
                            gripper_limit_m: float | None, width_m: float, p_world_base: Array,
                            cfg: PresentationConfig) -> list[tuple[Array, float, str]]:
    """The TCP poses after the release: where the handle runs out past a pad toward the
    receiver's hand, first the move along the closing axis that keeps the hand's finger in
    place while the gripper opens from ``width_m`` to ``cfg.gripper_open_width_m``
    (``planning.release_opening``, as the episode does), then ``retract_way`` from there.
    The hand is where the receiver holds the presented handle (``palm_grasp_target``)."""
    T_from = T_world_tcp_present
    out: list[tuple[Array, float, str]] = []
    if handle is not None and p_world_body is not None:
        R_p = palm_orientation(T_world_tool_present, handle, p_world_body)
        p_t = palm_grasp_target(T_world_tool_present, handle, R_p, gripper_limit_m)
        d = release_shift_direction(T_world_tcp_present, p_t, T_world_tool_present[:3, :3] @ handle.axis, width_m)
        if np.any(d):
            T_from = T_world_tcp_present.copy()
            T_from[:3, 3] = T_world_tcp_present[:3, 3] + release_shift(d, width_m, cfg.gripper_open_width_m)
            out.append((T_from, 0.4 / MIN_JERK_PEAK, "retract"))
    return out + retract_way(T_from, p_world_base, cfg)


def check_joint_turn(ik: DampedLeastSquaresIK, q_from: Array, q_to: Array, cfg: PresentationConfig,
                     T_tcp_tool: Array, hull_tool: Array, table_height_m: float) -> tuple[bool, str]:
    """Check the sweep of a joint-space move ``q_from`` -> ``q_to`` (6,) [rad] holding the
    tool (``T_tcp_tool`` (4, 4), hull (N, 3) in the tool frame): the tool's lowest point and
    the wrist links above the table, the tool off the arm's links, the elbow unfolded."""
    for i in range(1, cfg.joint_turn_samples + 1):
        q = q_from + i / cfg.joint_turn_samples * (q_to - q_from)
        if abs(q[2]) > cfg.elbow_max_rad:
            return False, f"the elbow would fold to {np.degrees(q[2]):.0f} deg in the joint-space turn"
        T_tool = ik.fk(q) @ T_tcp_tool
        hull_w = hull_tool @ T_tool[:3, :3].T + T_tool[:3, 3]
        low = float(hull_w[:, 2].min())
        if low < table_height_m + cfg.path_table_clearance_m:
            return False, f"the tool would dip to {1000 * (low - table_height_m):.0f} mm above the table in the joint-space turn"
        low_w = float(body_points(ik, q, _ABOVE_TABLE)[:, 2].min())
        if low_w < table_height_m + cfg.wrist_above_table_m:
            return False, f"the wrist would come {1000 * (low_w - table_height_m):.0f} mm above the table in the joint-space turn"
        if tool_meets_arm(ik, q, hull_w, cfg.arm_radius_m):
            return False, "the tool would meet the arm's links in the joint-space turn"
        if gripper_meets_arm(ik, q, cfg.gripper_arm_clear_m):
            return False, "the gripper would meet the forearm in the joint-space turn"
    return True, ""


def check_way(ik: DampedLeastSquaresIK, q_lift: Array, way: list[tuple[Array, float, str]], dq_max: Array,
              cfg: PresentationConfig, T_tcp_tool: Array | None = None, hull_tool: Array | None = None,
              table_height_m: float | None = None,
              admissible_tool: Callable[[Array], bool] | None = None,
              sample_check: Callable[[int, int, Array, Array, str], str] | None = None) -> tuple[bool, str, Array]:
    """Follow ``way`` from ``q_lift`` with the control-rate IK step (as the episode's
    tracker does) and check it (see the module docstring); ``admissible_tool`` is tested on
    the "move" leg (after the re-orientation); ``sample_check(k, n, T_world_tcp, q, leg)``,
    when given, is called at each sample ``k`` of ``n`` that passed the other checks and
    returns a reason to refuse the way, or "". Returns (ok, reason, q_end)."""
    q = np.asarray(q_lift, float).copy()
    s5 = np.sin(cfg.wrist_singular_rad)
    geo = T_tcp_tool is not None and hull_tool is not None and table_height_m is not None
    if geo:
        # Geometry first (no IK): the table and the strategy's rule along the whole way.
        for k, (T, _, leg) in enumerate(way):
            T_tool = T @ T_tcp_tool
            low = float((hull_tool @ T_tool[:3, :3].T + T_tool[:3, 3])[:, 2].min())
            if low < table_height_m + cfg.path_table_clearance_m:
                return False, f"the tool would dip to {1000 * (low - table_height_m):.0f} mm above the table on the way", q
            if leg == "move" and admissible_tool is not None and not admissible_tool(T_tool):
                return False, "the tool would break the strategy's rule on the way", q
    T_prev = ik.fk(q)
    for k, (T, dt, leg) in enumerate(way):
        q_prev = q.copy()
        for _ in range(cfg.track_steps):
            q, pe, re = ik.step(q, T)
        jump = float(np.max(np.abs(q - q_prev)))
        if jump > cfg.max_sample_jump_rad:
            # A large joint change between two samples may leap over the wrist's singularity
            # or the elbow's fold that the episode's tracker, moving continuously, passes
            # through: follow the step in sub-steps and check each.
            n_sub = min(int(np.ceil(jump / cfg.max_sample_jump_rad)), cfg.max_substeps)
            q = q_prev.copy()
            for j in range(1, n_sub + 1):
                a = j / n_sub
                T_j = make_T(_slerp_R(T_prev[:3, :3], T[:3, :3], a), T_prev[:3, 3] + a * (T[:3, 3] - T_prev[:3, 3]))
                q_j = q.copy()
                for _ in range(cfg.track_steps):
                    q, pe, re = ik.step(q, T_j)
                if abs(q[2]) > cfg.elbow_max_rad:
                    return False, (f"the elbow would fold to {np.degrees(q[2]):.0f} deg on the way (sample "
                                   f"{k + 1}/{len(way)})"), q
                if abs(np.sin(q[4])) < s5 or np.sin(q[4]) * np.sin(q_j[4]) < 0.0:
                    return False, (f"the wrist passes its singularity on the way (q5 {np.degrees(q_j[4]):.0f} -> "
                                   f"{np.degrees(q[4]):.0f} deg, sample {k + 1}/{len(way)})"), q
        if np.sin(q[4]) * np.sin(q_prev[4]) < 0.0:
            return False, (f"the wrist passes its singularity on the way (q5 {np.degrees(q_prev[4]):.0f} -> "
                           f"{np.degrees(q[4]):.0f} deg, sample {k + 1}/{len(way)})"), q
        T_prev = T
        _, pe, re = ik.step(q, T)
        if pe > cfg.path_tol_m or re > cfg.path_tol_rad:
            return False, (f"the arm would lag its target on the way ({pe * 1000:.0f} mm, {np.degrees(re):.0f} deg at "
                           f"sample {k + 1}/{len(way)})"), q
        if abs(q[2]) > cfg.elbow_max_rad:
            return False, (f"the elbow would fold to {np.degrees(q[2]):.0f} deg on the way (the forearm meets the "
                           f"upper arm beyond {np.degrees(cfg.elbow_max_rad):.0f})"), q
        if abs(np.sin(q[4])) < s5:
            return False, f"the wrist passes its singularity on the way (q5 = {np.degrees(q[4]):.0f} deg)", q
        speed = np.abs(q - q_prev) / max(dt, 1e-6)
        if np.any(speed > dq_max):
            j = int(np.argmax(speed / dq_max))
            return False, f"joint {j + 1} would need {speed[j]:.1f} rad/s on the way (limit {dq_max[j]:.1f})", q
        if table_height_m is not None:
            low = float(body_points(ik, q, _ABOVE_TABLE)[:, 2].min())
            if low < table_height_m + cfg.wrist_above_table_m:
                return False, (f"the wrist would come {1000 * (low - table_height_m):.0f} mm above the table on the way "
                               f"(sample {k + 1}/{len(way)})"), q
        if gripper_meets_arm(ik, q, cfg.gripper_arm_clear_m):
            return False, f"the gripper would meet the forearm on the way (sample {k + 1}/{len(way)})", q
        if geo:
            T_tool = T @ T_tcp_tool
            if tool_meets_arm(ik, q, hull_tool @ T_tool[:3, :3].T + T_tool[:3, 3], cfg.arm_radius_m):
                return False, f"the tool would meet the arm's links on the way (sample {k + 1}/{len(way)})", q
        if sample_check is not None:
            why = sample_check(k, len(way), T, q, leg)
            if why:
                return False, why, q
    return True, "", q



def _joint_turn_way(ik: DampedLeastSquaresIK, q_lift: Array, T_world_tcp_lift: Array, T_world_tcp_present: Array,
                    q_present: Array, dq_max: Array, cfg: PresentationConfig, T_tcp_tool: Array, hull_tool: Array,
                    table_height_m: float, admissible_tool: Callable[[Array], bool] | None,
                    sample_check: Callable[[int, int, Array, Array, str], str] | None = None,
                    way_check: Callable[[list], str] | None = None):
    """The joint-space turn above the grasp and the translation after it (see
    ``PresentationConfig.joint_turn``); ``way_check(way)``, when given, may refuse the
    translation (a reason, or ""). Returns (ok, reason, q at the presentation, q_turn)."""
    why = "no inverse-kinematics solution for the delivery orientation above the grasp"
    tried: list[Array] = []
    for rise, seed in ((r, q) for r in cfg.joint_turn_rises_m for q in (q_lift, q_present)):
        T_turn = make_T(T_world_tcp_present[:3, :3], T_world_tcp_lift[:3, 3] + np.array([0.0, 0.0, rise]))
        move = [w for w in way_to_presentation(T_turn, T_world_tcp_present, True, cfg) if w[2] == "move"]
        sol = ik.solve(T_turn, [seed])
        if not sol.ok or any(np.max(np.abs(sol.q - q)) < 1e-3 for q in tried):
            continue
        tried.append(sol.q)
        if abs(np.sin(sol.q[4])) < np.sin(cfg.wrist_singular_rad):
            why = f"the turned configuration is at the wrist's singularity (q5 {np.degrees(sol.q[4]):.0f} deg)"
            continue
        ok, why = check_joint_turn(ik, q_lift, sol.q, cfg, T_tcp_tool, hull_tool, table_height_m)
        if not ok:
            continue
        if way_check is not None:
            why = way_check([(T_turn, 0.0, "turn")] + move)
            if why:
                continue
        ok, why, q_end = check_way(ik, sol.q, move, dq_max, cfg, T_tcp_tool, hull_tool, table_height_m, admissible_tool,
                                   sample_check)
        if ok:
            return True, "", q_end, sol.q
    return False, why, q_lift, None


#: Refusals on the way kept in a plan's info (``refused_on_way_reasons``).
_N_REASONS = 6

#: Arm bodies whose origins chain the links the held tool must not meet (the wrist 3 and
#: the gripper hold the tool and are left out).
_ARM_CHAIN = ("shoulder_link", "upper_arm_link", "forearm_link", "wrist_1_link", "wrist_2_link")
_WRIST = ("wrist_1_link", "wrist_2_link", "wrist_3_link")
_GRIPPER = ("gripper/base", "gripper/right_follower", "gripper/left_follower", "gripper/right_pad", "gripper/left_pad")
#: Gripper bodies checked against the forearm (self-collision of a folded wrist).
_GRIPPER_BODIES = ("gripper/base", "gripper/right_follower", "gripper/left_follower")
#: Links that must stay above the table on the way (their origins, with ``arm_radius_m``).
_ABOVE_TABLE = ("forearm_link", "wrist_1_link", "wrist_2_link", "wrist_3_link")


def body_points(ik: DampedLeastSquaresIK, q: Array, names: tuple[str, ...]) -> Array:
    """World positions (K, 3) [m] of the named bodies' origins at ``q`` (missing names skipped)."""
    ik.fk(q)
    ids = [i for i in (mujoco_body_id(ik, n) for n in names) if i >= 0]
    P = ik.data.xpos[ids]
    T = ik.kin.T_world_model
    return P @ T[:3, :3].T + T[:3, 3]


def mujoco_body_id(ik: DampedLeastSquaresIK, name: str) -> int:
    import mujoco

    return int(mujoco.mj_name2id(ik.model, mujoco.mjtObj.mjOBJ_BODY, name))


def _seg_dist(P: Array, a: Array, b: Array) -> Array:
    """Distances (N,) of points P (N, 3) to the segment a-b."""
    ab = b - a
    t = np.clip(((P - a) @ ab) / max(float(ab @ ab), 1e-12), 0.0, 1.0)
    return np.linalg.norm(P - (a + t[:, None] * ab), axis=1)


def tool_meets_arm(ik: DampedLeastSquaresIK, q: Array, hull_world: Array, radius_m: float) -> bool:
    """Whether any tool hull point (N, 3) lies within ``radius_m`` of the arm's link chain."""
    C = body_points(ik, q, _ARM_CHAIN)
    return any(float(_seg_dist(hull_world, C[i], C[i + 1]).min()) < radius_m for i in range(len(C) - 1))


def gripper_meets_arm(ik: DampedLeastSquaresIK, q: Array, clear_m: float) -> bool:
    """Whether a gripper body's origin lies within ``clear_m`` [m] of the arm's links from
    the upper arm to wrist 1 at ``q`` (the wrist folded back onto the forearm)."""
    C = body_points(ik, q, _ARM_CHAIN[1:4])
    P = body_points(ik, q, _GRIPPER_BODIES)
    return any(float(_seg_dist(P, C[i], C[i + 1]).min()) < clear_m for i in range(len(C) - 1))


@functools.lru_cache(maxsize=64)
def _handle_geometry(tool: ToolModel) -> HandleGeometry | None:
    """The receiver's view of the tool's handle (cached), None without a handle part."""
    try:
        return HandleGeometry.of(tool)
    except ValueError:
        return None


#: The 2F-85's linkage joints in the IK model and their share of the closure angle: the
#: driver and the spring link turn by theta, the follower by -theta (the pads stay
#: parallel), the coupler stays (measured in the cell: closing on nothing gives driver
#: 0.782, spring link 0.781, follower -0.758, coupler 0.000 rad).
_GRIPPER_LINKAGE = (("right_driver_joint", 1.0), ("right_spring_link_joint", 1.0), ("right_follower_joint", -1.0),
                    ("left_driver_joint", 1.0), ("left_spring_link_joint", 1.0), ("left_follower_joint", -1.0))
_CLOSURE_TABLE: dict[int, tuple[Array, Array, Array]] = {}


def _linkage(ik: DampedLeastSquaresIK) -> tuple[Array, Array, Array]:
    """(qpos addresses (K,), signs (K,), and the closure table (2, M): pad-body distance [m]
    (decreasing) against theta [rad]) of the IK model's gripper linkage (cached per model)."""
    import mujoco

    key = id(ik.model)
    if key in _CLOSURE_TABLE:
        return _CLOSURE_TABLE[key]
    m = ik.model
    adr, sgn = [], []
    prefix = next((m.joint(j).name[: -len(_GRIPPER_LINKAGE[0][0])] for j in range(m.njnt)
                   if m.joint(j).name.endswith(_GRIPPER_LINKAGE[0][0])), None)
    if prefix is None:
        _CLOSURE_TABLE[key] = (np.zeros(0, int), np.zeros(0), np.zeros((2, 0)))
        return _CLOSURE_TABLE[key]
    for name, s in _GRIPPER_LINKAGE:
        j = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, prefix + name)
        adr.append(int(m.jnt_qposadr[j]))
        sgn.append(s)
    adr_a, sgn_a = np.asarray(adr), np.asarray(sgn, float)
    pads = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, prefix + n) for n in ("right_pad", "left_pad")]
    d = mujoco.MjData(m)
    th = np.linspace(0.0, 0.8, 17)
    dist = []
    for t in th:
        d.qpos[adr_a] = sgn_a * t
        mujoco.mj_kinematics(m, d)
        dist.append(float(np.linalg.norm(d.xpos[pads[0]] - d.xpos[pads[1]])))
    _CLOSURE_TABLE[key] = (adr_a, sgn_a, np.array([dist, th]))
    return _CLOSURE_TABLE[key]


#: Pad-body distance when the pads touch (theta ~ 0.78 in the cell) minus the pad gap [m]:
#: the pads' own thickness between the bodies' origins (IK model at theta 0.78: 15.3 mm).
_PAD_BODY_OFFSET_M = 0.0153

#: Bodies whose collision geoms the receiver's hand must stay clear of (the arm's links
#: beyond the elbow and the gripper: the only ones that come near a handle at arm's length).
_HAND_CLEAR_ROOTS = ROBOT_HAND_CLEAR_ROOTS


def robot_boxes(ik: DampedLeastSquaresIK, q: Array, width_m: float) -> tuple[list[str], Array, Array, Array]:
    """The robot's collision geoms from the forearm to the gripper as oriented boxes (each
    geom's ``geom_aabb`` in its own frame, posed after ``mj_kinematics``) at arm
    configuration ``q`` (6,) [rad] with the gripper closed to ``width_m`` [m] between the
    pads: names (M), centres (M, 3) [m, world], rotations (M, 3, 3), half sizes (M, 3) [m].
    The IK model's gripper joints are restored afterwards."""
    names, P, R = _posed_geoms(ik, q, width_m)
    shapes = _geom_shapes(ik)
    C = P + np.einsum("mij,mj->mi", R, shapes.aabb_centre)
    return names, C, R, shapes.aabb_half.copy()


@dataclass(frozen=True)
class _GeomShapes:
    """Shapes of the robot geoms the hand must clear, in each geom's frame: the model's geom
    ids (M,), names, types (MuJoCo ``mjtGeom``), sizes (M, 3), bounding boxes (centre and
    half sizes, (M, 3) each) and, for meshes, the convex hull's face planes (F, 4):
    ``n . x + d <= 0`` inside."""

    ids: Array
    names: tuple[str, ...]
    types: Array
    sizes: Array
    aabb_centre: Array
    aabb_half: Array
    planes: tuple[Array | None, ...]


_SHAPES_CACHE: dict[int, tuple[tuple, _GeomShapes]] = {}


def _geom_shapes(ik: DampedLeastSquaresIK) -> _GeomShapes:
    import mujoco
    from scipy.spatial import ConvexHull

    m = ik.model
    # Keyed by the model's id (which a later model may reuse), checked against its sizes.
    key = id(m)
    hit = _SHAPES_CACHE.get(key)
    sig = (m.ngeom, m.nbody, m.nmesh, m.nmeshvert, round(float(np.sum(m.geom_size)), 9))
    if hit is not None and hit[0] == sig:
        return hit[1]
    ids = [int(g) for g in geom_ids_on_bodies(m, _HAND_CLEAR_ROOTS)]
    planes: list[Array | None] = []
    for g in ids:
        if m.geom_type[g] == mujoco.mjtGeom.mjGEOM_MESH and m.geom_dataid[g] >= 0:
            k = int(m.geom_dataid[g])
            V = m.mesh_vert[m.mesh_vertadr[k]: m.mesh_vertadr[k] + m.mesh_vertnum[k]]
            planes.append(np.asarray(ConvexHull(V).equations, float))
        else:
            planes.append(None)
    ida = np.asarray(ids, int)
    out = _GeomShapes(ida, tuple(m.geom(g).name or m.body(m.geom_bodyid[g]).name for g in ids),
                      np.asarray(m.geom_type[ida], int), np.asarray(m.geom_size[ida], float),
                      np.asarray(m.geom_aabb[ida, :3], float), np.asarray(m.geom_aabb[ida, 3:], float), tuple(planes))
    _SHAPES_CACHE[key] = (sig, out)
    return out


def _posed_geoms(ik: DampedLeastSquaresIK, q: Array, width_m: float) -> tuple[list[str], Array, Array]:
    """Names, world positions (M, 3) [m] and rotations (M, 3, 3) of the hand-clearance geoms
    at ``q`` (6,) with the gripper closed to ``width_m`` [m] (restored afterwards)."""
    import mujoco

    m, d = ik.model, ik.data
    adr, sgn, table = _linkage(ik)
    saved = d.qpos[adr].copy()
    if len(adr):
        th = float(np.interp(width_m + _PAD_BODY_OFFSET_M, table[0][::-1], table[1][::-1]))
        d.qpos[adr] = sgn * th
    ik.fk(q)
    sh = _geom_shapes(ik)
    R = d.geom_xmat[sh.ids].reshape(-1, 3, 3).copy()
    P = d.geom_xpos[sh.ids].copy()
    if len(adr):
        d.qpos[adr] = saved
        mujoco.mj_kinematics(m, d)
    T = ik.kin.T_world_model
    return list(sh.names), P @ T[:3, :3].T + T[:3, 3], np.einsum("ij,mjk->mik", T[:3, :3], R)


def spheres_to_boxes(P: Array, r: Array, C: Array, R: Array, H: Array) -> tuple[float, int, int]:
    """Least gap [m] between spheres (centres P (N, 3), radii r (N,)) and oriented boxes
    (centres C (M, 3), rotations R (M, 3, 3), half sizes H (M, 3)), negative when they
    overlap, with the indices (sphere, box) of the closest pair."""
    gap = _box_gaps(P, r, C, R, H)
    k = int(np.argmin(gap))
    i, j = divmod(k, gap.shape[1])
    return float(gap[i, j]), i, j


def _box_gaps(P: Array, r: Array, C: Array, R: Array, H: Array) -> Array:
    """Gaps (N, M) [m] between spheres and oriented boxes (see ``spheres_to_boxes``)."""
    local = np.einsum("mji,nmj->nmi", R, P[:, None, :] - C[None, :, :])
    out = np.maximum(np.abs(local) - H[None], 0.0)
    return np.linalg.norm(out, axis=2) - r[:, None]


def spheres_to_robot(ik: DampedLeastSquaresIK, q: Array, width_m: float, P: Array, r: Array,
                     refine_below_m: float) -> tuple[float, str]:
    """Least gap [m] (a lower bound) between spheres (centres P (N, 3) [m, world], radii r
    (N,)) and the robot's hand-clearance geoms at ``q`` with the gripper closed to
    ``width_m``, and the nearest geom's name. Every pair is first bounded by the geom's
    bounding box; pairs closer than ``refine_below_m`` are refined by the geom's own shape:
    a capsule exactly, a mesh by its convex hull's face planes (the largest signed plane
    distance, a lower bound of the distance to the hull)."""
    import mujoco

    names, Pg, Rg = _posed_geoms(ik, q, width_m)
    sh = _geom_shapes(ik)
    C = Pg + np.einsum("mij,mj->mi", Rg, sh.aabb_centre)
    gap = _box_gaps(P, r, C, Rg, sh.aabb_half)
    for j in np.flatnonzero(gap.min(axis=0) < refine_below_m):
        rows = np.flatnonzero(gap[:, j] < refine_below_m)
        local = (P[rows] - Pg[j]) @ Rg[j]
        t = int(sh.types[j])
        if t == mujoco.mjtGeom.mjGEOM_CAPSULE:
            rad, half = sh.sizes[j, 0], sh.sizes[j, 1]
            z = np.clip(local[:, 2], -half, half)
            dd = np.linalg.norm(local - np.column_stack([np.zeros_like(z), np.zeros_like(z), z]), axis=1) - rad
        elif t == mujoco.mjtGeom.mjGEOM_MESH and sh.planes[j] is not None:
            E = sh.planes[j]
            dd = np.max(local @ E[:, :3].T + E[:, 3], axis=1)
        else:
            continue
        gap[rows, j] = np.maximum(gap[rows, j], dd - r[rows])
    k = int(np.argmin(gap))
    i, j = divmod(k, gap.shape[1])
    return float(gap[i, j]), names[j]


def gripper_limit_at(ik: DampedLeastSquaresIK, q: Array, width_m: float, T_world_tool: Array,
                     handle: HandleGeometry, p_world_body: Array) -> float | None:
    """Where the robot's gripper begins along the handle's axis, from the handle's side [m]
    (``receiver_hand.gripper_limit_along_handle``, tool frame from the handle centre), at arm
    configuration ``q`` (6,) with the gripper closed to ``width_m``: the hull vertices of the
    same collision geoms the cell's receiver looks at (``ROBOT_HAND_CLEAR_ROOTS``), posed by
    the IK model. None when none lies within the hand's radius about the axis."""
    _, P, R = _posed_geoms(ik, q, width_m)
    pts = posed_geom_points(ik.model, _geom_shapes(ik).ids, P, R)
    return gripper_limit_along_handle(T_world_tool, handle, palm_orientation(T_world_tool, handle, p_world_body), pts)


def hand_samples_world(T_world_tool: Array, handle: HandleGeometry, p_world_palm_from: Array,
                       p_world_body: Array, cfg: "PresentationConfig",
                       gripper_limit_m: float | None = None) -> tuple[Array, Array]:
    """The receiver's hand volume at the presented tool ``T_world_tool`` (4, 4) as spheres
    in the world: centres (N, 3) [m] and radii (N,) [m], for the palm on the handle (the
    receiver's rule, on the handle's free part short of ``gripper_limit_m``, see
    ``gripper_limit_at``) with the fingers flat over the last ``hand_approach_m`` of the reach
    from ``p_world_palm_from`` (3,) and with the fingers closing at the handle."""
    R_p = palm_orientation(T_world_tool, handle, p_world_body)
    p_t = palm_grasp_target(T_world_tool, handle, R_p, gripper_limit_m)
    u = np.asarray(p_world_palm_from, float) - p_t
    n = float(np.linalg.norm(u))
    u = np.zeros(3) if n < 1e-9 else u / n
    poses = [(p_t + dd * u, 0.0) for dd in np.linspace(0.0, cfg.hand_approach_m, cfg.hand_approach_samples)]
    poses += [(p_t, CURL_CLOSED * k / cfg.hand_curl_samples) for k in range(1, cfg.hand_curl_samples + 1)]
    Ps, rs = [], []
    for p, curl in poses:
        C, r = hand_spheres_local(curl)
        Ps.append(C @ R_p.T + p)
        rs.append(r)
    return np.concatenate(Ps), np.concatenate(rs)


def hand_robot_gap(ik: DampedLeastSquaresIK, q: Array, width_m: float, T_world_tool: Array, handle: HandleGeometry,
                   p_world_palm_from: Array, p_world_body: Array,
                   cfg: "PresentationConfig") -> tuple[float, str]:
    """Least gap [m] between the receiver's hand (``hand_samples_world``) and the robot's
    collision geometry (``spheres_to_robot``) at ``q`` (6,), and the robot geom nearest to it;
    the hand on the handle's free part short of the gripper as it is at ``q``
    (``gripper_limit_at``, as the cell's receiver picks its grasp)."""
    lim = gripper_limit_at(ik, q, width_m, T_world_tool, handle, p_world_body)
    P, r = hand_samples_world(T_world_tool, handle, p_world_palm_from, p_world_body, cfg, lim)
    return spheres_to_robot(ik, q, width_m, P, r, cfg.hand_gap_m)


def _hand_on_way(ik: DampedLeastSquaresIK, width_m: float, T_tcp_tool: Array, handle: HandleGeometry,
                 p_world_palm_from: Array, p_world_body: Array, cfg: "PresentationConfig",
                 k: int, n: int, T_world_tcp: Array, q: Array, leg: str) -> str:
    """``check_way`` sample check of the way there: over the last ``hand_way_samples`` samples
    of the move toward the receiver (who reaches for the handle as it comes and may close on
    it before the arm stops), the hand on the handle where it is then keeps ``hand_gap_m``
    from the robot. Returns the reason to refuse, or ""."""
    if leg != "move" or k < n - cfg.hand_way_samples:
        return ""
    gap, near = hand_robot_gap(ik, q, width_m, T_world_tcp @ T_tcp_tool, handle, p_world_palm_from, p_world_body, cfg)
    if gap < cfg.hand_gap_m:
        return (f"the receiver's hand would come {gap * 1000:.0f} mm from {near} on the way (sample {k + 1}/{n}; "
                f"least gap {cfg.hand_gap_m * 1000:.0f} mm)")
    return ""


#: The farthest a gripper point lies from the TCP [m] (the 2F-85 and wrist_3 link: ~0.17),
#: with a margin: bounds the points' motion under a TCP rotation.
_GRIPPER_REACH_M = 0.25


def _waiting_hand_on_way(ik: DampedLeastSquaresIK, width_m: float, q_present: Array, T_world_tcp_present: Array,
                        T_world_tool_present: Array, handle: HandleGeometry, p_world_palm_from: Array,
                        p_world_body: Array, way: list[tuple[Array, float, str]], *, cfg: "PresentationConfig",
                        cache: dict | None = None) -> str:
    """The move toward the receiver must not sweep the gripper through the place where the
    receiver's open hand waits for the handle: a person who asked for the tool holds the
    open hand out near the handover and waits there, still, until the handle comes
    (``_hand_on_way`` only covers a hand that rides with the moving handle). The open hand
    (fingers flat) at its grasp place on the presented handle and over the last
    ``hand_approach_m`` of its reach from ``p_world_palm_from`` is held fixed in the world;
    along the "move" leg of ``way``, sampled every ``waiting_hand_step_m`` [m], the gripper
    (the geoms rigid to the TCP: ``gripper/`` and ``wrist_3_link``, posed as at the
    presentation ``q_present``) keeps ``hand_gap_m`` from it (checked with the hand moved
    into the presentation's TCP frame). A way that carries the tool along its own axis
    gripper-first into the presentation passes the gripper through the handle's goal, where
    the hand waits (the Workshop hammer's "knock" presentation, every seed). Returns the
    reason to refuse, or "" (``cache``: a dict kept over the ways of one presentation, which
    holds the hand and the gripper's geoms).
    """
    if cfg.waiting_hand_step_m <= 0.0:
        return ""
    if cache is None:
        cache = {}
    if "prep" not in cache:
        cache["prep"] = _waiting_hand_prep(ik, width_m, q_present, T_world_tcp_present, T_world_tool_present, handle,
                                           p_world_palm_from, p_world_body, cfg)
    prep = cache["prep"]
    if prep is None:
        return ""
    P, r, Pg, Rg, ah, Cg, kept, planes, types, sizes, c_h, R_g, R_h = prep
    moves = [T for T, _, leg in way if leg == "move"]
    if not moves:
        return ""
    first = [i for i, (_, _, leg) in enumerate(way) if leg == "move"][0]
    T_prev = way[first - 1][0] if first > 0 else moves[0]
    poses = []
    for T in moves:
        d = float(np.linalg.norm(T[:3, 3] - T_prev[:3, 3]))
        m = max(1, int(np.ceil(d / cfg.waiting_hand_step_m)))
        for j in range(1, m + 1):
            a = j / m
            poses.append(make_T(_slerp_R(T_prev[:3, :3], T[:3, :3], a), T_prev[:3, 3] + a * (T[:3, 3] - T_prev[:3, 3])))
        T_prev = T
    import mujoco

    # Conservative advancement: between two checks the gripper's points move by at most the
    # TCP's travel plus its rotation times the gripper's reach from the TCP, so a pose is
    # checked only once that bound has used up the last gap measured (exact, and it skips
    # most samples of a way that stays clear of the hand).
    reach = _GRIPPER_REACH_M
    budget, T_last = -1.0, None
    for i, T in enumerate(poses):
        if T_last is not None:
            budget -= float(np.linalg.norm(T[:3, 3] - T_last[:3, 3])) + reach * angle_between_rotations(
                T[:3, :3], T_last[:3, :3])
        T_last = T
        if budget > 0.0:
            continue
        far = float(np.linalg.norm(T[:3, 3] - c_h)) - (R_g + R_h)
        if far > cfg.hand_gap_m:
            budget = far - cfg.hand_gap_m
            continue
        # The gripper at T sees the world hand as the gripper at the presentation sees the
        # hand moved by T_present T^-1.
        M = T_world_tcp_present @ np.linalg.inv(T)
        Pm = P @ M[:3, :3].T + M[:3, 3]
        gap = _box_gaps(Pm, r, Cg, Rg, ah)
        for j in np.flatnonzero(gap.min(axis=0) < cfg.hand_gap_m):
            rows = np.flatnonzero(gap[:, j] < cfg.hand_gap_m)
            local = (Pm[rows] - Pg[j]) @ Rg[j]
            t = int(types[j])
            if t == mujoco.mjtGeom.mjGEOM_CAPSULE:
                rad, half = sizes[j, 0], sizes[j, 1]
                z = np.clip(local[:, 2], -half, half)
                dd = np.linalg.norm(local - np.column_stack([np.zeros_like(z), np.zeros_like(z), z]), axis=1) - rad
            elif t == mujoco.mjtGeom.mjGEOM_MESH and planes[j] is not None:
                E = planes[j]
                dd = np.max(local @ E[:, :3].T + E[:, 3], axis=1)
            else:
                continue
            gap[rows, j] = np.maximum(gap[rows, j], dd - r[rows])
        g = float(gap.min())
        budget = g - cfg.hand_gap_m
        if g < cfg.hand_gap_m:
            j = int(np.argmin(gap.min(axis=0)))
            return (f"the gripper would sweep through the receiver's waiting hand on the way ({g * 1000:.0f} mm from "
                    f"{kept[j]} at {T[:3, 3].round(3).tolist()}, {i + 1}/{len(poses)}; least gap "
                    f"{cfg.hand_gap_m * 1000:.0f} mm)")
    return ""


def _waiting_hand_prep(ik, width_m, q_present, T_world_tcp_present, T_world_tool_present, handle, p_world_palm_from,
                       p_world_body, cfg):
    """``_waiting_hand_on_way``'s hand spheres and gripper geoms (None without gripper geoms)."""
    lim = gripper_limit_at(ik, q_present, width_m, T_world_tool_present, handle, p_world_body)
    R_p = palm_orientation(T_world_tool_present, handle, p_world_body)
    p_t = palm_grasp_target(T_world_tool_present, handle, R_p, lim)
    u = np.asarray(p_world_palm_from, float) - p_t
    n = float(np.linalg.norm(u))
    u = np.zeros(3) if n < 1e-9 else u / n
    C, r0 = hand_spheres_local(0.0)
    P = np.concatenate([C @ R_p.T + p_t + dd * u
                        for dd in np.linspace(0.0, cfg.hand_approach_m, cfg.hand_approach_samples)])
    r = np.concatenate([r0] * cfg.hand_approach_samples)
    names, Pg, Rg = _posed_geoms(ik, q_present, width_m)
    sh = _geom_shapes(ik)
    keep = np.array([nm.startswith("gripper/") or nm.startswith("wrist_3") for nm in names])
    if not keep.any():
        return None
    Pg, Rg = Pg[keep], Rg[keep]
    ac, ah = sh.aabb_centre[keep], sh.aabb_half[keep]
    Cg = Pg + np.einsum("mij,mj->mi", Rg, ac)
    kept = [nm for nm, k in zip(names, keep) if k]
    planes = [pl for pl, k in zip(sh.planes, keep) if k]
    types = sh.types[keep]
    sizes = sh.sizes[keep]
    p_tcp = T_world_tcp_present[:3, 3]
    R_g = float(np.max(np.linalg.norm(Cg - p_tcp, axis=1) + np.linalg.norm(ah, axis=1)))
    c_h = P.mean(axis=0)
    R_h = float(np.max(np.linalg.norm(P - c_h, axis=1) + r))
    return P, r, Pg, Rg, ah, Cg, kept, planes, types, sizes, c_h, R_g, R_h


def _hand_on_retract(ik: DampedLeastSquaresIK, T_world_tool_present: Array, handle: HandleGeometry,
                     p_world_body: Array, cfg: "PresentationConfig", gripper_limit_m: float | None,
                     k: int, n: int, T_world_tcp: Array, q: Array, leg: str) -> str:
    """``check_way`` sample check of the retreat after the release: the open gripper
    (``gripper_open_width_m``) keeps ``hand_gap_m`` from the closed hand on the handle, both
    where the robot let go and after the receiver's own first withdrawal (up
    ``hand_clear_lift_m`` and ``hand_clear_pull_m`` toward the body; the two move together,
    so the hand is checked at both ends at every sample). The hand holds the handle where it
    took it: short of ``gripper_limit_m``, the gripper's limit at the presentation
    (``gripper_limit_at``). Returns the reason, or ""."""
    R_p = palm_orientation(T_world_tool_present, handle, p_world_body)
    p_t = palm_grasp_target(T_world_tool_present, handle, R_p, gripper_limit_m)
    C, r = hand_spheres_local(CURL_CLOSED)
    to_body = np.asarray(p_world_body, float) - p_t
    to_body[2] = 0.0
    nb = float(np.linalg.norm(to_body))
    to_body = np.zeros(3) if nb < 1e-9 else to_body / nb
    P0 = C @ R_p.T + p_t
    P1 = P0 + np.array([0.0, 0.0, cfg.hand_clear_lift_m]) + cfg.hand_clear_pull_m * to_body
    gap, near = spheres_to_robot(ik, q, cfg.gripper_open_width_m, np.concatenate([P0, P1]), np.concatenate([r, r]),
                                 cfg.hand_gap_m)
    if gap < cfg.hand_gap_m:
        return (f"the open gripper would come {gap * 1000:.0f} mm from the receiver's hand on the retreat (sample "
                f"{k + 1}/{n}; least gap {cfg.hand_gap_m * 1000:.0f} mm)")
    return ""


def palm_target(T_world_tool: Array, c_tool_handle: Array, p_world_palm: Array, offset_m: float = 0.03) -> Array:
    """Where the receiver's palm will be on the presented handle (3,) [m]: the handle
    centre moved ``offset_m`` toward the palm across the handle (the palm closes on its
    side facing the receiver)."""
    c = T_world_tool[:3, :3] @ c_tool_handle + T_world_tool[:3, 3]
    v = np.asarray(p_world_palm, float) - c
    n = float(np.linalg.norm(v))
    return c if n < 1e-9 else c + offset_m * v / n


def plan_presentation(tool: ToolModel, T_world_tool_desk: Array, grasps: list[GraspPlan], R_world_use: Array,
                      p_world_handover: Array, table_height_m: float, ik: DampedLeastSquaresIK,
                      strategy: str, level: str = "", config: PresentationConfig = PresentationConfig(),
                      admissible: Callable[[Array, Array], bool] | None = None,
                      p_world_shoulder: Array | None = None, max_reach_m: float = 0.85,
                      constraints: dict | None = None, q_home: Array | None = None,
                      p_world_base: Array | None = None,
                      admissible_on_way: Callable[[Array], bool] | None = None,
                      dq_max: Array | None = None, p_world_palm: Array | None = None,
                      p_world_receiver_body: Array | None = None) -> tuple[int, PresentationPlan]:
    """The presentation for the first grasp (of ``grasps``) and orientation that works.

    Args:
        T_world_tool_desk: the tool's pose on the table (4, 4).
        grasps: feasible grasps, best first (their ``T_world_tcp_grasp`` fixes ``T_tool_ee``).
        R_world_use: start-of-use orientations (K, 3, 3) allowed by the contact-pose class.
        p_world_handover: where the handle centre goes (3,) [m].
        admissible: optional test ``(T_world_tool_present, T_world_tcp_present) -> bool``
            (e.g. the hazard rule of the ``auto`` strategy).
        constraints: what the transport keeps (``z_rotation_only``: re-orient in place, then
            translate); it decides the way that is checked.
        admissible_on_way: optional test ``T_world_tool -> bool`` on the way after the
            re-orientation (the hazard rule kept during the transport, 001 §V-B).
        dq_max: the arm's joint speed limits (6,) [rad/s] (default pi).
        p_world_palm: the receiver's palm (3,) [m]; when given, presentations whose wrist
            or gripper bodies come within ``hand_clear_*`` of the palm's target on the
            handle are refused (the hand closing on the handle would touch the robot), and
            so are those where the hand's volume, placed on the handle by the receiver's rule
            and approaching from ``p_world_palm``, comes within ``hand_gap_m`` of the robot's
            collision geometry (``hand_robot_gap``).
        p_world_receiver_body: the receiver's upper body (3,) [m] that orients the palm on
            the handle (default ``receiver_hand.default_receiver_body``).
    Returns:
        (index of the grasp used, the plan). The plan's ``info`` holds the deviation from
        the nearest use orientation (``deviation_deg``), the candidate used, its joint
        distance from the lift configuration and the candidates refused on the way.
    """
    cfg = config
    cons = dict(constraints or {})
    z_only = bool(cons.get("z_rotation_only"))
    dq_lim = np.full(6, np.pi) if dq_max is None else np.asarray(dq_max, float)
    p_h = np.asarray(p_world_handover, float)
    if p_world_shoulder is not None:
        reach = float(np.linalg.norm(p_h - p_world_shoulder))
        if reach > max_reach_m:
            return 0, PresentationPlan(False, f"handover location {p_h.round(3).tolist()} is {reach:.2f} m from the "
                                              f"shoulder, beyond the arm's reach of {max_reach_m:.2f} m",
                                       p_world_handover=p_h, strategy=strategy, level=level, failure="unreachable")
    if not grasps:
        return 0, PresentationPlan(False, "no grasp to present from", p_world_handover=p_h, strategy=strategy, level=level)
    R_use = np.asarray(R_world_use, float).reshape(-1, 3, 3)
    H, c_h = _hull_and_handle(tool)
    # The tool-in-gripper transform held during the transport: the grasp's own
    # ``T_tool_tcp`` (a grasp planner that predicts how the tool settles in the pads gives
    # the settled one), which for a rigid grasp is T_world_tool_desk^-1 T_world_ee_grasp.
    T_tool_tcps = [np.asarray(g.T_tool_tcp, float) for g in grasps]
    distinct: list[int] = []
    for gi, T in enumerate(T_tool_tcps):
        if not any(np.linalg.norm(T[:3, 3] - T_tool_tcps[j][:3, 3]) < cfg.distinct_grasp_m
                   and angle_between_rotations(T[:3, :3], T_tool_tcps[j][:3, :3]) < cfg.distinct_grasp_rad
                   for j in distinct):
            distinct.append(gi)
    hg = _handle_geometry(tool) if p_world_palm is not None else None
    p_body = None
    if hg is not None:
        p_body = (np.asarray(p_world_receiver_body, float) if p_world_receiver_body is not None else
                  default_receiver_body(p_world_palm, np.zeros(3) if p_world_base is None else p_world_base,
                                        table_height_m))
    lifts: dict[int, tuple[Array, Array] | None] = {}

    def lift(gi: int):
        if gi not in lifts:
            g = grasps[gi]
            T_l = g.T_world_tcp_grasp.copy()
            T_l[2, 3] += cfg.lift_height_m
            sol = ik.solve(T_l, [q for q in (g.q_grasp,) if q is not None] or None)
            lifts[gi] = (T_l, sol.q) if sol.ok else None
        return lifts[gi]

    refused, way_refused = 0, 0
    cfg_retract = replace(cfg, wrist_singular_rad=cfg.present_wrist_singular_rad)
    # The handover location, then the same raised (see ``handover_raise_m``) within reach.
    locations = [p_h]
    for dz in cfg.handover_raise_m:
        p_up = p_h + np.array([0.0, 0.0, dz])
        if p_world_shoulder is None or float(np.linalg.norm(p_up - p_world_shoulder)) <= max_reach_m:
            locations.append(p_up)
    fails_loc = [0] * len(locations)
    way_reasons: list[str] = []
    last, last_way = "", ""
    held: tuple[int, int, PresentationPlan] | None = None  # (way rank, grasp, plan)
    for dev, level_R in _deviation_levels(R_use, cfg):
        for i_loc, p_loc in enumerate(locations):
            if fails_loc[i_loc] >= cfg.max_ik_failures:
                continue
            options = []
            for k, R in level_R:
                T_tool = place_tool(tool, R, p_loc, table_height_m, cfg, H, c_h)
                for gi in distinct:
                    g = grasps[gi]
                    T_tcp = T_tool @ T_tool_tcps[gi]
                    turn = angle_between_rotations(g.T_world_tcp_grasp[:3, :3], T_tcp[:3, :3])
                    options.append((turn, gi, k, T_tool, T_tcp))
            options.sort(key=lambda o: o[0])
            # Batches of up to n_ranked IK-feasible candidates, in the order of the rotation
            # from the grasp; within a batch the one nearest in joint space is checked first.
            i_opt = 0
            while i_opt < len(options) and fails_loc[i_loc] < cfg.max_ik_failures:
                ranked = []
                while i_opt < len(options) and len(ranked) < cfg.n_ranked and fails_loc[i_loc] < cfg.max_ik_failures:
                    turn, gi, k, T_tool, T_tcp = options[i_opt]
                    i_opt += 1
                    if p_world_base is not None:
                        r = T_tcp[:2, 3] - p_world_base[:2]
                        if np.dot(T_tcp[:2, 2], r) < cfg.min_outward * np.linalg.norm(r):
                            continue
                    if admissible is not None and not admissible(T_tool, T_tcp):
                        refused += 1
                        continue
                    lf = lift(gi)
                    if lf is None:
                        continue
                    g = grasps[gi]
                    seeds = [q for q in (lf[1], g.q_grasp, q_home) if q is not None]
                    sol = ik.solve(T_tcp, seeds or None)
                    if not sol.ok:
                        fails_loc[i_loc] += 1
                        last = (f"residual {sol.pos_err_m * 1000:.1f} mm, {np.degrees(sol.rot_err_rad):.1f} deg at "
                                f"{T_tcp[:3, 3].round(3).tolist()}")
                        continue
                    if abs(sol.q[2]) > cfg.elbow_max_rad or abs(np.sin(sol.q[4])) < np.sin(cfg.present_wrist_singular_rad):
                        way_refused += 1
                        last_way = (f"the presentation's configuration is at the elbow's fold or the wrist's singularity "
                                    f"(q3 {np.degrees(sol.q[2]):.0f}, q5 {np.degrees(sol.q[4]):.0f} deg)")
                        continue
                    low_w = float(body_points(ik, sol.q, _ABOVE_TABLE)[:, 2].min()) - table_height_m
                    if low_w < cfg.present_wrist_above_table_m:
                        way_refused += 1
                        last_way = (f"the wrist would hang {low_w * 1000:.0f} mm above the table at the presentation "
                                    f"(at least {cfg.present_wrist_above_table_m * 1000:.0f} mm)")
                        continue
                    if p_world_palm is not None:
                        pt = palm_target(T_tool, c_h, p_world_palm)
                        dw = np.linalg.norm(body_points(ik, sol.q, _WRIST) - pt, axis=1).min()
                        dg = np.linalg.norm(body_points(ik, sol.q, _GRIPPER) - pt, axis=1).min()
                        if dw < cfg.hand_clear_wrist_m or dg < cfg.hand_clear_gripper_m:
                            way_refused += 1
                            last_way = (f"the receiver's hand would touch the robot (wrist {dw * 1000:.0f} mm, gripper "
                                        f"{dg * 1000:.0f} mm from the palm)")
                            if len(way_reasons) < _N_REASONS:
                                way_reasons.append(f"{np.degrees(dev):.0f} deg/cand {k}/grasp {gi}: {last_way}")
                            continue
                        if hg is not None:
                            gap, near = hand_robot_gap(ik, sol.q, float(grasps[gi].width_m), T_tool, hg, p_world_palm,
                                                       p_body, cfg)
                            if gap < cfg.hand_gap_m:
                                way_refused += 1
                                last_way = (f"the receiver's hand would come {gap * 1000:.0f} mm from {near} (least gap "
                                            f"{cfg.hand_gap_m * 1000:.0f} mm)")
                                if len(way_reasons) < _N_REASONS:
                                    way_reasons.append(f"{np.degrees(dev):.0f} deg/cand {k}/grasp {gi}: {last_way}")
                                continue
                    jd = float(np.max(np.abs(sol.q - lf[1])))
                    ranked.append((jd, turn, gi, k, T_tool, T_tcp, sol.q))
                ranked.sort(key=lambda o: o[0])
                for jd, turn, gi, k, T_tool, T_tcp, q_sol in ranked:
                    T_l, q_l = lift(gi)
                    T_tcp_tool = np.linalg.inv(T_tool_tcps[gi])
                    on_sample = None
                    if hg is not None:
                        on_sample = functools.partial(_hand_on_way, ik, float(grasps[gi].width_m), T_tcp_tool, hg,
                                                      p_world_palm, p_body, cfg)
                    way_check = None
                    if hg is not None:
                        way_check = functools.partial(_waiting_hand_on_way, ik, float(grasps[gi].width_m), q_sol, T_tcp,
                                                      T_tool, hg, p_world_palm, p_body, cfg=cfg, cache={})
                    kinds = way_kinds(z_only, cfg)
                    refusals: list[str] = []
                    for rank, (turn_first, share) in enumerate(kinds):
                        way = way_to_presentation(T_l, T_tcp, turn_first, cfg, share)
                        why_w = "" if way_check is None else way_check(way)
                        if why_w:
                            ok, why_k = False, why_w
                        else:
                            ok, why_k, q_end = check_way(ik, q_l, way, dq_lim, cfg, T_tcp_tool, H, table_height_m,
                                                         admissible_on_way, on_sample)
                        if ok:
                            break
                        refusals.append(f"{way_name(turn_first, share)}: {why_k}")
                    why = "; ".join(refusals)
                    first_refused = refusals[0] if ok and refusals else ""
                    q_turn = None
                    if not ok and cfg.joint_turn:
                        # Neither Cartesian way tracks: turn in joint space above the grasp, then move.
                        okj, whyj, q_endj, q_turn = _joint_turn_way(ik, q_l, T_l, T_tcp, q_sol, dq_lim, cfg, T_tcp_tool, H,
                                                                    table_height_m, admissible_on_way, on_sample,
                                                                    way_check)
                        if okj:
                            ok, q_end, turn_first, share, rank = True, q_endj, True, 1.0, len(kinds)
                        else:
                            q_turn = None
                            why = f"{why}; joint-space turn: {whyj}"
                    if ok and p_world_base is not None:
                        on_retract, lim = None, None
                        if hg is not None:
                            lim = gripper_limit_at(ik, q_end, float(grasps[gi].width_m), T_tool, hg, p_body)
                            on_retract = functools.partial(_hand_on_retract, ik, T_tool, hg, p_body, cfg, lim)
                        if abs(np.sin(q_end[4])) < np.sin(cfg.present_wrist_singular_rad):
                            ok, why_r = False, (f"the wrist arrives {np.degrees(abs(np.arcsin(np.sin(q_end[4])))):.0f} deg "
                                                f"from its singularity")
                        else:
                            ok, why_r, _ = check_way(ik, q_end, release_and_retract_way(
                                T_tcp, T_tool, hg, p_body, lim, float(grasps[gi].width_m), p_world_base, cfg),
                                dq_lim, cfg_retract, table_height_m=table_height_m, sample_check=on_retract)
                        if not ok:
                            why = f"the retreat after the release fails: {why_r}"
                    if not ok:
                        way_refused += 1
                        last_way = why
                        if len(way_reasons) < _N_REASONS:
                            way_reasons.append(f"{np.degrees(dev):.0f} deg/cand {k}/grasp {gi}: {why}")
                        continue
                    info = {"deviation_deg": float(np.degrees(dev)), "candidate": int(k), "grasp_index": int(gi),
                            "ik_failures": int(sum(fails_loc)), "handover_raised_m": float(p_loc[2] - p_h[2]), "refused": refused, "refused_on_way": way_refused,
                            "turn_from_grasp_deg": float(np.degrees(turn)), "joint_distance_rad": jd,
                            "q_lift": q_l, "refused_on_way_reasons": way_reasons}
                    if q_turn is not None:
                        info["q_turn"] = np.asarray(q_turn, float)
                    # The configuration the tracker arrives in (continuous from the lift) is the
                    # one the episode will hold; report it rather than the planning seed's branch.
                    out_cons = dict(cons, z_rotation_only=True) if turn_first else cons
                    info["turn_first"] = bool(turn_first)
                    if not turn_first:
                        info["turn_share"] = float(share)
                    if first_refused:
                        info["first_way_refused"] = first_refused
                    plan = PresentationPlan(True, "", T_world_tool_present=T_tool, T_world_tcp_present=T_tcp,
                                            p_world_handover=p_loc, q_present=q_end, strategy=strategy, level=level,
                                            constraints=out_cons, info=info)
                    if rank == 0 or not cfg.prefer_turn_first:
                        return gi, plan
                    # A way other than the preferred one: kept while the batch's other
                    # candidates (and, for a way that turns over all of it, the other batches
                    # at this deviation and location) are tried for a better one (001 §V-B:
                    # turned away from the person first; a hammer still turning had met the
                    # held-out hand with its gripper).
                    if held is None or rank < held[0]:
                        held = (rank, gi, plan)
                if held is not None and held[0] <= 1:
                    return held[1], held[2]
            if held is not None:
                return held[1], held[2]
        if all(f >= cfg.max_ik_failures for f in fails_loc):
            break
    fails = int(sum(fails_loc))
    if refused and not fails and not way_refused:
        why = (f"every orientation within {np.degrees(cfg.max_deviation_rad):.0f} deg of the use orientations breaks "
               f"the strategy's rule ({refused} refused)")
    elif way_refused:
        why = (f"no presentation within {np.degrees(cfg.max_deviation_rad):.0f} deg of the use orientation at "
               f"{p_h.round(3).tolist()} can be reached on a trackable way ({way_refused} refused on the way; last: "
               f"{last_way}; {fails} without IK, {refused} breaking the rule)")
    else:
        why = (f"no inverse-kinematics solution for a presentation within {np.degrees(cfg.max_deviation_rad):.0f} deg of "
               f"the use orientation at {p_h.round(3).tolist()} ({fails} tried, {refused} refused; last: {last})")
    return 0, PresentationPlan(False, why, p_world_handover=p_h, strategy=strategy, level=level, failure="unreachable")

"""The TCP's ways the episode takes: from the lift pose to the presentation (turning first,
or turning while it moves), and after the release the opening shift and the retreat; each
sample with the time the min-jerk timing gives its step
(:mod:`robot_handover.planning.presentation`)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from robot_handover.geometry import MIN_JERK_PEAK, angle_between_rotations, make_T, so3_exp, so3_log
from robot_handover.planning.presentation.config import PresentationConfig
from robot_handover.planning.receiver_hand import HandleGeometry, palm_grasp_target, palm_orientation
from robot_handover.planning.release_opening import release_shift, release_shift_direction

Array = NDArray[np.float64]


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

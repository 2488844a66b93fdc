"""Handover location and the handle-first presentation.

Handover location (paper 001 §V-B): on the line from the robot base to the
receiver's palm, at a safety distance from the palm, so the robot stops short of
the person and the person closes the gap. Its height is kept at least
``min_height_above_table_m`` above the table so a presented tool clears it.

Handle-first presentation (the baseline of paper 000 Fig. 4, "typical"): the
tool lies horizontal, its handle toward the receiver, its primary axis along the
horizontal direction from the handover location to the palm; the TCP keeps the
grasp's transform to the tool.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from robot_handover.kinematics.ik import DampedLeastSquaresIK
from robot_handover.geometry import make_T
from robot_handover.planning.plans import PresentationPlan
from robot_handover.planning.presentation_refusals import out_of_reach_refusal
from robot_handover.refusal import Refusal, RefusalCode

Array = np.ndarray

#: The six palm keypoints of the MediaPipe hand (wrist, thumb CMC, index/middle/ring/pinky MCP).
PALM_KEYPOINTS = (0, 1, 5, 9, 13, 17)
_PALM_INDEX = np.array(PALM_KEYPOINTS)


def palm_centre(keypoints_world: Array) -> Array:
    """Palm centre (3,) [m]: the mean of the six palm keypoints (001 §V-A)."""
    P = np.asarray(keypoints_world, float)[_PALM_INDEX]
    if not np.isfinite(P).all():
        raise ValueError("palm keypoints contain NaN: the hand is not tracked")
    # P.mean(axis=0)'s arithmetic (the rows summed, then divided by their count), without
    # its wrapper: this runs every control tick.
    return np.add.reduce(P, axis=0) / len(PALM_KEYPOINTS)


@dataclass(frozen=True)
class HandoverPointConfig:
    """Attributes:
    safety_distance_m: distance kept from the palm along the base-palm line [m].
    min_height_above_table_m: lowest handover height above the table top [m].
    max_reach_m: the arm's reach from the shoulder [m] (UR5e: 0.85 m).
    """

    safety_distance_m: float = 0.22
    min_height_above_table_m: float = 0.28
    max_reach_m: float = 0.85


def handover_point(p_world_base: Array, p_world_palm: Array, table_height_m: float,
                   config: HandoverPointConfig = HandoverPointConfig()) -> Array:
    """The handover location (3,) [m] on the base→palm line, ``safety_distance_m`` short of the palm."""
    base = np.asarray(p_world_base, float)
    palm = np.asarray(p_world_palm, float)
    d = palm - base
    n = float(np.linalg.norm(d))
    if n < 1e-6:
        raise ValueError(f"palm {palm.tolist()} coincides with the robot base {base.tolist()}")
    p = palm - config.safety_distance_m * d / n
    p[2] = max(p[2], table_height_m + config.min_height_above_table_m)
    return p


def plan_handle_first(p_world_handover: Array, p_world_palm: Array, T_tool_tcp: Array, handle_center_tool: Array,
                      handle_axis_tool: Array, ik: DampedLeastSquaresIK, q_seed: Array,
                      p_world_shoulder: Array | None = None, max_reach_m: float = 0.85,
                      R_world_tool_now: Array | None = None) -> PresentationPlan:
    """Tool horizontal, handle toward the palm, handle centre at the handover location.

    With ``R_world_tool_now`` (the tool's orientation as grasped) the presentation is that
    orientation turned about world z only, so the top-down grasp stays top-down; this is
    also robust to a roll error of a perceived round tool about its own axis. Without it,
    the tool frame's z is kept as close to world up as possible.
    """
    p_h = np.asarray(p_world_handover, float)
    to_palm = np.asarray(p_world_palm, float) - p_h
    to_palm[2] = 0.0
    if np.linalg.norm(to_palm) < 1e-6:
        to_palm = np.array([0.0, 1.0, 0.0])
    to_palm /= np.linalg.norm(to_palm)
    out_of_reach = out_of_reach_refusal(p_h, p_world_shoulder, max_reach_m)
    if out_of_reach is not None:
        return PresentationPlan(False, p_world_handover=p_h, strategy="handle_first", refusal=out_of_reach)
    # The handle axis points toward the functional end: it must point away from the palm.
    a_world = -to_palm
    if R_world_tool_now is not None:
        R_world_tool = _R_yaw_to(np.asarray(R_world_tool_now, float), np.asarray(handle_axis_tool, float), a_world)
    else:
        R_world_tool = _R_mapping(np.asarray(handle_axis_tool, float), a_world)
    p_tool = p_h - R_world_tool @ np.asarray(handle_center_tool, float)
    T_world_tool = make_T(R_world_tool, p_tool)
    T_tcp = T_world_tool @ T_tool_tcp
    sol = ik.solve(T_tcp, [q_seed])
    if not sol.ok:
        why = Refusal(RefusalCode.PRESENT_IK_FAILED,
                      f"no inverse-kinematics solution for the presentation at {p_h.round(3).tolist()} (residual "
                      f"{sol.pos_err_m * 1000:.1f} mm, {np.degrees(sol.rot_err_rad):.1f} deg)",
                      {"pos_err_m": float(sol.pos_err_m), "rot_err_rad": float(sol.rot_err_rad)})
        return PresentationPlan(False, T_world_tool_present=T_world_tool, T_world_tcp_present=T_tcp,
                                p_world_handover=p_h, strategy="handle_first", failure="unreachable", refusal=why)
    return PresentationPlan(True, "", T_world_tool_present=T_world_tool, T_world_tcp_present=T_tcp, p_world_handover=p_h,
                            q_present=sol.q, strategy="handle_first")


def _R_yaw_to(R_world_tool: Array, axis_tool: Array, axis_world: Array) -> Array:
    """``R_world_tool`` turned about world z so the horizontal part of the tool axis points
    along the horizontal part of ``axis_world``."""
    a = R_world_tool @ (axis_tool / np.linalg.norm(axis_tool))
    yaw_now = np.arctan2(a[1], a[0])
    yaw_goal = np.arctan2(axis_world[1], axis_world[0])
    d = yaw_goal - yaw_now
    c, s_ = np.cos(d), np.sin(d)
    return np.array([[c, -s_, 0.0], [s_, c, 0.0], [0.0, 0.0, 1.0]]) @ R_world_tool


def _R_mapping(axis_tool: Array, axis_world: Array) -> Array:
    """Rotation that maps the tool-frame ``axis_tool`` onto ``axis_world`` while keeping the
    tool's z as close to world up as possible (the tool stays 'lying flat')."""
    a = axis_tool / np.linalg.norm(axis_tool)
    # Tool frame basis with a as first axis and the tool z as the up hint.
    z_hint = np.array([0.0, 0.0, 1.0])
    za = z_hint - np.dot(z_hint, a) * a
    za /= np.linalg.norm(za)
    B_tool = np.column_stack([a, np.cross(za, a), za])
    w = axis_world / np.linalg.norm(axis_world)
    zw = np.array([0.0, 0.0, 1.0]) - np.dot([0.0, 0.0, 1.0], w) * w
    zw /= np.linalg.norm(zw)
    B_world = np.column_stack([w, np.cross(zw, w), zw])
    return B_world @ B_tool.T

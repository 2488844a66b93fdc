"""The checks of a candidate presentation itself, before its way is checked: the gripper
pointing outward, the arm's configuration off the elbow's fold and the wrist's
singularity, the wrist above the table, the receiver's hand clear of the robot. Each
returns the reason to refuse, or "" (:mod:`robot_handover.planning.presentation`)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from robot_handover.kinematics.ik import DampedLeastSquaresIK
from robot_handover.planning.presentation.config import PresentationConfig
from robot_handover.planning.presentation.hand_clearance import hand_robot_gap, palm_target
from robot_handover.planning.presentation.robot_geometry import _ABOVE_TABLE, _GRIPPER, _WRIST, body_points
from robot_handover.planning.receiver_hand import HandleGeometry

Array = NDArray[np.float64]


def points_back(T_world_tcp: Array, p_world_base: Array, cfg: PresentationConfig) -> bool:
    """Whether the TCP's approach axis (z of ``T_world_tcp`` (4, 4)) points back at the
    robot's base (3,) [m] beyond ``min_outward`` (horizontal cosine): out of the workspace."""
    r = T_world_tcp[:2, 3] - p_world_base[:2]
    return np.dot(T_world_tcp[:2, 2], r) < cfg.min_outward * np.linalg.norm(r)


def configuration_refusal(q: Array, cfg: PresentationConfig) -> str:
    """The presentation's configuration ``q`` (6,) [rad] beyond ``elbow_max_rad`` or within
    ``present_wrist_singular_rad`` of the wrist's singularity: the reason, or ""."""
    if abs(q[2]) > cfg.elbow_max_rad or abs(np.sin(q[4])) < np.sin(cfg.present_wrist_singular_rad):
        return (f"the presentation's configuration is at the elbow's fold or the wrist's singularity "
                f"(q3 {np.degrees(q[2]):.0f}, q5 {np.degrees(q[4]):.0f} deg)")
    return ""


def wrist_height_refusal(ik: DampedLeastSquaresIK, q: Array, table_height_m: float, cfg: PresentationConfig) -> str:
    """The forearm's and wrists' origins at ``q`` (6,) [rad] less than
    ``present_wrist_above_table_m`` above the table: the reason, or ""."""
    low_w = float(body_points(ik, q, _ABOVE_TABLE)[:, 2].min()) - table_height_m
    if low_w < cfg.present_wrist_above_table_m:
        return (f"the wrist would hang {low_w * 1000:.0f} mm above the table at the presentation "
                f"(at least {cfg.present_wrist_above_table_m * 1000:.0f} mm)")
    return ""


def palm_clear_refusal(ik: DampedLeastSquaresIK, q: Array, T_world_tool: Array, c_tool_handle: Array,
                       p_world_palm: Array, cfg: PresentationConfig) -> str:
    """The wrist links' or the gripper bodies' origins at ``q`` (6,) [rad] within
    ``hand_clear_wrist_m`` / ``hand_clear_gripper_m`` of the receiver's palm target on the
    handle of the tool at ``T_world_tool`` (4, 4) (handle centre ``c_tool_handle`` (3,) [m,
    tool frame], palm at ``p_world_palm`` (3,) [m]): the reason, or ""."""
    pt = palm_target(T_world_tool, c_tool_handle, p_world_palm)
    dw = np.linalg.norm(body_points(ik, q, _WRIST) - pt, axis=1).min()
    dg = np.linalg.norm(body_points(ik, q, _GRIPPER) - pt, axis=1).min()
    if dw < cfg.hand_clear_wrist_m or dg < cfg.hand_clear_gripper_m:
        return (f"the receiver's hand would touch the robot (wrist {dw * 1000:.0f} mm, gripper "
                f"{dg * 1000:.0f} mm from the palm)")
    return ""


def hand_gap_refusal(ik: DampedLeastSquaresIK, q: Array, width_m: float, T_world_tool: Array,
                     handle: HandleGeometry, p_world_palm: Array, p_world_body: Array,
                     cfg: PresentationConfig) -> str:
    """The receiver's hand volume on the handle, approaching from ``p_world_palm`` (3,) [m],
    within ``hand_gap_m`` of the robot's collision geometry at ``q`` (6,) [rad] with the
    gripper closed to ``width_m`` [m] (``hand_robot_gap``): the reason, or ""."""
    gap, near = hand_robot_gap(ik, q, width_m, T_world_tool, handle, p_world_palm, p_world_body, cfg)
    if gap < cfg.hand_gap_m:
        return f"the receiver's hand would come {gap * 1000:.0f} mm from {near} (least gap {cfg.hand_gap_m * 1000:.0f} mm)"
    return ""


def turn_reaches_table(T_world_tcp_lift: Array, R_world_tcp_present: Array, T_tcp_tool: Array, hull_tool: Array,
                       table_height_m: float, cfg: PresentationConfig) -> bool:
    """Whether the tool, turned into the presentation's TCP orientation
    ``R_world_tcp_present`` (3, 3) above the grasp, reaches within
    ``path_table_clearance_m`` of the table even at the highest turn the search tries (the
    lift pose ``T_world_tcp_lift`` (4, 4) raised by the largest of ``joint_turn_rises_m``
    with ``joint_turn``): then no way of a presentation that turns in place first passes,
    and its candidate is refused before its inverse kinematics and ways (the 48 cm hacksaw
    upright: 236 candidates refused on the way in 6.4 s of planning)."""
    rise = max(cfg.joint_turn_rises_m) if cfg.joint_turn and cfg.joint_turn_rises_m else 0.0
    T = np.eye(4)
    T[:3, :3] = R_world_tcp_present
    T[:3, 3] = T_world_tcp_lift[:3, 3] + np.array([0.0, 0.0, rise])
    T_tool = T @ T_tcp_tool
    low = float((np.asarray(hull_tool, float) @ T_tool[:3, :3].T + T_tool[:3, 3])[:, 2].min())
    return low < table_height_m + cfg.path_table_clearance_m

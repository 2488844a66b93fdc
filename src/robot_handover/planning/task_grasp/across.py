"""The grasp across the primary axis at one position along it (000 §II-D: top-down, the
opening across the axis): its checks and, where they pass, its plans (:mod:`robot_handover.planning.task_grasp`)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from robot_handover.geometry import R_from_axis_angle, make_T
from robot_handover.kinematics.ik import DampedLeastSquaresIK
from robot_handover.planning.task_grasp.config import TaskGraspConfig
from robot_handover.planning.task_grasp.frame import AdjustedFrame
from robot_handover.planning.task_grasp.grasp_check import GraspCheck, _grasps_at
from robot_handover.planning.task_grasp.settle import _polygon_centroid, _settle, pad_section
from robot_handover.planning.squeeze import squeeze
from robot_handover.tools.model import ToolModel

Array = NDArray[np.float64]


def _check_position(tool: ToolModel, frame: AdjustedFrame, s: float, table_height_m: float, ik: DampedLeastSquaresIK,
                    max_opening_m: float, T_world_tool: Array, cfg: TaskGraspConfig, q_seed: Array | None,
                    solve_ik: bool = True) -> GraspCheck:
    """The checks of a grasp across the axis at ``s`` [m along the primary axis]; the plans
    at ``s`` when they pass. ``solve_ik`` False stops after the geometric checks (no plans:
    the extent of a feasible interval is sought with it)."""
    lo, hi = s - cfg.pad_half_length_m, s + cfg.pad_half_length_m
    if frame.handle_interval_m is not None:
        h0, h1 = frame.handle_interval_m
        if hi > h0 - cfg.handle_clearance_m and lo < h1 + cfg.handle_clearance_m:
            return GraspCheck(s, False, f"the pads at {s * 1000:+.0f} mm would touch the handle "
                                        f"[{h0 * 1000:+.0f}, {h1 * 1000:+.0f}] mm", check="handle")
        front = cfg.receiver_front_m(frame.handle_interval_m, s - cfg.gripper_half_width_m)
        if s - cfg.gripper_half_width_m < front + cfg.receiver_gap_m:
            return GraspCheck(s, False, f"the fingers at {s * 1000:+.0f} mm (+-{cfg.gripper_half_width_m * 1000:.1f} mm) would meet the receiver's hand on the handle "
                                        f"(its edge at {front * 1000:+.0f} mm, gap {cfg.receiver_gap_m * 1000:.0f} mm)",
                              check="receiver")
    if lo < frame.x_range_m[0] or hi > frame.x_range_m[1]:
        return GraspCheck(s, False, f"the pads at {s * 1000:+.0f} mm would overhang the tool's end", check="end")
    width, top, bottom, nfill = frame.band(lo, hi)
    if nfill == 0 or width < 1e-3:
        return GraspCheck(s, False, f"no material between the pads at {s * 1000:+.0f} mm", check="material")
    c_z = frame.T_world_adj[2, 3]
    # TCP height as in grasp_topdown: the section's mid height, but the finger links' lowest
    # point at least tip_clearance_m above the table.
    z_mid = c_z + 0.5 * (top + bottom)
    depth = cfg.pad_depth_m(width)
    z_tcp = max(z_mid, table_height_m + cfg.tip_clearance_m + depth)
    contact = frame.side_contact_height(lo, hi, z_tcp - depth - c_z, cfg.pad_length_m, cfg.side_band_m)
    if contact < cfg.min_contact_height_m:
        return GraspCheck(s, False, f"the tool lies too flat at {s * 1000:+.0f} mm for a top-down grasp: the pads would "
                                    f"touch {contact * 1000:.1f} mm of its sides (at least "
                                    f"{cfg.min_contact_height_m * 1000:.0f} mm)", width, "too_flat", check="flat")
    if width > cfg.max_width_m:
        return GraspCheck(s, False, f"the tool is {width * 1000:.0f} mm wide at {s * 1000:+.0f} mm, wider than the "
                                    f"{cfg.max_width_m * 1000:.0f} mm the finger-tip model allows", width, check="wide")
    w_min = frame.band_min_width(lo, hi)
    if width - w_min > cfg.max_width_change_m:
        return GraspCheck(s, False, f"the tool's width changes {1000 * (width - w_min):.0f} mm across the pads at "
                                    f"{s * 1000:+.0f} mm: the pads would squeeze it out", width,
                          check="wedge")
    if width + cfg.width_margin_m > max_opening_m:
        return GraspCheck(s, False, f"the tool is {width * 1000:.0f} mm wide at {s * 1000:+.0f} mm; the gripper opens "
                                    f"{max_opening_m * 1000:.0f} mm (margin {cfg.width_margin_m * 1000:.0f} mm)", width,
                          check="opening")
    for a, b in ((lo - cfg.release_slide_m, lo - 1e-4), (hi + 1e-4, hi + cfg.release_slide_m)):
        w_near, _, _, n_near = frame.band(a, b)
        if n_near and w_near + cfg.width_margin_m > max_opening_m:
            return GraspCheck(s, False, f"a part {w_near * 1000:.0f} mm wide within {cfg.release_slide_m * 1000:.0f} mm of "
                                        f"the pads at {s * 1000:+.0f} mm would catch the open fingers (opening "
                                        f"{max_opening_m * 1000:.0f} mm) as the receiver pulls the tool", width,
                              check="slide")
    # Collision-free approach: the gripper body passes above the tool around the grasp.
    _, top_body, _, _ = frame.band(s - cfg.body_half_depth_m, s + cfg.body_half_depth_m)
    if c_z + top_body > z_tcp + cfg.body_above_tcp_m:
        return GraspCheck(s, False, f"the tool rises {1000 * (c_z + top_body - table_height_m):.0f} mm above the table "
                                    f"near {s * 1000:+.0f} mm: the gripper body would hit it", width, check="body")
    if not solve_ik:
        return GraspCheck(s, True, "", width)
    x = frame.T_world_adj[:3, 0]
    p = frame.T_world_adj[:3, 3] + s * x
    p = np.array([p[0], p[1], z_tcp])
    # The squeeze (Goldberg's diameter function of the section between the pads): where the
    # section sits at a maximum of its width (a hexagon across its corners) the gripper is
    # tilted about the primary axis so that the part turns toward one known side; the plan's
    # T_tool_tcp is the settled transform, the one that holds during the transport.
    z_pad_lo = z_tcp - depth - c_z
    H = pad_section(tool, frame, T_world_tool, lo, hi, z_pad_lo, z_pad_lo + cfg.pad_length_m)
    tilt, sq = 0.0, None
    if len(H) >= 2:
        sq, tilt = _settle(H, cfg.roll_tilt_rad, cfg)
        if tilt != 0.0:
            # The tilted pads' and body's lowest edges must keep their clearances.
            w_half = 0.5 * width
            drop = depth * np.cos(tilt) + (w_half + cfg.pad_thickness_m) * np.sin(abs(tilt))
            body = cfg.body_above_tcp_m * np.cos(tilt) - cfg.body_half_width_m * np.sin(abs(tilt))
            # The TCP rises where the tilted pads would come too low (the pads are 37 mm
            # long: a thin shaft stays between them).
            z_tilt = max(z_tcp, table_height_m + cfg.tip_clearance_m + drop)
            if z_tilt - z_tcp > 0.25 * cfg.pad_length_m or c_z + top_body > z_tilt + body:
                sq, tilt = squeeze(H, 0.0, 1.0, cfg.squeeze), 0.0
            else:
                z_tcp = z_tilt
    R_tilt = R_from_axis_angle(x, tilt)
    p[2] = z_tcp
    T_world_tool_settled = np.asarray(T_world_tool, float)
    if sq is not None and sq.turn_rad != 0.0 and not (sq.at_maximum and tilt == 0.0):
        c_sec = _polygon_centroid(H)
        p_axis = frame.T_world_adj[:3, 3] + s * x + frame.T_world_adj[:3, :3] @ np.array([0.0, c_sec[0], c_sec[1]])
        R_turn = R_from_axis_angle(x, sq.turn_rad)
        T_turn = make_T(R_turn, p_axis - R_turn @ p_axis)
        T_world_tool_settled = T_turn @ T_world_tool_settled
    settle_info = {"closing": "across", "tilt_rad": tilt, "roll_turn_rad": 0.0 if sq is None else sq.turn_rad,
                   "roll_at_maximum": bool(sq is not None and sq.at_maximum),
                   "roll_predicted": not (sq is not None and sq.at_maximum and tilt == 0.0),
                   "width_settled_m": width if sq is None else sq.width_m}
    return _grasps_at(tool, T_world_tool, T_world_tool_settled, p, x, R_tilt, s, width, settle_info, "a top-down",
                      ik, cfg, q_seed)

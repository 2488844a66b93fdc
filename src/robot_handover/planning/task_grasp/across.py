"""The grasp across the primary axis at one position along it (000 §II-D: top-down, the
opening across the axis): its checks and, where they pass, its plans (:mod:`robot_handover.planning.task_grasp`)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from robot_handover.geometry import R_from_axis_angle, make_T
from robot_handover.planning.grasp_hold import hold_need
from robot_handover.planning.task_grasp.config import TaskGraspConfig
from robot_handover.planning.task_grasp.frame import AdjustedFrame
from robot_handover.planning.task_grasp.grasp_check import GraspCheck, GraspScene, _grasps_at
from robot_handover.planning.task_grasp.settle import _polygon_centroid, _settle, pad_section
from robot_handover.planning.squeeze import SqueezeResult, squeeze
from robot_handover.refusal import Refusal, RefusalCode

Array = NDArray[np.float64]


def _check_position(scene: GraspScene, s: float, solve_ik: bool = True) -> GraspCheck:
    """The checks of a grasp across the axis at ``s`` [m along the primary axis]; the plans
    at ``s`` when they pass. ``solve_ik`` False stops after the geometric checks (no plans:
    the extent of a feasible interval is sought with it)."""
    cfg, frame = scene.cfg, scene.frame
    lo, hi = s - cfg.pad_half_length_m, s + cfg.pad_half_length_m
    refusal = _handle_refusal(frame, s, lo, hi, cfg)
    if refusal is not None:
        return refusal
    if lo < frame.x_range_m[0] or hi > frame.x_range_m[1]:
        return GraspCheck(s, False, f"the pads at {s * 1000:+.0f} mm would overhang the tool's end", check="end")
    width, top, bottom, nfill = frame.band(lo, hi)
    if nfill == 0 or width < 1e-3:
        return GraspCheck(s, False, f"no material between the pads at {s * 1000:+.0f} mm", check="material")
    site = _site(scene, s, lo, hi, width, top, bottom)
    refusal = (_contact_refusal(scene, site) or _width_refusal(scene, site) or _opening_refusal(scene, site)
               or _body_refusal(scene, site) or _hold_refusal(scene, site))
    if refusal is not None:
        return refusal
    if not solve_ik:
        return GraspCheck(s, True, "", width)
    return _plans_across(scene, site)


@dataclass(frozen=True)
class _Site:
    """A grasp across the axis at ``s`` [m along it]: the pads over [``lo``, ``hi``] [m], the
    tool's largest ``width`` [m] between them, the adjusted frame's origin height ``c_z`` [m,
    world], the fingers' lowest point ``depth`` [m] below the TCP and the TCP's height
    ``z_tcp`` [m, world]."""

    s: float
    lo: float
    hi: float
    width: float
    c_z: float
    depth: float
    z_tcp: float


def _site(scene: GraspScene, s: float, lo: float, hi: float, width: float, top: float, bottom: float) -> _Site:
    """The site at ``s`` with the band's ``width``, ``top`` and ``bottom`` [m]."""
    cfg = scene.cfg
    c_z = scene.frame.T_world_adj[2, 3]
    # TCP height as in grasp_topdown: the section's mid height, but the finger links' lowest
    # point at least tip_clearance_m above the table.
    z_mid = c_z + 0.5 * (top + bottom)
    depth = cfg.pad_depth_m(width)
    z_tcp = max(z_mid, scene.table_height_m + cfg.tip_clearance_m + depth)
    return _Site(s, lo, hi, width, c_z, depth, z_tcp)


def _handle_refusal(frame: AdjustedFrame, s: float, lo: float, hi: float, cfg: TaskGraspConfig) -> GraspCheck | None:
    """The pads over [``lo``, ``hi``] [m] too near the handle, or the fingers at ``s`` [m]
    meeting the receiver's hand on it: the refusal, or None."""
    if frame.handle_interval_m is None:
        return None
    h0, h1 = frame.handle_interval_m
    if hi > h0 - cfg.handle_clearance_m and lo < h1 + cfg.handle_clearance_m:
        return GraspCheck(s, False, f"the pads at {s * 1000:+.0f} mm would touch the handle "
                                    f"[{h0 * 1000:+.0f}, {h1 * 1000:+.0f}] mm", check="handle")
    front = cfg.receiver_front_m(frame.handle_interval_m, s - cfg.gripper_half_width_m)
    if s - cfg.gripper_half_width_m < front + cfg.receiver_gap_m:
        return GraspCheck(s, False, f"the fingers at {s * 1000:+.0f} mm (+-{cfg.gripper_half_width_m * 1000:.1f} mm) "
                                    f"would meet the receiver's hand on the handle "
                                    f"(its edge at {front * 1000:+.0f} mm, gap {cfg.receiver_gap_m * 1000:.0f} mm)",
                          check="receiver")
    return None


def _contact_refusal(scene: GraspScene, site: _Site) -> GraspCheck | None:
    """The pads touching less than ``min_contact_height_m`` of the part's sides: the refusal, or None."""
    cfg, s = scene.cfg, site.s
    contact = scene.frame.side_contact_height(site.lo, site.hi, site.z_tcp - site.depth - site.c_z, cfg.pad_length_m,
                                              cfg.side_band_m)
    if contact < cfg.min_contact_height_m:
        return GraspCheck(s, False, width_m=site.width, check="flat", refusal=Refusal(
            RefusalCode.TOO_FLAT, f"the tool lies too flat at {s * 1000:+.0f} mm for a top-down grasp: the pads would "
                                  f"touch {contact * 1000:.1f} mm of its sides (at least "
                                  f"{cfg.min_contact_height_m * 1000:.0f} mm)", {"contact_height_m": contact}))
    return None


def _width_refusal(scene: GraspScene, site: _Site) -> GraspCheck | None:
    """The tool wider than the finger-tip model allows, or its width changing by more than
    ``max_width_change_m`` across the pads (a wedge): the refusal, or None."""
    cfg, s, width = scene.cfg, site.s, site.width
    if width > cfg.max_width_m:
        return GraspCheck(s, False, f"the tool is {width * 1000:.0f} mm wide at {s * 1000:+.0f} mm, wider than the "
                                    f"{cfg.max_width_m * 1000:.0f} mm the finger-tip model allows", width, check="wide")
    w_min = scene.frame.band_min_width(site.lo, site.hi)
    if width - w_min > cfg.max_width_change_m:
        return GraspCheck(s, False, f"the tool's width changes {1000 * (width - w_min):.0f} mm across the pads at "
                                    f"{s * 1000:+.0f} mm: the pads would squeeze it out", width,
                          check="wedge")
    return None


def _opening_refusal(scene: GraspScene, site: _Site) -> GraspCheck | None:
    """The tool, or a part within ``release_slide_m`` of the pads, too wide for the opening
    (with ``width_margin_m``): the refusal, or None."""
    cfg, s, width, max_opening_m = scene.cfg, site.s, site.width, scene.max_opening_m
    if width + cfg.width_margin_m > max_opening_m:
        return GraspCheck(s, False, f"the tool is {width * 1000:.0f} mm wide at {s * 1000:+.0f} mm; the gripper opens "
                                    f"{max_opening_m * 1000:.0f} mm (margin {cfg.width_margin_m * 1000:.0f} mm)", width,
                          check="opening")
    lo, hi = site.lo, site.hi
    for a, b in ((lo - cfg.release_slide_m, lo - 1e-4), (hi + 1e-4, hi + cfg.release_slide_m)):
        w_near, _, _, n_near = scene.frame.band(a, b)
        if n_near and w_near + cfg.width_margin_m > max_opening_m:
            return GraspCheck(s, False, f"a part {w_near * 1000:.0f} mm wide within {cfg.release_slide_m * 1000:.0f} mm of "
                                        f"the pads at {s * 1000:+.0f} mm would catch the open fingers (opening "
                                        f"{max_opening_m * 1000:.0f} mm) as the receiver pulls the tool", width,
                              check="slide")
    return None


def _body_top(scene: GraspScene, s: float) -> float:
    """The tool's highest point [m, adjusted frame] within ``body_half_depth_m`` of ``s``."""
    _, top_body, _, _ = scene.frame.band(s - scene.cfg.body_half_depth_m, s + scene.cfg.body_half_depth_m)
    return top_body


def _body_refusal(scene: GraspScene, site: _Site) -> GraspCheck | None:
    """Collision-free approach: the gripper body passes above the tool around the grasp.
    The refusal, or None."""
    top_body = _body_top(scene, site.s)
    if site.c_z + top_body > site.z_tcp + scene.cfg.body_above_tcp_m:
        return GraspCheck(site.s, False, f"the tool rises {1000 * (site.c_z + top_body - scene.table_height_m):.0f} mm "
                                         f"above the table near {site.s * 1000:+.0f} mm: the gripper body would hit it",
                          site.width, check="body")
    return None


def _hold_refusal(scene: GraspScene, site: _Site) -> GraspCheck | None:
    """The squeeze that keeps the tool from turning out of the pads at the site more than
    the gripper gives at its width (:mod:`robot_handover.planning.grasp_hold`): the
    refusal, or None. The closing axis is horizontal and across the primary axis."""
    cfg, frame, s = scene.cfg, scene.frame, site.s
    x = frame.T_world_adj[:3, 0]
    p = frame.T_world_adj[:3, 3] + s * x
    y = np.cross([0.0, 0.0, 1.0], x)
    y /= max(float(np.linalg.norm(y)), 1e-12)
    T_world_tcp = make_T(np.column_stack([x, y, np.cross(x, y)]), [p[0], p[1], site.z_tcp])
    T_tool_tcp = np.linalg.inv(scene.T_world_tool) @ T_world_tcp
    h = hold_need(scene.tool.mass_kg, scene.tool.com_tool_m, T_tool_tcp, site.width, cfg.hold)
    if h.holds:
        return None
    return GraspCheck(s, False, width_m=site.width, check="hold", refusal=Refusal(
        RefusalCode.WOULD_TURN, f"the tool would turn out of the pads at {s * 1000:+.0f} mm: its weight acts "
                                f"{h.lever_m * 1000:.0f} mm from the closing axis, holding it takes {h.needed_n:.0f} N "
                                f"of squeeze and the gripper gives {h.most_n:.0f} N at {site.width * 1000:.0f} mm",
        {"squeeze_needed_n": h.needed_n, "squeeze_max_n": h.most_n, "lever_m": h.lever_m}))


def _plans_across(scene: GraspScene, site: _Site) -> GraspCheck:
    """The plans at a site that passed the geometric checks, the gripper tilted and the
    tool's settled pose predicted by the squeeze."""
    cfg, frame, s = scene.cfg, scene.frame, site.s
    x = frame.T_world_adj[:3, 0]
    p = frame.T_world_adj[:3, 3] + s * x
    p = np.array([p[0], p[1], site.z_tcp])
    # The squeeze (Goldberg's diameter function of the section between the pads): where the
    # section sits at a maximum of its width (a hexagon across its corners) the gripper is
    # tilted about the primary axis so that the part turns toward one known side; the plan's
    # T_tool_tcp is the settled transform, the one that holds during the transport.
    z_pad_lo = site.z_tcp - site.depth - site.c_z
    H = pad_section(scene.tool, frame, scene.T_world_tool, site.lo, site.hi, z_pad_lo, z_pad_lo + cfg.pad_length_m)
    sq, tilt, z_tcp = _squeeze_and_tilt(scene, site, H)
    R_tilt = R_from_axis_angle(x, tilt)
    p[2] = z_tcp
    T_world_tool_settled = _settled_tool(scene, s, x, H, sq, tilt)
    settle_info = {"closing": "across", "tilt_rad": tilt, "roll_turn_rad": 0.0 if sq is None else sq.turn_rad,
                   "roll_at_maximum": bool(sq is not None and sq.at_maximum),
                   "roll_predicted": not (sq is not None and sq.at_maximum and tilt == 0.0),
                   "width_settled_m": site.width if sq is None else sq.width_m}
    return _grasps_at(scene, T_world_tool_settled, p, x, R_tilt, s, site.width, settle_info, "a top-down")


def _squeeze_and_tilt(scene: GraspScene, site: _Site, H: Array) -> tuple[SqueezeResult | None, float, float]:
    """The squeeze of the pads' section ``H`` (K, 2) (None without one), the gripper's tilt
    about the axis [rad] and the TCP's height [m, world] with it: a tilt whose pads or body
    would come too low is dropped (untilted squeeze)."""
    cfg = scene.cfg
    z_tcp = site.z_tcp
    tilt, sq = 0.0, None
    if len(H) >= 2:
        sq, tilt = _settle(H, cfg.roll_tilt_rad, cfg)
        if tilt != 0.0:
            # The tilted pads' and body's lowest edges must keep their clearances.
            w_half = 0.5 * site.width
            drop = site.depth * np.cos(tilt) + (w_half + cfg.pad_thickness_m) * np.sin(abs(tilt))
            body = cfg.body_above_tcp_m * np.cos(tilt) - cfg.body_half_width_m * np.sin(abs(tilt))
            # The TCP rises where the tilted pads would come too low (the pads are 37 mm
            # long: a thin shaft stays between them).
            z_tilt = max(z_tcp, scene.table_height_m + cfg.tip_clearance_m + drop)
            if z_tilt - z_tcp > 0.25 * cfg.pad_length_m or site.c_z + _body_top(scene, site.s) > z_tilt + body:
                sq, tilt = squeeze(H, 0.0, 1.0, cfg.squeeze), 0.0
            else:
                z_tcp = z_tilt
    return sq, tilt, z_tcp


def _settled_tool(scene: GraspScene, s: float, x: Array, H: Array, sq: SqueezeResult | None, tilt: float) -> Array:
    """The tool's pose (4, 4) once the squeeze ``sq`` has turned it about the axis ``x`` (3,)
    through the centroid of the pads' section ``H`` (K, 2) at ``s`` [m]: the located pose
    when the squeeze predicts no turn."""
    frame = scene.frame
    T_world_tool_settled = np.asarray(scene.T_world_tool, float)
    if sq is not None and sq.turn_rad != 0.0 and not (sq.at_maximum and tilt == 0.0):
        c_sec = _polygon_centroid(H)
        p_axis = frame.T_world_adj[:3, 3] + s * x + frame.T_world_adj[:3, :3] @ np.array([0.0, c_sec[0], c_sec[1]])
        R_turn = R_from_axis_angle(x, sq.turn_rad)
        T_turn = make_T(R_turn, p_axis - R_turn @ p_axis)
        T_world_tool_settled = T_turn @ T_world_tool_settled
    return T_world_tool_settled

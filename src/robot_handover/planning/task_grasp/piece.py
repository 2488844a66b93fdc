"""The grasp of one piece of a section (:mod:`robot_handover.planning.task_grasp`): where the
section across the primary axis falls into separate pieces (a hacksaw's back bar and its
blade, 77 mm apart), the pads close on one piece, the TCP off the axis over it, the other
pieces outside the fingers.

The grasp across the axis (``across``) takes the whole section between the pads, so a
frame wider than the opening is refused everywhere although its back bar alone is a 20 x
15 mm bar the pads hold. This fallback is tried only where that grasp and the along-axis
one found nothing. Its checks, each on the surface samples in the pads' band:

- the piece: at most ``max_width_m`` wide and, with the margin, within the opening; its
  sides touched over at least ``min_contact_height_m`` of the pads' span; its width
  changing by at most ``max_width_change_m`` along the band;
- the fingers: nothing of the tool within the closing fingers' room on either side of the
  piece (``along_finger_depth_m`` beyond the margin, ``gripper_half_width_m`` along the
  axis), nothing in the open fingers' path within ``release_slide_m`` along the axis (the
  receiver's pull slides the tool through them), the gripper body above the tool;
- the handle: no handle sample within ``handle_clearance_m`` of the fingers' room (in the
  plane, not only along the axis), the fingers clear of the receiver's hand as
  ``across`` has it;
- the hold (:mod:`robot_handover.planning.grasp_hold`) and IK.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from robot_handover.geometry import make_T
from robot_handover.planning.grasp_hold import hold_need
from robot_handover.planning.task_grasp.frame import _tool_samples, handle_part_indices
from robot_handover.planning.task_grasp.grasp_check import GraspCheck, GraspScene, _grasps_at
from robot_handover.refusal import Refusal, RefusalCode

Array = NDArray[np.float64]
#: Step between the positions tried along the axis [m].
PIECE_STEP_M = 0.004


@dataclass(frozen=True)
class _Piece:
    """One piece of the section at ``s`` [m along the axis]: its extent across the axis
    (``y0``, ``y1``) [m], its lowest and highest point (``z0``, ``z1``) [m, adjusted frame]
    and the TCP's height ``z_tcp`` [m, world]."""

    s: float
    y0: float
    y1: float
    z0: float
    z1: float
    z_tcp: float

    @property
    def width(self) -> float:
        return self.y1 - self.y0

    @property
    def y_c(self) -> float:
        return 0.5 * (self.y0 + self.y1)


def _pieces(Q: Array, gap_m: float) -> list[tuple[float, float]]:
    """The pieces (y0, y1) [m] of the samples ``Q`` (N, 3) across y: runs of y split where
    two neighbours lie more than ``gap_m`` [m] apart."""
    ys = np.sort(Q[:, 1])
    cut = np.flatnonzero(np.diff(ys) > gap_m)
    starts, ends = np.r_[0, cut + 1], np.r_[cut, len(ys) - 1]
    return [(float(ys[a]), float(ys[b])) for a, b in zip(starts, ends)]


def _in_box(Q: Array, x0: float, x1: float, y0: float, y1: float, z_min: float = -np.inf) -> bool:
    """Whether a sample of ``Q`` (N, 3) lies in [x0, x1] x [y0, y1] above ``z_min`` [m]."""
    m = (Q[:, 0] >= x0) & (Q[:, 0] <= x1) & (Q[:, 1] >= y0) & (Q[:, 1] <= y1) & (Q[:, 2] > z_min)
    return bool(np.any(m))


def _fingers_refusal(scene: GraspScene, pc: _Piece, z_low: float) -> str | None:
    """The closing fingers' room beside the piece, the open fingers' path along the axis and
    the gripper body: why one meets the tool, or None. ``z_low`` is the fingers' lowest
    point [m, adjusted frame]."""
    cfg, Q, s = scene.cfg, scene.frame.points_adj, pc.s
    room = 0.5 * cfg.width_margin_m + cfg.along_finger_depth_m
    hx = cfg.gripper_half_width_m
    for a, b in ((pc.y0 - room, pc.y0 - 1e-4), (pc.y1 + 1e-4, pc.y1 + room)):
        if _in_box(Q, s - hx, s + hx, a, b, z_low):
            return f"the tool lies in the fingers' room beside the piece [{pc.y0 * 1000:+.0f}, {pc.y1 * 1000:+.0f}] mm"
    half_open = 0.5 * scene.max_opening_m
    lo, hi = s - cfg.pad_half_length_m, s + cfg.pad_half_length_m
    for a, b in ((lo - cfg.release_slide_m, lo - 1e-4), (hi + 1e-4, hi + cfg.release_slide_m)):
        for c, d in ((pc.y_c - half_open - cfg.along_finger_depth_m, pc.y0 - 0.5 * cfg.width_margin_m),
                     (pc.y1 + 0.5 * cfg.width_margin_m, pc.y_c + half_open + cfg.along_finger_depth_m)):
            if _in_box(Q, a, b, c, d, z_low):
                return "a part near the pads would catch the open fingers as the receiver pulls the tool"
    c_z = scene.frame.T_world_adj[2, 3]
    z_body = pc.z_tcp - c_z + cfg.body_above_tcp_m
    if _in_box(Q, s - cfg.body_half_depth_m, s + cfg.body_half_depth_m, pc.y_c - cfg.body_half_width_m,
               pc.y_c + cfg.body_half_width_m, z_body):
        return "the gripper body would hit the tool"
    return None


def _handle_refusal(scene: GraspScene, pc: _Piece) -> str | None:
    """The fingers' room within ``handle_clearance_m`` of a handle sample, or the fingers
    meeting the receiver's hand on the handle: why, or None."""
    cfg, frame, s = scene.cfg, scene.frame, pc.s
    if frame.handle_interval_m is None:
        return None
    _, idx, _ = _tool_samples(scene.tool, cfg.n_samples)
    H = frame.points_adj[np.isin(idx, handle_part_indices(scene.tool))]
    c = cfg.handle_clearance_m
    room = 0.5 * cfg.width_margin_m + cfg.along_finger_depth_m + c
    if _in_box(H, s - cfg.gripper_half_width_m - c, s + cfg.gripper_half_width_m + c, pc.y0 - room, pc.y1 + room):
        return f"the fingers at {s * 1000:+.0f} mm would touch the handle"
    front = cfg.receiver_front_m(frame.handle_interval_m, s - cfg.gripper_half_width_m)
    if s - cfg.gripper_half_width_m < front + cfg.receiver_gap_m:
        return f"the fingers at {s * 1000:+.0f} mm would meet the receiver's hand on the handle"
    return None


def _piece_site(scene: GraspScene, s: float, y0: float, y1: float, q: Array) -> _Piece:
    """The piece [y0, y1] [m] at ``s`` with its samples ``q`` (K, 3): its heights and the TCP's."""
    cfg = scene.cfg
    c_z = scene.frame.T_world_adj[2, 3]
    z0, z1 = float(q[:, 2].min()), float(q[:, 2].max())
    z_tcp = max(c_z + 0.5 * (z0 + z1), scene.table_height_m + cfg.tip_clearance_m + cfg.pad_depth_m(y1 - y0))
    return _Piece(s, y0, y1, z0, z1, z_tcp)


def _piece_refusal(scene: GraspScene, pc: _Piece, q: Array) -> str | None:
    """The piece's width, its sides' contact height and its wedge: why it cannot be held, or None."""
    cfg = scene.cfg
    if pc.width > cfg.max_width_m or pc.width + cfg.width_margin_m > scene.max_opening_m:
        return f"the piece is {pc.width * 1000:.0f} mm wide"
    c_z = scene.frame.T_world_adj[2, 3]
    z_pad = pc.z_tcp - cfg.pad_depth_m(pc.width) - c_z
    heights = []
    for side in (q[:, 1] <= pc.y0 + cfg.side_band_m, q[:, 1] >= pc.y1 - cfg.side_band_m):
        zs = q[side, 2]
        heights.append(min(float(zs.max()), z_pad + cfg.pad_length_m) - max(float(zs.min()), z_pad))
    if min(heights) < cfg.min_contact_height_m:
        return f"the pads would touch {max(0.0, min(heights)) * 1000:.1f} mm of the piece's sides"
    halves = [q[q[:, 0] < pc.s], q[q[:, 0] >= pc.s]]
    widths = [float(np.ptp(h[:, 1])) for h in halves if len(h) > 1]
    if widths and pc.width - min(widths) > cfg.max_width_change_m:
        return "the piece's width changes too much across the pads"
    return None


def _hold_refusal(scene: GraspScene, pc: _Piece, T_world_tcp: Array) -> str | None:
    """The squeeze that holds the tool at the piece beyond what the gripper gives: why, or None."""
    h = hold_need(scene.tool.mass_kg, scene.tool.com_tool_m, np.linalg.inv(scene.T_world_tool) @ T_world_tcp,
                  pc.width, scene.cfg.hold)
    if not h.holds:
        return f"holding it there takes {h.needed_n:.0f} N of squeeze, the gripper gives {h.most_n:.0f} N"
    return None


def _check_piece(scene: GraspScene, s: float, y0: float, y1: float, q: Array) -> GraspCheck:
    """The grasp of the piece [y0, y1] [m] across the axis at ``s`` [m], ``q`` (K, 3) its
    samples in the pads' band: its plans, or the refusal."""
    cfg, frame = scene.cfg, scene.frame
    pc = _piece_site(scene, s, y0, y1, q)
    z_low = pc.z_tcp - cfg.pad_depth_m(pc.width) - frame.T_world_adj[2, 3]
    x, y = frame.T_world_adj[:3, 0], frame.T_world_adj[:3, 1]
    p = frame.T_world_adj[:3, 3] + s * x + pc.y_c * y
    p = np.array([p[0], p[1], pc.z_tcp])
    T_world_tcp = make_T(np.column_stack([x, y, np.cross(x, y)]), p)
    why = (_piece_refusal(scene, pc, q) or _fingers_refusal(scene, pc, z_low) or _handle_refusal(scene, pc)
           or _hold_refusal(scene, pc, T_world_tcp))
    if why is not None:
        return GraspCheck(s, False, width_m=pc.width, check="piece", refusal=Refusal(
            RefusalCode.NO_GRASP, f"the piece [{y0 * 1000:+.0f}, {y1 * 1000:+.0f}] mm at {s * 1000:+.0f} mm: {why}"))
    info = {"closing": "across", "tilt_rad": 0.0, "roll_turn_rad": 0.0, "roll_at_maximum": False,
            "roll_predicted": True, "width_settled_m": pc.width, "piece_y_m": (y0, y1)}
    return _grasps_at(scene, scene.T_world_tool, p, x, np.eye(3), s, pc.width, info, "a piece")


def plan_piece_grasps(scene: GraspScene, s0_m: float, max_plans: int = 1) -> tuple[list[GraspCheck], str]:
    """Grasps of one piece of a section across the axis, nearest ``s0_m`` [m] first: up to
    ``max_plans`` passing checks, and the refusal of the nearest piece tried ("" when none
    was: no section falls into pieces)."""
    cfg, frame = scene.cfg, scene.frame
    Q = frame.points_adj
    gap = cfg.width_margin_m + 2.0 * cfg.along_finger_depth_m
    lo_x, hi_x = frame.x_range_m
    offsets = sorted(np.arange(lo_x, hi_x, PIECE_STEP_M) - s0_m, key=abs)
    passing: list[GraspCheck] = []
    first = ""
    for off in offsets:
        s = s0_m + float(off)
        band = Q[(Q[:, 0] >= s - cfg.pad_half_length_m) & (Q[:, 0] <= s + cfg.pad_half_length_m)]
        if len(band) < 2:
            continue
        pieces = _pieces(band, gap)
        if len(pieces) < 2:
            continue
        for y0, y1 in sorted(pieces, key=lambda p: abs(0.5 * (p[0] + p[1]))):
            q = band[(band[:, 1] >= y0) & (band[:, 1] <= y1)]
            chk = _check_piece(scene, s, y0, y1, q)
            if chk.ok:
                passing.append(chk)
                if len(passing) >= max_plans:
                    return passing, first
            elif not first:
                first = chk.reason
    return passing, first

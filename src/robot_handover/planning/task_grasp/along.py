"""The along-axis fallback: the gripper closing along the primary axis over a block of the
tool (a documented rule; 000 §II-D closes across the axis only) (:mod:`robot_handover.planning.task_grasp`)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from robot_handover.kinematics.ik import DampedLeastSquaresIK
from robot_handover.planning.plans import GraspPlan
from robot_handover.planning.task_grasp.config import TaskGraspConfig
from robot_handover.planning.task_grasp.frame import AdjustedFrame
from robot_handover.planning.task_grasp.grasp_check import GraspCheck, GraspScene, _grasps_at
from robot_handover.refusal import Refusal, RefusalCode
from robot_handover.tools.model import ToolModel

Array = NDArray[np.float64]


def _along_blocks(frame: AdjustedFrame, z_lo: float, cfg: TaskGraspConfig) -> list[tuple[float, float]]:
    """Blocks along the axis the pads can close on lengthwise: maximal runs of profile bins
    whose top reaches ``z_lo + along_min_contact_height_m`` (adjusted-frame heights [m]);
    each as the (lo, hi) extent [m] of its samples above ``z_lo`` (the pads touch only
    material above their lower edge)."""
    tall = np.isfinite(frame.top_m) & (frame.top_m >= z_lo + cfg.along_min_contact_height_m)
    half = 0.5 * (frame.bins_m[1] - frame.bins_m[0]) if len(frame.bins_m) > 1 else 0.5 * cfg.profile_bin_m
    Q = frame.points_adj
    above = Q[Q[:, 2] >= z_lo]
    out = []
    k = 0
    n = len(tall)
    while k < n:
        if not tall[k]:
            k += 1
            continue
        j = k
        while j + 1 < n and tall[j + 1]:
            j += 1
        x0, x1 = frame.bins_m[k] - 3 * half, frame.bins_m[j] + 3 * half
        q = above[(above[:, 0] >= x0) & (above[:, 0] <= x1)]
        if len(q):
            out.append((float(q[:, 0].min()), float(q[:, 0].max())))
        k = j + 1
    return out


def _check_along(scene: GraspScene, block: tuple[float, float]) -> GraspCheck:
    """The along-axis grasp over ``block`` (lo, hi) [m along the axis]: the opening (TCP y)
    along the primary axis, the pads on the block's two end faces, their lower edge
    ``tip_clearance_m`` above the table or ``along_pass_clearance_m`` above whatever lies
    under the fingers outside the block (a spoon's neck), whichever is higher.

    Checks: the block's length plus the margin against the opening (and the finger-tip
    model's ``max_width_m``); the contact height on both end faces; the contacts within
    the pads' band across the axis; the fingers off the handle and the receiver's hand;
    the open fingers and the gripper body clear of the tool on the approach; IK.
    """
    cfg, frame = scene.cfg, scene.frame
    a, b = block
    c_z = frame.T_world_adj[2, 3]
    z_t = scene.table_height_m - c_z
    s = 0.5 * (a + b)
    L = b - a
    refusal = _block_length_refusal(scene, a, b) or _along_handle_refusal(frame, a, b, cfg)
    if refusal is not None:
        return refusal
    z_lo = _pad_lower_edge(frame, a, b, z_t, cfg)
    contact = _end_face_contacts(frame.points_adj, a, b, z_lo, cfg)
    refusal = _end_face_refusal(a, b, z_lo, z_t, contact, cfg)
    if refusal is not None:
        return refusal
    z_tcp_adj = z_lo + cfg.pad_depth_m(L)
    refusal = _along_approach_refusal(scene, s, L, z_tcp_adj)
    if refusal is not None:
        return refusal
    x, y = frame.T_world_adj[:3, 0], frame.T_world_adj[:3, 1]
    p = frame.T_world_adj[:3, 3] + s * x
    p = np.array([p[0], p[1], c_z + z_tcp_adj])
    info = {"tilt_rad": 0.0, "roll_turn_rad": 0.0, "roll_at_maximum": False, "roll_predicted": True,
            "width_settled_m": L, "closing": "along", "block_m": (a, b), "pad_lower_edge_above_table_m": z_lo - z_t,
            "contact_height_m": contact[0]}
    return _grasps_at(scene, scene.T_world_tool, p, y, np.eye(3), s, L, info, "an along-axis")


def _block_length_refusal(scene: GraspScene, a: float, b: float) -> GraspCheck | None:
    """The block [``a``, ``b``] [m] too long for the opening (with ``width_margin_m``) or the
    finger-tip model's ``max_width_m``: the refusal, or None."""
    cfg, max_opening_m = scene.cfg, scene.max_opening_m
    s, L = 0.5 * (a + b), b - a
    if L + cfg.width_margin_m > max_opening_m:
        return GraspCheck(s, False, f"the block [{a * 1000:+.0f}, {b * 1000:+.0f}] mm is {L * 1000:.0f} mm long; the "
                                    f"gripper opens {max_opening_m * 1000:.0f} mm (margin {cfg.width_margin_m * 1000:.0f} mm)", L)
    if L > cfg.max_width_m:
        return GraspCheck(s, False, f"the block [{a * 1000:+.0f}, {b * 1000:+.0f}] mm is {L * 1000:.0f} mm long, more than "
                                    f"the {cfg.max_width_m * 1000:.0f} mm the finger-tip model allows", L)
    return None


def _along_handle_refusal(frame: AdjustedFrame, a: float, b: float, cfg: TaskGraspConfig) -> GraspCheck | None:
    """The fingers closing on [``a``, ``b``] [m] too near the handle, or the finger linkage
    behind them meeting the receiver's hand on it: the refusal, or None."""
    if frame.handle_interval_m is None:
        return None
    s, L, f = 0.5 * (a + b), b - a, cfg.along_finger_depth_m
    h0, h1 = frame.handle_interval_m
    if b + f > h0 - cfg.handle_clearance_m and a - f < h1 + cfg.handle_clearance_m:
        return GraspCheck(s, False, f"the fingers on [{(a - f) * 1000:+.0f}, {(b + f) * 1000:+.0f}] mm would touch "
                                    f"the handle [{h0 * 1000:+.0f}, {h1 * 1000:+.0f}] mm", L)
    fl = cfg.along_linkage_depth_m
    front = cfg.receiver_front_m(frame.handle_interval_m, a - fl)
    if a - fl < front + cfg.receiver_gap_m:
        return GraspCheck(s, False, f"the finger linkage behind {a * 1000:+.0f} mm (to {(a - fl) * 1000:+.0f} mm) would "
                                    f"meet the receiver's hand on the handle (its edge at {front * 1000:+.0f} mm, gap "
                                    f"{cfg.receiver_gap_m * 1000:.0f} mm)", L)
    return None


def _pad_lower_edge(frame: AdjustedFrame, a: float, b: float, z_t: float, cfg: TaskGraspConfig) -> float:
    """The pads' lower edge [m, adjusted-frame height]: above the table (at ``z_t``), and
    above the material under the closed fingers outside the block [``a``, ``b``] (they pass
    over it)."""
    Q = frame.points_adj
    f = cfg.along_finger_depth_m
    across = np.abs(Q[:, 1]) <= cfg.gripper_half_width_m
    outside = across & (((Q[:, 0] >= a - f) & (Q[:, 0] < a - 1e-4)) | ((Q[:, 0] > b + 1e-4) & (Q[:, 0] <= b + f)))
    under = float(Q[outside, 2].max()) if np.any(outside) else -np.inf
    return max(z_t + cfg.tip_clearance_m, under + cfg.along_pass_clearance_m)


def _end_face_contacts(Q: Array, a: float, b: float, z_lo: float, cfg: TaskGraspConfig) -> tuple[float, float]:
    """Over the block's two end faces (samples ``Q`` (N, 3) [m, adjusted frame] within
    ``side_band_m`` inside ``a`` and ``b``, between the pads' lower edge ``z_lo`` and its
    ``pad_length_m`` above): the smaller contact height [m] and the larger offset of the
    contacts from the axis [m]."""
    z_hi = z_lo + cfg.pad_length_m
    contact = []
    for end, sgn in ((a, 1.0), (b, -1.0)):
        band = (sgn * (Q[:, 0] - end) <= cfg.side_band_m) & (sgn * (Q[:, 0] - end) >= -1e-4) & (Q[:, 2] >= z_lo) \
               & (Q[:, 2] <= z_hi)
        q = Q[band]
        if len(q) == 0:
            contact.append((0.0, 0.0))
            continue
        contact.append((float(q[:, 2].max() - q[:, 2].min()), float(np.abs(q[:, 1]).min())))
    return min(h for h, _ in contact), max(y for _, y in contact)


def _end_face_refusal(a: float, b: float, z_lo: float, z_t: float, contact: tuple[float, float],
                      cfg: TaskGraspConfig) -> GraspCheck | None:
    """The pads (lower edge ``z_lo``, the table at ``z_t`` [m, adjusted-frame heights])
    touching less than ``along_min_contact_height_m`` of an end face of the block [``a``,
    ``b``] [m], or the contacts off the pads' band across the axis (``contact``: the
    smaller contact height and the larger offset [m], :func:`_end_face_contacts`): the
    refusal, or None."""
    s, L = 0.5 * (a + b), b - a
    h_min, y_off = contact
    if h_min < cfg.along_min_contact_height_m:
        return GraspCheck(s, False, width_m=L, refusal=Refusal(
            RefusalCode.TOO_FLAT, f"closing along the axis over [{a * 1000:+.0f}, {b * 1000:+.0f}] mm the pads (lower "
                                  f"edge {(z_lo - z_t) * 1000:.1f} mm above the table) would touch {h_min * 1000:.1f} mm "
                                  f"of its end faces (at least {cfg.along_min_contact_height_m * 1000:.0f} mm)",
            {"contact_height_m": h_min}))
    if y_off > cfg.along_pad_half_width_m:
        return GraspCheck(s, False, f"the block's end faces lie {y_off * 1000:.0f} mm off the axis, beyond the pads' "
                                    f"+-{cfg.along_pad_half_width_m * 1000:.0f} mm", L)
    return None


def _along_approach_refusal(scene: GraspScene, s: float, L: float, z_tcp_adj: float) -> GraspCheck | None:
    """Approach: the open fingers (at +-max_opening/2 along the axis, their tips higher than
    when closed; the table's narrowest entry bounds the rise) come down outside the block,
    and the gripper body stays above the tool, with the TCP at ``z_tcp_adj`` [m,
    adjusted-frame height]. The refusal, or None."""
    cfg, max_opening_m, Q = scene.cfg, scene.max_opening_m, scene.frame.points_adj
    f = cfg.along_finger_depth_m
    across = np.abs(Q[:, 1]) <= cfg.gripper_half_width_m
    z_open = z_tcp_adj - cfg.pad_depth_m(max_opening_m)
    o = 0.5 * max_opening_m
    fingers_open = across & (np.abs(Q[:, 0] - s) >= o) & (np.abs(Q[:, 0] - s) <= o + f)
    if np.any(fingers_open) and float(Q[fingers_open, 2].max()) > z_open - cfg.along_pass_clearance_m:
        return GraspCheck(s, False, f"the open fingers at +-{o * 1000:.0f} mm around {s * 1000:+.0f} mm would come down "
                                    f"on the tool", L)
    body = (np.abs(Q[:, 0] - s) <= cfg.body_half_width_m) & (np.abs(Q[:, 1]) <= cfg.body_half_depth_m)
    if np.any(body) and float(Q[body, 2].max()) > z_tcp_adj + cfg.body_above_tcp_m:
        return GraspCheck(s, False, f"the tool rises above the gripper body's underside around {s * 1000:+.0f} mm", L)
    return None


def plan_along_axis_grasps(tool: ToolModel, frame: AdjustedFrame, s0: float, table_height_m: float,
                           ik: DampedLeastSquaresIK, max_opening_m: float, T_world_tool: Array,
                           config: TaskGraspConfig = TaskGraspConfig(), q_seed: Array | None = None
                           ) -> tuple[list[GraspPlan], str]:
    """The along-axis fallback (documented rule; 000 §II-D closes across the axis only).

    When no grasp across the primary axis holds (a flat tool: the spoon's bowl across its
    width touches each flat pad at one vertical strip and pitches out on lift), the
    gripper closes along the axis over a block of the tool shorter than the opening: the
    pads on the block's two end faces, the fingers passing over lower material beyond
    them (a spoon's neck). Squeezed along its length the block cannot pitch without
    pushing the pads apart (the diameter function ``L cos t + h sin t`` of its side
    section has its minimum at t = 0), and the pads' friction at the ends holds the
    moment of the part outside. Blocks are tried nearest ``s0`` first (their centre's
    distance); a block under or beside the handle is never taken.

    Returns (plans best first, both TCP x signs each, ``info["closing"] = "along"``;
    reason when empty).
    """
    scene = GraspScene(tool, frame, T_world_tool, table_height_m, ik, max_opening_m, config, q_seed)
    plans, refusal = _along_grasps(scene, s0)
    return plans, str(refusal) if refusal is not None else ""


def _along_grasps(scene: GraspScene, s0: float) -> tuple[list[GraspPlan], Refusal | None]:
    """:func:`plan_along_axis_grasps` in ``scene``, the blocks nearest ``s0`` [m] first: the
    plans, or the refusal (every block's reason; ``ik_failed`` when a block found no IK
    solution, else ``too_flat`` when one touched too little of its end faces or there is
    no block, else ``no_grasp``)."""
    frame, config = scene.frame, scene.cfg
    c_z = frame.T_world_adj[2, 3]
    z_lo = scene.table_height_m - c_z + config.tip_clearance_m
    blocks = _along_blocks(frame, z_lo, config)
    if not blocks:
        return [], Refusal(RefusalCode.TOO_FLAT, f"no block of {scene.tool.name!r} reaches "
                                                 f"{config.along_min_contact_height_m * 1000:.0f} mm above the pads' "
                                                 f"lower edge for an along-axis grasp")
    blocks.sort(key=lambda ab: abs(0.5 * (ab[0] + ab[1]) - s0))
    refused = []
    for blk in blocks:
        chk = _check_along(scene, blk)
        if chk.ok:
            return [GraspPlan(True, "", "", g.T_world_tcp_grasp, g.T_world_tcp_pregrasp, g.T_tool_tcp, g.width_m, g.part,
                              g.q_grasp, dict(g.info, s_contact_m=s0, fallback_shift_m=g.info["s_m"] - s0))
                    for g in chk.plans], None
        refused.append(chk)
    codes = {c.refusal.code for c in refused if c.refusal is not None}
    code = next((c for c in (RefusalCode.IK_FAILED, RefusalCode.TOO_FLAT) if c in codes), RefusalCode.NO_GRASP)
    return [], Refusal(code, "; ".join(c.reason for c in refused))

"""Grasps beyond the across-the-axis top-down rule: any closing direction in the table
plane, on any single piece of the tool the pads can reach (layer 5).

:mod:`robot_handover.planning.grasp_topdown` closes the pads across the primary axis on
the whole cross-section; it refuses a wide head (the section is wider than the opening
everywhere), a frame whose section is two pieces (the pads meet the outer piece and slip
on the inner), and a tool whose handle label covers its whole body. This search keeps
the top-down approach (the gripper comes down along world -z) but:

1. **closing directions** ``angles_deg`` from the tool's lateral axis (0 deg: across the
   primary axis as before; 90 deg: along it, pinching a wide head by its edge or a
   frame by one bar);
2. **one piece between the pads**: along each closing line (a band as wide as the pads)
   the tool's surface samples above the finger tips fall into pieces separated by free
   gaps; a piece is graspable when it fits the opening with margin and no other piece
   lies in the open fingers' path (``finger_depth_m`` beyond the open pad), so the pads
   close on it alone;
3. **contact**: the pads must touch at least ``min_contact_height_m`` of the piece's
   sides above the table (a flat tool lying flat gives no such grasp: it is refused
   with its thickness), and the piece may not rise more than ``max_above_tcp_m`` above
   the TCP (the finger linkage and the palm);
4. **handle-free**: no point of a handle part within ``handle_clearance_m`` of the
   fingers' footprint (the receiver's hand goes there);
5. the candidates nearest the centre of mass in the table plane come first (the least
   torque in the pads while lifted), those across the axis before the others; the first
   with an inverse-kinematics solution for the grasp and the pre-grasp wins.

:func:`split_handle_for_grasp` gives a tool whose handle label covers the whole body
(an Allen key, a file labelled handle from end to end) a graspable shaft: the person
needs only ``human_hold_m`` of the handle's end, so the rest is relabelled "shaft".
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from robot_handover.geometry import make_T
from robot_handover.kinematics.ik import DampedLeastSquaresIK
from robot_handover.planning.plans import GraspPlan
from robot_handover.refusal import Refusal, RefusalCode
from robot_handover.tools.model import HANDLE, ToolModel, ToolPart

Array = np.ndarray


@dataclass(frozen=True)
class FootprintGraspConfig:
    """Attributes:
    angles_deg: closing directions tried, from the tool's lateral axis in the table plane [deg].
    line_step_m: spacing of the closing lines [m].
    n_samples: surface samples of the tool.
    pad_half_width_m: half the pads' extent across the closing direction [m] (2F-85: 11 mm).
    finger_depth_m: the fingers' extent behind the pad face along the closing direction [m].
    gap_m: a gap in the material along a closing line at least this wide separates two
        pieces [m] (about twice the samples' spacing).
    width_margin_m: required free opening beyond the piece's width [m].
    min_width_m: narrowest piece the pads hold [m] (as in the top-down rule).
    min_contact_height_m: least height of the piece's sides between the pads [m].
    pad_length_m / tip_clearance_m / tcp_above_tip_m / pregrasp_height_m: as in
        :class:`~robot_handover.planning.grasp_topdown.TopDownGraspConfig` [m].
    max_above_tcp_m: highest the piece may rise above the TCP [m] (the pads reach 28 mm
        above it; the finger linkage opens above them).
    handle_clearance_m: least distance from the fingers' footprint to the handle [m].
    max_ik_tries: candidates handed to the inverse kinematics.
    square_radius_m / square_tolerance_m: a candidate is oblique when another closing
        direction within ``square_radius_m`` [m] of it finds its piece more than
        ``square_tolerance_m`` [m] narrower (see ``_square_and_held``).
    core_half_width_m / edge_tolerance_m: the pads meet the piece on a side curving away
        from them when the piece is more than ``edge_tolerance_m`` [m] wider across the
        pads' whole width than along their middle ``core_half_width_m`` [m] to either side:
        the squeeze then pushes it out sideways (a round bowl gripped near its rim).
    """

    angles_deg: tuple[float, ...] = (0.0, 30.0, -30.0, 60.0, -60.0, 90.0)
    line_step_m: float = 0.005
    n_samples: int = 20000
    pad_half_width_m: float = 0.011
    finger_depth_m: float = 0.012
    gap_m: float = 0.004
    width_margin_m: float = 0.012
    min_width_m: float = 0.003
    min_contact_height_m: float = 0.004
    pad_length_m: float = 0.037
    tip_clearance_m: float = 0.003
    tcp_above_tip_m: float = 0.013
    pregrasp_height_m: float = 0.10
    max_above_tcp_m: float = 0.045
    handle_clearance_m: float = 0.02
    max_ik_tries: int = 24
    square_radius_m: float = 0.006
    square_tolerance_m: float = 0.002
    core_half_width_m: float = 0.003
    edge_tolerance_m: float = 0.004


#: How much of a handle a person's hand needs from its end [m]: the palm's breadth
#: (~85 mm, 95th percentile male hand breadth 90 mm) plus 15 mm to spare.
HUMAN_HOLD_M = 0.10


def split_handle_for_grasp(view: ToolModel, human_hold_m: float = HUMAN_HOLD_M) -> ToolModel | None:
    """A tool (in its adjusted view: x from the handle toward the rest) whose parts are all
    handles, with the handle cut ``human_hold_m`` from its end: the person's end keeps the
    role handle, the rest becomes a part "shaft" (role other). None when the tool has a
    part that is not a handle (nothing to do) or is too short to share."""
    if any(p.role != HANDLE for p in view.parts):
        return None
    mesh = view.mesh()
    x = np.asarray(mesh.triangles_center)[:, 0]
    lo, hi = float(np.asarray(mesh.vertices)[:, 0].min()), float(np.asarray(mesh.vertices)[:, 0].max())
    cut = lo + human_hold_m
    if hi - cut < 0.03:
        return None
    hold, rest = np.flatnonzero(x <= cut), np.flatnonzero(x > cut)
    parts = (ToolPart("handle", mesh.submesh([hold], append=True), False, HANDLE),
             ToolPart("shaft", mesh.submesh([rest], append=True), False, "other"))
    return replace(view, parts=parts, info={**view.info, "handle_split_at_m": cut})


def _samples(tool: ToolModel, n: int) -> tuple[Array, Array]:
    from robot_handover.planning.task_grasp import _tool_samples

    P, idx, _ = _tool_samples(tool, n)
    return P, idx


def _pieces(a: Array, gap: float) -> list[tuple[int, int]]:
    """Index ranges [i, j) of sorted ``a`` split where consecutive values differ by > gap."""
    if len(a) == 0:
        return []
    cut = np.flatnonzero(np.diff(a) > gap) + 1
    starts = np.concatenate([[0], cut])
    ends = np.concatenate([cut, [len(a)]])
    return list(zip(starts.tolist(), ends.tolist()))


def _line_candidates(Pw: Array, is_handle: Array, part_idx: Array, u: Array, v: Array, table_h: float,
                     max_open: float, cfg: FootprintGraspConfig, tally: dict) -> list[dict]:
    """Graspable pieces along the closing lines of direction ``u`` (see the module docstring)."""
    a_all, b_all, z_all = Pw @ u, Pw @ v, Pw[:, 2]
    tip_lo = table_h + cfg.tip_clearance_m
    reach = 0.5 * max_open + cfg.finger_depth_m
    out = []
    b_lines = np.arange(b_all.min(), b_all.max() + 1e-9, cfg.line_step_m)
    for b0 in b_lines:
        band = (np.abs(b_all - b0) <= cfg.pad_half_width_m) & (z_all >= tip_lo)
        if band.sum() < 6:
            continue
        ids = np.flatnonzero(band)
        order = ids[np.argsort(a_all[ids])]
        a_sorted = a_all[order]
        pieces = _pieces(a_sorted, cfg.gap_m)
        for k, (i, j) in enumerate(pieces):
            tally["pieces"] += 1
            sel = order[i:j]
            a0, a1 = float(a_sorted[i]), float(a_sorted[j - 1])
            w = a1 - a0
            if w + cfg.width_margin_m > max_open:
                tally["too_wide"] += 1
                tally["narrowest_mm"] = min(tally["narrowest_mm"], 1000 * w)
                continue
            if w < cfg.min_width_m:
                tally["too_thin"] += 1
                continue
            if w - _core_width(a_all, b_all, sel, b0, cfg) > cfg.edge_tolerance_m:
                tally["edge"] += 1
                continue
            m = 0.5 * (a0 + a1)
            prev_end = a_sorted[pieces[k - 1][1] - 1] if k > 0 else -np.inf
            next_start = a_sorted[pieces[k + 1][0]] if k + 1 < len(pieces) else np.inf
            if prev_end > m - reach or next_start < m + reach:
                tally["crowded"] += 1
                continue
            z_top, z_bot = float(z_all[sel].max()), float(z_all[sel].min())
            z_tcp = max(0.5 * (z_top + z_bot), tip_lo + cfg.tcp_above_tip_m)
            tip = z_tcp - cfg.tcp_above_tip_m
            contact = min(z_top, tip + cfg.pad_length_m) - max(z_bot, tip)
            if contact < cfg.min_contact_height_m:
                tally["too_flat"] += 1
                tally["thickest_mm"] = max(tally["thickest_mm"], 1000 * (z_top - table_h))
                continue
            if z_top - z_tcp > cfg.max_above_tcp_m:
                tally["too_tall"] += 1
                continue
            if is_handle.any():
                near = (np.abs(a_all[is_handle] - m) <= reach + cfg.handle_clearance_m) & \
                       (np.abs(b_all[is_handle] - b0) <= cfg.pad_half_width_m + cfg.handle_clearance_m)
                if near.any():
                    tally["near_handle"] += 1
                    continue
            parts, counts = np.unique(part_idx[sel], return_counts=True)
            p = m * u + b0 * v
            out.append({"p": np.array([p[0], p[1], z_tcp]), "u": u, "width": w, "contact": contact,
                        "part": int(parts[np.argmax(counts)])})
    return out


def plan_footprint_grasp(tool: ToolModel, T_world_tool: Array, table_height_m: float, ik: DampedLeastSquaresIK,
                         max_opening_m: float, config: FootprintGraspConfig = FootprintGraspConfig()) -> GraspPlan:
    """The best grasp of ``tool`` (its adjusted view: x the primary axis) lying at
    ``T_world_tool`` (4, 4), or an infeasible plan whose reason counts why the pieces
    were refused."""
    cfg = config
    P, idx = _samples(tool, cfg.n_samples)
    R, t = T_world_tool[:3, :3], T_world_tool[:3, 3]
    Pw = P @ R.T + t
    is_handle = np.isin(idx, [i for i, p in enumerate(tool.parts) if p.role == HANDLE])
    lateral = R[:, 1].copy()
    lateral[2] = 0.0
    lateral /= np.linalg.norm(lateral)
    com_w = R @ np.asarray(tool.com_tool_m, float) + t
    tally = {"pieces": 0, "too_wide": 0, "crowded": 0, "too_flat": 0, "too_tall": 0, "near_handle": 0, "too_thin": 0,
             "edge": 0, "oblique": 0, "would_turn": 0, "narrowest_mm": np.inf, "thickest_mm": 0.0}
    cands = []
    for ang in cfg.angles_deg:
        u = _closing(lateral, ang)
        v = np.cross([0.0, 0.0, 1.0], u)
        for cand in _line_candidates(Pw, is_handle, idx, u, v, table_height_m, max_opening_m, cfg, tally):
            cand["angle"] = ang
            cand["score"] = float(np.linalg.norm(cand["p"][:2] - com_w[:2])) + 0.01 * abs(ang) / 30.0
            cands.append(cand)
    for cand in _square_and_held(cands, Pw, lateral, tool, T_world_tool, table_height_m, max_opening_m, cfg, tally):
        for sign in (1.0, -1.0):
            y = sign * cand["u"]
            z = np.array([0.0, 0.0, -1.0])
            Rt = np.column_stack([np.cross(y, z), y, z])
            T_grasp = make_T(Rt, cand["p"])
            T_pre = make_T(Rt, cand["p"] + [0.0, 0.0, cfg.pregrasp_height_m])
            pre = ik.solve(T_pre)
            if not pre.ok:
                continue
            sol = ik.solve(T_grasp, [pre.q])
            if not sol.ok:
                continue
            return GraspPlan(True, "", "", T_world_tcp_grasp=T_grasp, T_world_tcp_pregrasp=T_pre,
                             T_tool_tcp=np.linalg.inv(T_world_tool) @ T_grasp, width_m=float(cand["width"]),
                             part=tool.parts[cand["part"]].name, q_grasp=sol.q,
                             info={"q_pregrasp": pre.q, "grasp_rule": "footprint", "closing_angle_deg": cand["angle"],
                                   "contact_height_m": float(cand["contact"]), "sign": sign})
    if cands:
        return GraspPlan(False, failure="ik_failed", refusal=Refusal(
            RefusalCode.IK_FAILED, f"no inverse-kinematics solution for any of {len(cands)} grasps of {tool.name!r}",
            {"candidates": len(cands)}))
    # Too flat where the flat pieces are at least as many as the too wide ones.
    flat = tally["too_flat"] > 0 and tally["too_flat"] >= tally["too_wide"]
    return GraspPlan(False, failure="grasp_infeasible", refusal=Refusal(
        RefusalCode.TOO_FLAT if flat else RefusalCode.NO_GRASP, _refusal(tool.name, tally, cfg, max_opening_m),
        {k: float(v) for k, v in tally.items()}))


def _square_and_held(cands: list[dict], Pw: Array, lateral: Array, tool: ToolModel, T_world_tool: Array,
                     table_h: float, max_opening_m: float, cfg: FootprintGraspConfig, tally: dict) -> list[dict]:
    """The candidates, best score first, whose pads close squarely on their piece and hold
    it; at most ``max_ik_tries``, 10 mm apart at one closing direction (neighbours on adjacent
    lines share their IK fate), checked in that order.

    Square: at the candidate's point, no closing direction of ``angles_deg`` finds the piece
    more than ``square_tolerance_m`` narrower (:func:`_piece_width`); closed obliquely
    across a bar, the pads turn it until they lie flat on its sides (Goldberg's squeeze)
    and close past the width planned (the Workshop allen key's short arm, crossed 59° off
    square: planned 18 mm, closed to 10 mm, refused as missed). Held: the squeeze the
    tool's weight and lever need at the grasp (:func:`planning.grasp_hold.hold_need`)
    within what the gripper gives at the width (``would_turn`` otherwise). ``Pw`` (N, 3)
    [m]: the tool's surface samples in the world; ``lateral`` (3,): the tool's lateral axis
    in the table plane, from which the closing directions are measured."""
    from robot_handover.planning.grasp_hold import hold_need

    out: list[dict] = []
    tip_lo = table_h + cfg.tip_clearance_m
    for c in sorted(cands, key=lambda c: c["score"]):
        if not all(np.linalg.norm(c["p"] - o["p"]) > 0.01 or c["angle"] != o["angle"] for o in out):
            continue
        near = Pw[(np.linalg.norm(Pw[:, :2] - c["p"][:2], axis=1) <= 0.5 * max_opening_m + cfg.pad_half_width_m)
                  & (Pw[:, 2] >= tip_lo)]
        w_min = min(_piece_width(near, c["p"], _closing(lateral, a), cfg) for a in cfg.angles_deg)
        if c["width"] > w_min + cfg.square_tolerance_m:
            tally["oblique"] += 1
            continue
        Rt = np.column_stack([np.cross(c["u"], [0.0, 0.0, -1.0]), c["u"], [0.0, 0.0, -1.0]])
        T_tool_tcp = np.linalg.inv(T_world_tool) @ make_T(Rt, c["p"])
        need = hold_need(tool.mass_kg, tool.com_tool_m, T_tool_tcp, min(c["width"], max_opening_m))
        if need.needed_n > need.most_n:
            tally["would_turn"] += 1
            continue
        out.append(c)
        if len(out) >= cfg.max_ik_tries:
            break
    return out


def _core_width(a_all: Array, b_all: Array, sel: Array, b0: float, cfg: FootprintGraspConfig) -> float:
    """Width [m] of the piece ``sel`` (indices into the samples' coordinates ``a_all`` along
    the closing direction and ``b_all`` across it) along the pads' middle: within
    ``core_half_width_m`` of the closing line ``b0`` [m]; 0 when it has no samples there."""
    core = sel[np.abs(b_all[sel] - b0) <= cfg.core_half_width_m]
    return float(np.ptp(a_all[core])) if len(core) >= 2 else 0.0


def _closing(lateral: Array, angle_deg: float) -> Array:
    """The closing direction (3,) ``angle_deg`` from the tool's lateral axis ``lateral`` (3,)
    in the table plane."""
    c, s = np.cos(np.radians(angle_deg)), np.sin(np.radians(angle_deg))
    return c * lateral + s * np.cross([0.0, 0.0, 1.0], lateral)


def _piece_width(P: Array, p: Array, u: Array, cfg: FootprintGraspConfig) -> float:
    """Width [m] along ``u`` (3,) of the piece of the points ``P`` (N, 3) in the pads' band
    through ``p`` (3,) that holds ``p`` (pieces split at gaps of ``gap_m``); inf when the
    band has no piece there."""
    v = np.cross([0.0, 0.0, 1.0], u)
    band = np.abs((P - p) @ v) <= cfg.pad_half_width_m
    a = np.sort((P[band] - p) @ u)
    for i, j in _pieces(a, cfg.gap_m):
        if a[i] - cfg.gap_m <= 0.0 <= a[j - 1] + cfg.gap_m:
            return float(a[j - 1] - a[i])
    return float("inf")


def _refusal(name: str, tally: dict, cfg: FootprintGraspConfig, max_open: float) -> str:
    """Why no piece of the tool could be grasped as it lies, with the counts."""
    why = []
    if tally["too_wide"]:
        why.append(f"{tally['too_wide']} wider than the {max_open * 1000:.0f} mm opening less "
                   f"{cfg.width_margin_m * 1000:.0f} mm margin (narrowest {tally['narrowest_mm']:.0f} mm)")
    if tally["too_flat"]:
        why.append(f"{tally['too_flat']} too flat (the pads, their tips {cfg.tip_clearance_m * 1000:.0f} mm above the "
                   f"table, would touch less than {cfg.min_contact_height_m * 1000:.0f} mm of the sides; the thickest "
                   f"rises {tally['thickest_mm']:.1f} mm)")
    if tally["too_thin"]:
        why.append(f"{tally['too_thin']} thinner than {cfg.min_width_m * 1000:.0f} mm between the pads")
    if tally["crowded"]:
        why.append(f"{tally['crowded']} with other material in the open fingers' path")
    if tally["too_tall"]:
        why.append(f"{tally['too_tall']} rising into the finger linkage")
    if tally["near_handle"]:
        why.append(f"{tally['near_handle']} within {cfg.handle_clearance_m * 1000:.0f} mm of the handle")
    if tally["edge"]:
        why.append(f"{tally['edge']} met on a side curving away from the pads (more than "
                   f"{cfg.edge_tolerance_m * 1000:.0f} mm wider across the pads than along their middle: the squeeze "
                   "would push it out)")
    if tally["oblique"]:
        why.append(f"{tally['oblique']} crossed obliquely (another direction at the same place is more than "
                   f"{cfg.square_tolerance_m * 1000:.0f} mm narrower: the pads would turn the piece)")
    if tally["would_turn"]:
        why.append(f"{tally['would_turn']} where the tool would turn out of the pads (its weight's lever needs "
                   "more squeeze than the gripper gives)")
    detail = "; ".join(why) if why else "no surface above the finger tips"
    return (f"tool {name!r} cannot be grasped from above as it lies: of {tally['pieces']} pieces under the pads "
            f"(closing at {', '.join(f'{a:g}' for a in cfg.angles_deg)} deg) {detail}. Nothing slides it to the "
            f"table edge or tilts it: a person must hand it over, or turn it onto a thicker side")

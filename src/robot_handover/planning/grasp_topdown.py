"""A top-down grasp away from the handle (the first, simple grasp rule).

Rule: along the tool's primary axis (its tool-frame x), the grasp centre lies on
the first non-handle part beyond the handle, ``offset_from_handle_m`` past the
handle's end (clear of the receiver's hand), where the part's width across the
axis fits the gripper. The gripper approaches along world -z, its closing
direction (TCP y) across the primary axis, at a height where the finger tips
clear the table. Task-oriented grasps (contact-area based) replace this rule in
the task planner.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from robot_handover.kinematics.ik import DampedLeastSquaresIK
from robot_handover.geometry import make_T
from robot_handover.planning.plans import GraspPlan
from robot_handover.refusal import Refusal, RefusalCode
from robot_handover.tools.model import ToolModel

Array = np.ndarray


@dataclass(frozen=True)
class TopDownGraspConfig:
    """Attributes:
    offset_from_handle_m: preferred distance from the handle's end to the grasp centre [m]
        (room for the receiver's hand); candidates nearest to it are tried first.
    min_offset_from_handle_m: the closest a grasp may come to the handle's end [m].
    pad_length_m: length of the 2F-85 pads along the approach [m].
    min_contact_height_m: least height of the part's side between the pads [m].
    pregrasp_height_m: height of the pre-grasp above the grasp [m].
    tip_clearance_m: finger tip clearance above the table [m].
    tcp_above_tip_m: how far the finger tips reach beyond the TCP once closed on the
        part [m] (2F-85 model: the pads reach 9.5 mm past the TCP for parts under 16 mm
        wide and the finger links ~3 mm more).
    width_margin_m: required free opening beyond the part's width [m].
    min_width_m: narrowest part the pads hold [m] (a ruler on its 1 mm edge slips out of
        the closing pads in the cell).
    pad_half_depth_m: the sections this far either side of the grasp centre along the
        axis [m] (within the pads' 22 mm) must be single pieces whose widths differ from
        the centre's by at most ``pad_width_tolerance_m`` [m].
    """

    offset_from_handle_m: float = 0.045
    min_offset_from_handle_m: float = 0.02
    pad_length_m: float = 0.037
    min_contact_height_m: float = 0.004
    pregrasp_height_m: float = 0.10
    tip_clearance_m: float = 0.003
    tcp_above_tip_m: float = 0.013
    width_margin_m: float = 0.012
    min_width_m: float = 0.003
    pad_half_depth_m: float = 0.008
    pad_width_tolerance_m: float = 0.01


#: Two loops of a section whose extents across the axis are this far apart [m] are two
#: pieces: the pads would meet the outer one and slip off the inner (a C-clamp's frame).
PIECE_GAP_M = 0.004


def _pieces_across(loops: list[Array]) -> int:
    """Number of separate pieces across y of a section given as closed loops (K_i, 3)."""
    iv = sorted((float(L[:, 1].min()), float(L[:, 1].max())) for L in loops if len(L))
    n, end = 0, -np.inf
    for lo, hi in iv:
        if lo > end + PIECE_GAP_M:
            n += 1
        end = max(end, hi)
    return n


def _section(tool: ToolModel, x: float) -> tuple[float, Array | None, str, int]:
    """Width across the tool's y [m], the section's points (K, 3) in the tool frame, the
    part name, and the number of separate pieces across y, of the non-handle parts cut
    by the plane at tool-frame ``x``."""
    pts, name, loops = [], "", []
    for part in tool.parts:
        if part.role == "handle":
            continue
        sl = part.mesh.section(plane_origin=[x, 0, 0], plane_normal=[1, 0, 0])
        if sl is None:
            continue
        pts.append(np.asarray(sl.vertices))
        loops.extend(np.asarray(d) for d in sl.discrete)
        name = part.name
    if not pts:
        return np.inf, None, "", 0
    P = np.concatenate(pts)
    return float(np.ptp(P[:, 1])), P, name, _pieces_across(loops)


def _uniform_under_pads(tool: ToolModel, x: float, width: float, config: TopDownGraspConfig) -> bool:
    """True when the sections ``pad_half_depth_m`` either side of ``x`` are single pieces
    about as wide as at ``x`` (within ``pad_width_tolerance_m``): the pads then press on
    faces, not on the end of a rod that runs along the closing direction (a C-clamp's
    T-bar) or on an edge that turns under them."""
    for dx in (-config.pad_half_depth_m, config.pad_half_depth_m):
        w, P, _, pieces = _section(tool, x + dx)
        if P is None or pieces > 1 or abs(w - width) > config.pad_width_tolerance_m:
            return False
    return True


@dataclass(frozen=True)
class _SectionScan:
    """The sections beyond the handle that :func:`plan_topdown_grasp` looked at.

    Attributes:
        tried: (offset from the handle's end [m], width [m], pad contact height [m]) of each
            even, single-piece section.
        uneven: how many sections were split in pieces or changed under the pads.
        candidates: the sections that fit the gripper, nearest the preferred offset first:
            (distance to it [m], offset [m], TCP position (3,) [m, world], width [m], part
            name, contact height [m]).
    """

    tried: list[tuple[float, float, float]]
    uneven: int
    candidates: list[tuple[float, float, Array, float, str, float]]


def _refusal(tool: ToolModel) -> GraspPlan | None:
    """The infeasible plan of a tool without a handle part or with nothing but handle parts."""
    if not tool.parts_with_role("handle"):
        return GraspPlan(False, failure="grasp_infeasible",
                         refusal=Refusal(RefusalCode.NO_HANDLE, f"tool {tool.name!r} has no handle part"))
    if not any(p.role != "handle" for p in tool.parts):
        return GraspPlan(False, failure="grasp_infeasible", refusal=Refusal(
            RefusalCode.ONLY_HANDLE, f"tool {tool.name!r} has only handle parts: no place to grasp away from the handle"))
    return None


def _beyond_handle(tool: ToolModel) -> tuple[float, float, float]:
    """Along the tool-frame x: the direction (+1 or -1) from the handle to the rest, the
    handle's end on that side and the rest's far end [m]."""
    handle_x = np.concatenate([np.asarray(p.mesh.vertices)[:, 0] for p in tool.parts_with_role("handle")])
    rest_x = np.concatenate([np.asarray(p.mesh.vertices)[:, 0] for p in tool.parts if p.role != "handle"])
    forward = 1.0 if rest_x.mean() > handle_x.mean() else -1.0
    x_end = handle_x.max() if forward > 0 else handle_x.min()
    x_far = rest_x.max() if forward > 0 else rest_x.min()
    return forward, x_end, x_far


def _pad_contact(P: Array, T_world_tool: Array, table_height_m: float,
                 config: TopDownGraspConfig) -> tuple[Array, float, float]:
    """For a section's points ``P`` (K, 3) in the tool frame: the points in the world (K, 3),
    the TCP height [m] (mid-section, tips clear of the table) and the height [m] of the
    section's side between the pads there."""
    Pw = P @ T_world_tool[:3, :3].T + T_world_tool[:3, 3]
    z_top, z_bot = float(Pw[:, 2].max()), float(Pw[:, 2].min())
    z_tcp = max(0.5 * (z_top + z_bot), table_height_m + config.tip_clearance_m + config.tcp_above_tip_m)
    tip = z_tcp - config.tcp_above_tip_m
    return Pw, z_tcp, min(z_top, tip + config.pad_length_m) - max(z_bot, tip)


def _scan_sections(tool: ToolModel, T_world_tool: Array, table_height_m: float, max_opening_m: float,
                   config: TopDownGraspConfig) -> _SectionScan:
    """The sections every 5 mm beyond the handle's end (from ``min_offset_from_handle_m``)."""
    forward, x_end, x_far = _beyond_handle(tool)
    tried: list[tuple[float, float, float]] = []
    uneven = 0
    candidates = []
    for off in np.arange(config.min_offset_from_handle_m, abs(x_far - x_end) - 0.004, 0.005):
        x = x_end + forward * off
        width, P, part, pieces = _section(tool, x)
        if P is None:
            continue
        if pieces > 1 or not _uniform_under_pads(tool, x, width, config):
            uneven += 1
            continue
        Pw, z_tcp, contact = _pad_contact(P, T_world_tool, table_height_m, config)
        tried.append((float(off), width, contact))
        if width + config.width_margin_m > max_opening_m or contact < config.min_contact_height_m \
                or width < config.min_width_m:
            continue
        centre = Pw.mean(axis=0)
        candidates.append((abs(off - config.offset_from_handle_m), float(off), np.array([centre[0], centre[1], z_tcp]),
                           width, part, contact))
    candidates.sort(key=lambda c: c[0])
    return _SectionScan(tried, uneven, candidates)


def _first_reachable(scan: _SectionScan, T_world_tool: Array, ik: DampedLeastSquaresIK,
                     config: TopDownGraspConfig) -> GraspPlan | None:
    """The grasp at the first of the (12 best) candidates whose pre-grasp and grasp have an
    IK solution, or None."""
    a = T_world_tool[:3, 0].copy()
    a[2] = 0.0
    a /= np.linalg.norm(a)
    for _, off, p_world, width, part, contact in scan.candidates[:12]:
        # TCP: z down, y (closing) across the tool axis, x along it; both signs tried.
        for sign in (1.0, -1.0):
            x_tcp = sign * a
            z_tcp = np.array([0.0, 0.0, -1.0])
            R = np.column_stack([x_tcp, np.cross(z_tcp, x_tcp), z_tcp])
            T_grasp = make_T(R, p_world)
            T_pre = make_T(R, p_world + [0, 0, config.pregrasp_height_m])
            sol_pre = ik.solve(T_pre)
            if not sol_pre.ok:
                continue
            sol = ik.solve(T_grasp, [sol_pre.q])
            if not sol.ok:
                continue
            return GraspPlan(True, "", "", T_world_tcp_grasp=T_grasp, T_world_tcp_pregrasp=T_pre,
                             T_tool_tcp=np.linalg.inv(T_world_tool) @ T_grasp, width_m=width, part=part, q_grasp=sol.q,
                             info={"offset_from_handle_m": off, "sign": sign, "q_pregrasp": sol_pre.q,
                                   "contact_height_m": contact})
    return None


def _no_grasp(tool: ToolModel, T_world_tool: Array, scan: _SectionScan, max_opening_m: float,
              config: TopDownGraspConfig) -> GraspPlan:
    """The infeasible plan, with why: no even section, none at all, too flat where it fits,
    too wide everywhere, or no IK solution."""
    tried, candidates = scan.tried, scan.candidates
    if not tried and scan.uneven:
        return GraspPlan(False, failure="grasp_infeasible", refusal=Refusal(
            RefusalCode.NO_SECTION, f"tool {tool.name!r}: beyond the handle, no section across the axis is one piece of "
                                    f"even width under the pads ({scan.uneven} sections split or changing by over "
                                    f"{config.pad_width_tolerance_m * 1000:.0f} mm)", {"uneven_sections": scan.uneven}))
    if not tried:
        return GraspPlan(False, failure="grasp_infeasible", refusal=Refusal(
            RefusalCode.NO_SECTION, f"tool {tool.name!r}: no non-handle section beyond the handle"))
    widths = [w for _, w, _ in tried]
    if not candidates and all(c < config.min_contact_height_m for _, w, c in tried
                              if w + config.width_margin_m <= max_opening_m) and min(widths) + config.width_margin_m <= max_opening_m:
        return GraspPlan(False, failure="grasp_infeasible", refusal=Refusal(
            RefusalCode.TOO_FLAT, f"tool {tool.name!r}: where it fits the gripper it lies too flat for a top-down grasp "
                                  f"(the pads would touch less than {config.min_contact_height_m * 1000:.0f} mm of its "
                                  f"side above the table)", {"min_contact_height_m": config.min_contact_height_m}))
    if min(widths) + config.width_margin_m > max_opening_m:
        return GraspPlan(False, failure="grasp_infeasible", refusal=Refusal(
            RefusalCode.TOO_WIDE, f"tool {tool.name!r} is wider than the gripper's opening ({max_opening_m * 1000:.0f} mm) "
                                  f"everywhere beyond the handle (narrowest {min(widths) * 1000:.0f} mm)",
            {"narrowest_m": min(widths), "max_opening_m": max_opening_m}))
    return GraspPlan(False, failure="ik_failed", refusal=Refusal(
        RefusalCode.IK_FAILED, f"no inverse-kinematics solution for a top-down grasp of {tool.name!r} "
                               f"at {T_world_tool[:3, 3].round(3).tolist()}"))


def plan_topdown_grasp(tool: ToolModel, T_world_tool: Array, table_height_m: float, ik: DampedLeastSquaresIK,
                       max_opening_m: float, config: TopDownGraspConfig = TopDownGraspConfig()) -> GraspPlan:
    """Plan the grasp of ``tool`` lying at ``T_world_tool`` (4, 4) (the rule of the module
    docstring): the sections beyond the handle that fit the gripper, nearest the preferred
    offset first, the first one the arm reaches; else the reason none does."""
    refused = _refusal(tool)
    if refused is not None:
        return refused
    scan = _scan_sections(tool, T_world_tool, table_height_m, max_opening_m, config)
    plan = _first_reachable(scan, T_world_tool, ik, config)
    return plan if plan is not None else _no_grasp(tool, T_world_tool, scan, max_opening_m, config)

"""The task-oriented grasp's search along the primary axis (:func:`plan_task_grasps`): the
projected contact centre, then the positions nearest to it, a window narrower than the step
between two refusals, the margin kept inside the feasible interval for a located pose, and
the along-axis fallback (:mod:`robot_handover.planning.task_grasp`). When nothing passes,
:func:`search_task_grasps` also gives the infeasible plan, with its typed refusal and the
episode failure it maps to."""

from __future__ import annotations

import functools
from typing import Callable

import numpy as np
from numpy.typing import NDArray

from robot_handover.kinematics.ik import DampedLeastSquaresIK
from robot_handover.planning.plans import GraspPlan
from robot_handover.planning.task_grasp.across import _check_position
from robot_handover.planning.task_grasp.along import _along_grasps
from robot_handover.planning.task_grasp.config import TaskGraspConfig
from robot_handover.planning.task_grasp.frame import adjusted_frame, project_on_primary_axis
from robot_handover.planning.task_grasp.grasp_check import GraspCheck, GraspScene
from robot_handover.planning.task_grasp.piece import plan_piece_grasps
from robot_handover.refusal import Refusal, RefusalCode
from robot_handover.tools.model import ToolModel

Array = NDArray[np.float64]


def _window_between_refusals(check: Callable[..., GraspCheck], scanned: list[GraspCheck], s_pref_m: float,
                             step_m: float, tol_m: float) -> GraspCheck | None:
    """A passing position between two neighbouring positions of the search that two
    different checks refused (one check's refusal gives way to another's: a feasible
    window narrower than the step may lie between them), by bisection to ``tol_m`` [m];
    the pairs nearest ``s_pref_m`` [m] first. None when no such window is found."""
    pts = sorted(scanned, key=lambda c: c.s_m)
    pairs = [(c0, c1) for c0, c1 in zip(pts, pts[1:])
             if not c0.ok and not c1.ok and c0.check != c1.check and c1.s_m - c0.s_m <= 1.5 * step_m]
    pairs.sort(key=lambda pr: abs(0.5 * (pr[0].s_m + pr[1].s_m) - s_pref_m))
    for c0, c1 in pairs:
        lo, hi = c0.s_m, c1.s_m
        while hi - lo > tol_m:
            mid = 0.5 * (lo + hi)
            c = check(mid, solve_ik=False)
            if c.ok:
                full = check(mid)
                return full if full.ok else None
            if c.check == c0.check:
                lo = mid
            elif c.check == c1.check:
                hi = mid
            else:
                break
    return None


def _interval_end(passes: Callable[[float], bool], s_ok_m: float, direction: float, reach_m: float, step_m: float,
                  tol_m: float) -> float:
    """Where the feasible interval around the passing position ``s_ok_m`` [m] ends in
    ``direction`` (+1 or -1 along the axis): the last passing position, to within ``tol_m``
    [m] (steps of ``step_m``, then bisection), or ``s_ok_m + direction * reach_m`` when it
    reaches that far."""
    inside = 0.0
    while inside < reach_m:
        d = min(inside + step_m, reach_m)
        if not passes(s_ok_m + direction * d):
            out = d
            while out - inside > tol_m:
                mid = 0.5 * (inside + out)
                if passes(s_ok_m + direction * mid):
                    inside = mid
                else:
                    out = mid
            return s_ok_m + direction * inside
        inside = d
    return s_ok_m + direction * inside


def robust_position(interval_m: tuple[float, float], s_pref_m: float, margin_m: float) -> float:
    """The position [m] nearest ``s_pref_m`` that keeps ``margin_m`` [m] from both ends of the
    feasible ``interval_m`` (lo, hi) [m]; its middle when it is shorter than twice the margin."""
    a, b = interval_m
    if b - a < 2.0 * margin_m:
        return 0.5 * (a + b)
    return float(np.clip(s_pref_m, a + margin_m, b - margin_m))


def _with_margin(check: Callable[..., GraspCheck], chk: GraspCheck, s_pref_m: float, margin_m: float,
                 cfg: TaskGraspConfig) -> tuple[GraspCheck, tuple[float, float]]:
    """The passing grasp ``chk`` moved inside its feasible interval so that it keeps
    ``margin_m`` [m] from the interval's ends (:func:`robust_position`, the interval sought
    up to twice the margin on each side with the geometric checks); ``chk`` itself when the
    moved position fails (an interval with a gap). Returns (the grasp, the interval)."""
    passes = lambda s: check(s, solve_ik=False).ok  # noqa: E731
    reach = 2.0 * margin_m
    interval = (_interval_end(passes, chk.s_m, -1.0, reach, cfg.search_step_m, cfg.search_tol_m),
                _interval_end(passes, chk.s_m, 1.0, reach, cfg.search_step_m, cfg.search_tol_m))
    s = robust_position(interval, s_pref_m, margin_m)
    if abs(s - chk.s_m) <= cfg.search_tol_m:
        return chk, interval
    moved = check(s)
    return (moved if moved.ok else chk), interval


def _plans_of(passing: list[GraspCheck], s0_m: float, first_reason: str, interval_m: tuple[float, float] | None,
              margin_m: float) -> list[GraspPlan]:
    """The plans of the passing positions, in order, with where they lie relative to the
    contact centre ``s0_m`` [m] (``fallback_shift_m``) and why they moved; the first one
    with its feasible interval ``interval_m`` [m] when a margin was kept."""
    out: list[GraspPlan] = []
    for i, chk in enumerate(passing):
        shift = chk.s_m - s0_m
        extra = {"feasible_interval_m": interval_m, "margin_sought_m": margin_m} if i == 0 and interval_m else {}
        for g in chk.plans:
            info = dict(g.info, s_contact_m=s0_m, fallback_shift_m=shift,
                        fallback_reason=first_reason if shift != 0.0 else "", **extra)
            out.append(GraspPlan(True, "", "", g.T_world_tcp_grasp, g.T_world_tcp_pregrasp, g.T_tool_tcp, g.width_m,
                                 g.part, g.q_grasp, info))
    return out


def _moved_reason(shift_m: float, first_reason: str, interval_m: tuple[float, float] | None, margin_m: float) -> str:
    """What the search did to the contact centre's grasp: "" when it stayed, else how far it
    moved [mm] and why (the centre's refusal, the margin kept inside the feasible interval)."""
    if shift_m == 0.0:
        return ""
    why = [first_reason] if first_reason else []
    if interval_m is not None:
        a, b = interval_m
        why.append(f"{margin_m * 1000:.1f} mm kept from the ends of the feasible interval "
                   f"[{a * 1000:+.1f}, {b * 1000:+.1f}] mm where it is long enough")
    return f"moved {shift_m * 1000:+.1f} mm along the axis: " + "; ".join(why)


def _search_offsets(s0_m: float, x_range_m: tuple[float, float], step_m: float) -> list[float]:
    """Offsets [m] from ``s0_m`` in ``step_m`` steps, nearest first (0, +step, -step, ...),
    until both ends of ``x_range_m`` are passed."""
    lo, hi = x_range_m
    offsets = [0.0]
    k = 1
    while True:
        d = k * step_m
        if s0_m + d > hi and s0_m - d < lo:
            return offsets
        offsets += [d, -d]
        k += 1


def plan_task_grasps(tool: ToolModel, T_world_tool: Array, p_tool_contact: Array, table_height_m: float,
                     ik: DampedLeastSquaresIK, max_opening_m: float, config: TaskGraspConfig = TaskGraspConfig(),
                     max_positions: int = 2, q_seed: Array | None = None,
                     margin_m: float = 0.0) -> tuple[list[GraspPlan], str]:
    """:func:`search_task_grasps` without the infeasible plan: (plans, reason)."""
    plans, why, _ = search_task_grasps(tool, T_world_tool, p_tool_contact, table_height_m, ik, max_opening_m, config,
                                       max_positions, q_seed, margin_m)
    return plans, why


def search_task_grasps(tool: ToolModel, T_world_tool: Array, p_tool_contact: Array, table_height_m: float,
                       ik: DampedLeastSquaresIK, max_opening_m: float, config: TaskGraspConfig = TaskGraspConfig(),
                       max_positions: int = 2, q_seed: Array | None = None,
                       margin_m: float = 0.0) -> tuple[list[GraspPlan], str, GraspPlan | None]:
    """Feasible grasps for the contact centre ``p_tool_contact`` (3,) [m, tool frame], best
    first (the projected contact centre, then the fallback positions nearest to it; both
    orientation signs at each). Returns (plans, reason, refused): ``reason`` says why the
    list is empty, or what the fallback moved, else ""; ``refused`` is, when the list is
    empty, the infeasible plan (that reason, its refusal and episode failure), else None.

    ``margin_m`` [m]: how far the pose ``T_world_tool`` may misplace the tool along its
    axis (a located pose's error bound; 0 for a known pose). The first grasp then keeps
    that far from the ends of its feasible interval along the axis where the interval is
    long enough, else it takes the interval's middle, so that the grasp planned on the
    located pose also holds on the true one as far as the interval allows.
    """
    try:
        frame = adjusted_frame(tool, T_world_tool, config)
    except ValueError as e:
        return _refused(Refusal(RefusalCode.STANDS, str(e)))
    p_world = T_world_tool[:3, :3] @ np.asarray(p_tool_contact, float) + T_world_tool[:3, 3]
    s0 = project_on_primary_axis(frame, p_world)
    scene = GraspScene(tool, frame, T_world_tool, table_height_m, ik, max_opening_m, config, q_seed)
    check = functools.partial(_check_position, scene)
    scanned, passing, first_reason = _scan(check, s0, frame.x_range_m, config.search_step_m, max_positions)
    if not passing:
        narrow = _window_between_refusals(check, scanned, s0, config.search_step_m, config.search_tol_m)
        passing = [] if narrow is None else [narrow]
    interval = None
    if passing and margin_m > 0.0:
        passing[0], interval = _with_margin(check, passing[0], s0, margin_m, config)
    out = _plans_of(passing, s0, first_reason, interval, margin_m)
    if out:
        return out, _moved_reason(out[0].info["fallback_shift_m"], first_reason, interval, margin_m), None
    return _no_grasp_across(scene, s0, scanned, first_reason)


def _refused(refusal: Refusal, ik_failed: bool = False) -> tuple[list[GraspPlan], str, GraspPlan]:
    """No plans, the refusal's text and the infeasible plan (``ik_failed`` or
    ``grasp_infeasible``)."""
    g = GraspPlan(False, failure="ik_failed" if ik_failed else "grasp_infeasible", refusal=refusal)
    return [], g.reason, g


def _scan(check: Callable[..., GraspCheck], s0_m: float, x_range_m: tuple[float, float], step_m: float,
          max_positions: int) -> tuple[list[GraspCheck], list[GraspCheck], str]:
    """``check`` at the positions of :func:`_search_offsets` from ``s0_m`` [m], nearest first,
    until ``max_positions`` pass: (every outcome, the passing ones, the refusal at ``s0_m``
    or "")."""
    scanned: list[GraspCheck] = []
    passing: list[GraspCheck] = []
    first_reason = ""
    for off in _search_offsets(s0_m, x_range_m, step_m):
        chk = check(s0_m + off)
        scanned.append(chk)
        if not chk.ok:
            if off == 0.0:
                first_reason = chk.reason
            continue
        passing.append(chk)
        if len(passing) >= max_positions:
            break
    return scanned, passing, first_reason


def _code(check: GraspCheck) -> RefusalCode | None:
    return check.refusal.code if check.refusal is not None else None


def _no_grasp_across(scene: GraspScene, s0_m: float, scanned: list[GraspCheck],
                     first_reason: str) -> tuple[list[GraspPlan], str, GraspPlan | None]:
    """When no grasp across the axis passes: the along-axis fallback's plans (``along_axis``)
    with why, else ([], why none holds, the infeasible plan), from the outcomes ``scanned``."""
    config, tool, max_opening_m = scene.cfg, scene.tool, scene.max_opening_m
    widths = [c.width_m for c in scanned if c.width_m > 0]
    ik_refusals = [c.refusal for c in scanned if _code(c) is RefusalCode.IK_FAILED]
    flat = [c.reason for c in scanned if _code(c) is RefusalCode.TOO_FLAT]
    along_refusal = None
    if config.along_axis:
        along, along_refusal = _along_grasps(scene, s0_m)
        if along:
            a, b = along[0].info["block_m"]
            return along, (f"no grasp across the primary axis holds (at the contact centre: {first_reason}); closing "
                           f"along the axis over [{a * 1000:+.0f}, {b * 1000:+.0f}] mm ({along[0].part})"), None
    pieces, piece_reason = plan_piece_grasps(scene, s0_m)
    if pieces:
        y0, y1 = pieces[0].plans[0].info["piece_y_m"]
        plans = _plans_of(pieces, s0_m, first_reason, None, 0.0)
        return plans, (f"no grasp across the primary axis holds (at the contact centre: {first_reason}); one piece "
                       f"of the section, [{y0 * 1000:+.0f}, {y1 * 1000:+.0f}] mm across the axis at "
                       f"{pieces[0].s_m * 1000:+.0f} mm"), None
    if widths and min(widths) + config.width_margin_m > max_opening_m:
        return _refused(Refusal(RefusalCode.TOO_WIDE, f"tool {tool.name!r} is wider than the gripper's opening "
                                                      f"({max_opening_m * 1000:.0f} mm) everywhere off the handle "
                                                      f"(narrowest {min(widths) * 1000:.0f} mm)"
                                + (f"; one piece of a section: {piece_reason}" if piece_reason else "")))
    if widths and min(widths) > config.max_width_m:
        return _refused(Refusal(RefusalCode.TOO_WIDE, f"tool {tool.name!r} is wider than {config.max_width_m * 1000:.0f} "
                                                      f"mm everywhere off the handle (narrowest {min(widths) * 1000:.0f} "
                                                      f"mm): no grasp the fingers can close on"))
    if ik_refusals:
        return _refused(ik_refusals[-1], ik_failed=True)
    if flat:
        along_why = f"; closing along the axis: {along_refusal}" if along_refusal is not None else ""
        # Along the axis a block without an IK solution makes it an IK failure.
        along_ik = along_refusal is not None and along_refusal.code is RefusalCode.IK_FAILED
        return _refused(Refusal(RefusalCode.TOO_FLAT, f"tool {tool.name!r} lies too flat for a top-down grasp wherever "
                                                      f"it fits the gripper off the handle (the pads would touch less "
                                                      f"than {config.min_contact_height_m * 1000:.0f} mm of its sides; "
                                                      f"e.g. {flat[0]})" + along_why), ik_failed=along_ik)
    return _refused(Refusal(RefusalCode.NO_GRASP, f"no grasp of {tool.name!r} off the handle passes the checks "
                                                  f"(at the contact centre: {first_reason})"))

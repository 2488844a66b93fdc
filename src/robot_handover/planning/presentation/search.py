"""The presentation planner's search (:func:`plan_presentation`): over the deviation levels,
the handover locations and the grasps, the IK-feasible candidates ranked by joint distance
from the lift, each checked at the presentation, on the way there and on the retreat
(:mod:`robot_handover.planning.presentation`)."""

from __future__ import annotations

import functools
from dataclasses import dataclass, replace
from typing import Callable, NamedTuple

import numpy as np
from numpy.typing import NDArray

from robot_handover.geometry import angle_between_rotations
from robot_handover.kinematics.ik import DampedLeastSquaresIK
from robot_handover.planning.plans import GraspPlan, PresentationPlan
from robot_handover.planning.presentation.config import PresentationConfig
from robot_handover.planning.presentation.hand_clearance import _hand_on_retract, _hand_on_way, gripper_limit_at
from robot_handover.planning.presentation.orientation import _deviation_levels, place_tool
from robot_handover.planning.presentation.present_checks import (
    configuration_refusal,
    hand_gap_refusal,
    palm_clear_refusal,
    points_back,
    turn_reaches_table,
    wrist_height_refusal,
)
from robot_handover.planning.presentation.request import (
    PresentationRequest,
    _request_refusal,
    _Setup,
    _setup,
    _Tally,
)
from robot_handover.planning.presentation.waiting_hand import _waiting_hand_on_way
from robot_handover.planning.presentation.way_check import _joint_turn_way, check_way
from robot_handover.planning.presentation.ways import release_and_retract_way, way_kinds, way_name, way_to_presentation
from robot_handover.refusal import Refusal, RefusalCode
from robot_handover.tools.model import ToolModel

Array = NDArray[np.float64]


def plan_presentation(tool: ToolModel, T_world_tool_desk: Array, grasps: list[GraspPlan], R_world_use: Array,
                      p_world_handover: Array, table_height_m: float, ik: DampedLeastSquaresIK,
                      strategy: str, level: str = "", config: PresentationConfig = PresentationConfig(),
                      admissible: Callable[[Array, Array], bool] | None = None,
                      p_world_shoulder: Array | None = None, max_reach_m: float = 0.85,
                      constraints: dict | None = None, q_home: Array | None = None,
                      p_world_base: Array | None = None,
                      admissible_on_way: Callable[[Array], bool] | None = None,
                      dq_max: Array | None = None, p_world_palm: Array | None = None,
                      p_world_receiver_body: Array | None = None) -> tuple[int, PresentationPlan]:
    """The presentation for the first grasp (of ``grasps``) and orientation that works
    (the arguments as one :class:`PresentationRequest`: :func:`plan_presentation_for`).

    Args:
        T_world_tool_desk: the tool's pose on the table (4, 4).
        grasps: feasible grasps, best first (their ``T_world_tcp_grasp`` fixes ``T_tool_ee``).
        R_world_use: start-of-use orientations (K, 3, 3) allowed by the contact-pose class.
        p_world_handover: where the handle centre goes (3,) [m].
        admissible: optional test ``(T_world_tool_present, T_world_tcp_present) -> bool``
            (e.g. the hazard rule of the ``auto`` strategy).
        constraints: what the transport keeps (``z_rotation_only``: re-orient in place, then
            translate); it decides the way that is checked.
        admissible_on_way: optional test ``T_world_tool -> bool`` on the way after the
            re-orientation (the hazard rule kept during the transport, 001 §V-B).
        dq_max: the arm's joint speed limits (6,) [rad/s] (default pi).
        p_world_palm: the receiver's palm (3,) [m]; when given, presentations whose wrist
            or gripper bodies come within ``hand_clear_*`` of the palm's target on the
            handle are refused (the hand closing on the handle would touch the robot), and
            so are those where the hand's volume, placed on the handle by the receiver's rule
            and approaching from ``p_world_palm``, comes within ``hand_gap_m`` of the robot's
            collision geometry (``hand_robot_gap``).
        p_world_receiver_body: the receiver's upper body (3,) [m] that orients the palm on
            the handle (default ``receiver_hand.default_receiver_body``).
    Returns:
        (index of the grasp used, the plan). The plan's ``info`` holds the deviation from
        the nearest use orientation (``deviation_deg``), the candidate used, its joint
        distance from the lift configuration and the candidates refused on the way.
    """
    return plan_presentation_for(PresentationRequest(
        tool, T_world_tool_desk, grasps, R_world_use, p_world_handover, table_height_m, ik, strategy, level, config,
        admissible, p_world_shoulder, max_reach_m, constraints, q_home, p_world_base, admissible_on_way, dq_max,
        p_world_palm, p_world_receiver_body))


def plan_presentation_for(req: PresentationRequest) -> tuple[int, PresentationPlan]:
    """:func:`plan_presentation` for the request ``req``: (index of the grasp used, the plan)."""
    why = _request_refusal(req)
    if why is not None:
        return 0, PresentationPlan(False, p_world_handover=np.asarray(req.p_world_handover, float),
                                   strategy=req.strategy, level=req.level, failure="unreachable", refusal=why)
    setup = _setup(req)
    tally = _Tally([0] * len(setup.locations))
    found = _search(setup, tally)
    if found is not None:
        return found
    return 0, PresentationPlan(False, p_world_handover=setup.p_h, strategy=req.strategy, level=req.level,
                               failure="unreachable", refusal=_search_refusal(setup, tally))


class _Option(NamedTuple):
    """A candidate: grasp ``gi`` presenting use orientation ``k`` (rotated by the deviation)
    with the tool at ``T_tool`` (4, 4) and the TCP at ``T_tcp`` (4, 4), ``turn`` [rad] from
    the grasp's orientation."""

    turn: float
    gi: int
    k: int
    T_tool: Array
    T_tcp: Array


class _Ranked(NamedTuple):
    """An IK-feasible candidate: its configuration ``q`` (6,) [rad], ``jd`` [rad] (the
    largest joint change) from the lift configuration."""

    jd: float
    opt: _Option
    q: Array


@dataclass(frozen=True)
class _Way:
    """The way found to a candidate: ``ok`` or the refusals ``why``; the configuration it
    arrives in ``q_end`` (6,) [rad]; which way (``turn_first``, turn ``share``, ``rank``
    among :func:`way_kinds`, past them for the joint-space turn); the preferred way's refusal
    when a later one passed (``first_refused``); the joint-space turn's configuration."""

    ok: bool
    why: str
    q_end: Array | None
    turn_first: bool
    share: float
    rank: int
    first_refused: str = ""
    q_turn: Array | None = None


def _search(setup: _Setup, tally: _Tally) -> tuple[int, PresentationPlan] | None:
    """The first presentation that works, over the deviation levels and, at each, the
    handover locations whose IK failures are within ``max_ik_failures``: (grasp, plan)."""
    cfg = setup.cfg
    for dev, level_R in _deviation_levels(setup.R_use, cfg):
        for i_loc, p_loc in enumerate(setup.locations):
            if tally.fails_loc[i_loc] >= cfg.max_ik_failures:
                continue
            found = _search_location(setup, tally, dev, level_R, i_loc, p_loc)
            if found is not None:
                return found
        if all(f >= cfg.max_ik_failures for f in tally.fails_loc):
            break
    return None


def _search_location(setup: _Setup, tally: _Tally, dev: float, level_R: list[tuple[int, Array]], i_loc: int,
                     p_loc: Array) -> tuple[int, PresentationPlan] | None:
    """The presentation at one deviation ``dev`` [rad] (orientations ``level_R``) and
    handover location ``p_loc`` (3,) [m]: batches of up to ``n_ranked`` IK-feasible
    candidates, in the order of the rotation from the grasp; within a batch the one nearest
    in joint space is checked first. (grasp, plan), or None."""
    cfg = setup.cfg
    options = _options(setup, level_R, p_loc)
    held: tuple[int, int, PresentationPlan] | None = None  # (way rank, grasp, plan)
    i_opt = 0
    while i_opt < len(options) and tally.fails_loc[i_loc] < cfg.max_ik_failures:
        ranked, i_opt = _next_batch(setup, tally, options, i_opt, i_loc, dev)
        for cand in ranked:
            found = _plan_candidate(setup, tally, cand, dev, p_loc)
            if found is None:
                continue
            rank, plan = found
            if rank == 0 or not cfg.prefer_turn_first:
                return cand.opt.gi, plan
            # A way other than the preferred one: kept while the batch's other
            # candidates (and, for a way that turns over all of it, the other batches
            # at this deviation and location) are tried for a better one (001 §V-B:
            # turned away from the person first; a hammer still turning had met the
            # held-out hand with its gripper).
            if held is None or rank < held[0]:
                held = (rank, cand.opt.gi, plan)
        if held is not None and held[0] <= 1:
            return held[1], held[2]
    if held is not None:
        return held[1], held[2]
    return None


def _options(setup: _Setup, level_R: list[tuple[int, Array]], p_loc: Array) -> list[_Option]:
    """Every (orientation, distinct grasp) at the location ``p_loc`` (3,) [m], ordered by
    the rotation from the grasp."""
    req = setup.req
    options = []
    for k, R in level_R:
        T_tool = place_tool(req.tool, R, p_loc, req.table_height_m, setup.cfg, setup.hull_tool, setup.c_tool_handle)
        for gi in setup.distinct:
            g = req.grasps[gi]
            T_tcp = T_tool @ setup.T_tool_tcps[gi]
            turn = angle_between_rotations(g.T_world_tcp_grasp[:3, :3], T_tcp[:3, :3])
            options.append(_Option(turn, gi, k, T_tool, T_tcp))
    options.sort(key=lambda o: o[0])
    return options


def _next_batch(setup: _Setup, tally: _Tally, options: list[_Option], i_opt: int, i_loc: int,
                dev: float) -> tuple[list[_Ranked], int]:
    """Up to ``n_ranked`` candidates from ``options[i_opt:]`` that pass the checks at the
    presentation, nearest in joint space first, and the index of the next option."""
    cfg = setup.cfg
    ranked: list[_Ranked] = []
    while i_opt < len(options) and len(ranked) < cfg.n_ranked and tally.fails_loc[i_loc] < cfg.max_ik_failures:
        opt = options[i_opt]
        i_opt += 1
        cand = _rank_option(setup, tally, opt, i_loc, dev)
        if cand is not None:
            ranked.append(cand)
    ranked.sort(key=lambda o: o[0])
    return ranked, i_opt


def _rank_option(setup: _Setup, tally: _Tally, opt: _Option, i_loc: int, dev: float) -> _Ranked | None:
    """The candidate ``opt`` with its IK configuration when it passes the checks at the
    presentation (outward, the strategy's rule, IK, the arm's configuration, the wrist's
    height, the receiver's hand); None, counted in ``tally``, when not."""
    req, cfg = setup.req, setup.cfg
    if req.p_world_base is not None and points_back(opt.T_tcp, req.p_world_base, cfg):
        return None
    if req.admissible is not None and not req.admissible(opt.T_tool, opt.T_tcp):
        tally.refused += 1
        return None
    lf = setup.lift(opt.gi)
    if lf is None:
        return None
    if setup.z_only and turn_reaches_table(lf[0], opt.T_tcp[:3, :3], np.linalg.inv(setup.T_tool_tcps[opt.gi]),
                                           setup.hull_tool, req.table_height_m, cfg):
        tally.refuse_way("the tool turned above the grasp would reach the table, at every height the turn is tried")
        return None
    seeds = [q for q in (lf[1], req.grasps[opt.gi].q_grasp, req.q_home) if q is not None]
    sol = req.ik.solve(opt.T_tcp, seeds or None)
    if not sol.ok:
        tally.fails_loc[i_loc] += 1
        tally.last = (f"residual {sol.pos_err_m * 1000:.1f} mm, {np.degrees(sol.rot_err_rad):.1f} deg at "
                      f"{opt.T_tcp[:3, 3].round(3).tolist()}")
        return None
    why = configuration_refusal(sol.q, cfg) or wrist_height_refusal(req.ik, sol.q, req.table_height_m, cfg)
    if why:
        tally.refuse_way(why)
        return None
    why = _hand_refusal(setup, opt, sol.q)
    if why:
        tally.refuse_way(why, f"{np.degrees(dev):.0f} deg/cand {opt.k}/grasp {opt.gi}")
        return None
    return _Ranked(float(np.max(np.abs(sol.q - lf[1]))), opt, sol.q)


def _hand_refusal(setup: _Setup, opt: _Option, q: Array) -> str:
    """With a receiver's palm: the wrist and gripper clear of the palm's target, and the
    hand's volume clear of the robot (with a handle): the reason, or ""."""
    req, cfg = setup.req, setup.cfg
    if req.p_world_palm is None:
        return ""
    why = palm_clear_refusal(req.ik, q, opt.T_tool, setup.c_tool_handle, req.p_world_palm, cfg)
    if why or setup.handle is None:
        return why
    return hand_gap_refusal(req.ik, q, setup.width_m(opt.gi), opt.T_tool, setup.handle, req.p_world_palm,
                            setup.p_body, cfg)


def _plan_candidate(setup: _Setup, tally: _Tally, cand: _Ranked, dev: float,
                    p_loc: Array) -> tuple[int, PresentationPlan] | None:
    """The candidate's way there and its retreat after the release checked: (the way's rank,
    the plan), or None, counted in ``tally``."""
    opt = cand.opt
    T_l, q_l = setup.lift(opt.gi)
    way = _way_there(setup, cand, T_l, q_l)
    if way.ok and setup.req.p_world_base is not None:
        why_r = _retreat_refusal(setup, opt, way.q_end)
        if why_r:
            way = replace(way, ok=False, why=f"the retreat after the release fails: {why_r}")
    if not way.ok:
        tally.refuse_way(way.why, f"{np.degrees(dev):.0f} deg/cand {opt.k}/grasp {opt.gi}")
        return None
    return way.rank, _feasible_plan(setup, tally, cand, way, dev, p_loc, q_l)


def _way_there(setup: _Setup, cand: _Ranked, T_l: Array, q_l: Array) -> _Way:
    """The way from the lift (TCP ``T_l`` (4, 4), configuration ``q_l`` (6,) [rad]) to the
    candidate: the Cartesian ways of :func:`way_kinds` in turn, then (``joint_turn``) the
    joint-space turn above the grasp and the translation."""
    req, cfg, opt = setup.req, setup.cfg, cand.opt
    T_tcp_tool = np.linalg.inv(setup.T_tool_tcps[opt.gi])
    on_sample, way_check = _hand_checks(setup, cand, T_tcp_tool)
    kinds = way_kinds(setup.z_only, cfg)
    way = _cartesian_way(setup, kinds, opt, T_l, q_l, T_tcp_tool, on_sample, way_check)
    if way.ok or not cfg.joint_turn:
        return way
    # Neither Cartesian way tracks: turn in joint space above the grasp, then move.
    okj, whyj, q_endj, q_turn = _joint_turn_way(req.ik, q_l, T_l, opt.T_tcp, cand.q, setup.dq_lim, cfg, T_tcp_tool,
                                                setup.hull_tool, req.table_height_m, req.admissible_on_way, on_sample,
                                                way_check)
    if okj:
        return _Way(True, way.why, q_endj, True, 1.0, len(kinds), "", q_turn)
    return replace(way, why=f"{way.why}; joint-space turn: {whyj}")


def _hand_checks(setup: _Setup, cand: _Ranked, T_tcp_tool: Array) -> tuple[Callable | None, Callable | None]:
    """With the receiver's handle: ``check_way``'s sample check of the hand riding with the
    handle (``_hand_on_way``) and the way check of the waiting hand
    (``_waiting_hand_on_way``, its cache kept over this candidate's ways); else (None, None)."""
    if setup.handle is None:
        return None, None
    req, cfg, opt = setup.req, setup.cfg, cand.opt
    width = setup.width_m(opt.gi)
    on_sample = functools.partial(_hand_on_way, req.ik, width, T_tcp_tool, setup.handle, req.p_world_palm,
                                  setup.p_body, cfg)
    way_check = functools.partial(_waiting_hand_on_way, req.ik, width, cand.q, opt.T_tcp, opt.T_tool, setup.handle,
                                  req.p_world_palm, setup.p_body, cfg=cfg, cache={})
    return on_sample, way_check


def _cartesian_way(setup: _Setup, kinds: list[tuple[bool, float]], opt: _Option, T_l: Array, q_l: Array,
                   T_tcp_tool: Array, on_sample: Callable | None, way_check: Callable | None) -> _Way:
    """The first of the Cartesian ways ``kinds`` (turn first, turn share) that passes the
    waiting hand's check and :func:`check_way`, or the refusals of all of them."""
    req, cfg = setup.req, setup.cfg
    refusals: list[str] = []
    q_end = None
    for rank, (turn_first, share) in enumerate(kinds):
        way = way_to_presentation(T_l, opt.T_tcp, turn_first, cfg, share)
        why_w = "" if way_check is None else way_check(way)
        if why_w:
            ok, why_k = False, why_w
        else:
            ok, why_k, q_end = check_way(req.ik, q_l, way, setup.dq_lim, cfg, T_tcp_tool, setup.hull_tool,
                                         req.table_height_m, req.admissible_on_way, on_sample)
        if ok:
            break
        refusals.append(f"{way_name(turn_first, share)}: {why_k}")
    first_refused = refusals[0] if ok and refusals else ""
    return _Way(ok, "; ".join(refusals), q_end, turn_first, share, rank, first_refused)


def _retreat_refusal(setup: _Setup, opt: _Option, q_end: Array) -> str:
    """The retreat after the release from the configuration ``q_end`` (6,) [rad] the way
    arrives in: the wrist off its singularity there, and the release's shift and the
    retreat (``release_and_retract_way``) passing :func:`check_way` with the receiver's
    closed hand kept clear (``_hand_on_retract``). The reason to refuse, or ""."""
    req, cfg = setup.req, setup.cfg
    width = setup.width_m(opt.gi)
    on_retract, lim = None, None
    if setup.handle is not None:
        lim = gripper_limit_at(req.ik, q_end, width, opt.T_tool, setup.handle, setup.p_body)
        on_retract = functools.partial(_hand_on_retract, req.ik, opt.T_tool, setup.handle, setup.p_body, cfg, lim)
    if abs(np.sin(q_end[4])) < np.sin(cfg.present_wrist_singular_rad):
        return f"the wrist arrives {np.degrees(abs(np.arcsin(np.sin(q_end[4])))):.0f} deg from its singularity"
    retreat = release_and_retract_way(opt.T_tcp, opt.T_tool, setup.handle, setup.p_body, lim, width, req.p_world_base,
                                      cfg)
    ok, why_r, _ = check_way(req.ik, q_end, retreat, setup.dq_lim, setup.cfg_retract,
                             table_height_m=req.table_height_m, sample_check=on_retract)
    return "" if ok else why_r


def _feasible_plan(setup: _Setup, tally: _Tally, cand: _Ranked, way: _Way, dev: float, p_loc: Array,
                   q_l: Array) -> PresentationPlan:
    """The plan of a candidate whose way passed, with the search's record in its info."""
    req, opt = setup.req, cand.opt
    info = {"deviation_deg": float(np.degrees(dev)), "candidate": int(opt.k), "grasp_index": int(opt.gi),
            "ik_failures": int(sum(tally.fails_loc)), "handover_raised_m": float(p_loc[2] - setup.p_h[2]),
            "refused": tally.refused, "refused_on_way": tally.way_refused,
            "turn_from_grasp_deg": float(np.degrees(opt.turn)), "joint_distance_rad": cand.jd,
            "q_lift": q_l, "refused_on_way_reasons": tally.way_reasons}
    if way.q_turn is not None:
        info["q_turn"] = np.asarray(way.q_turn, float)
    # The configuration the tracker arrives in (continuous from the lift) is the
    # one the episode will hold; report it rather than the planning seed's branch.
    out_cons = dict(setup.cons, z_rotation_only=True) if way.turn_first else setup.cons
    info["turn_first"] = bool(way.turn_first)
    if not way.turn_first:
        info["turn_share"] = float(way.share)
    if way.first_refused:
        info["first_way_refused"] = way.first_refused
    return PresentationPlan(True, "", T_world_tool_present=opt.T_tool, T_world_tcp_present=opt.T_tcp,
                            p_world_handover=p_loc, q_present=way.q_end, strategy=req.strategy, level=req.level,
                            constraints=out_cons, info=info)


def _search_refusal(setup: _Setup, tally: _Tally) -> Refusal:
    """Why no presentation was found: every orientation broke the strategy's rule
    (``BREAKS_RULE``), or none could be reached on a trackable way (``NO_TRACKABLE_WAY``),
    or none had an IK solution (``PRESENT_IK_FAILED``); the counts in its values."""
    cfg, p_h = setup.cfg, setup.p_h
    fails = int(sum(tally.fails_loc))
    refused, way_refused = tally.refused, tally.way_refused
    values: dict[str, float | str] = {"ik_failures": fails, "rule_refused": refused, "way_refused": way_refused}
    if refused and not fails and not way_refused:
        return Refusal(RefusalCode.BREAKS_RULE,
                       f"every orientation within {np.degrees(cfg.max_deviation_rad):.0f} deg of the use orientations "
                       f"breaks the strategy's rule ({refused} refused)", values)
    if way_refused:
        return Refusal(RefusalCode.NO_TRACKABLE_WAY,
                       f"no presentation within {np.degrees(cfg.max_deviation_rad):.0f} deg of the use orientation at "
                       f"{p_h.round(3).tolist()} can be reached on a trackable way ({way_refused} refused on the way; "
                       f"last: {tally.last_way}; {fails} without IK, {refused} breaking the rule)", values)
    return Refusal(RefusalCode.PRESENT_IK_FAILED,
                   f"no inverse-kinematics solution for a presentation within {np.degrees(cfg.max_deviation_rad):.0f} "
                   f"deg of the use orientation at {p_h.round(3).tolist()} ({fails} tried, {refused} refused; last: "
                   f"{tally.last})", values)

"""The presentation planner's search (:func:`plan_presentation`): over the deviation levels,
the handover locations and the grasps, the IK-feasible candidates ranked by joint distance
from the lift, each checked at the presentation, on the way there and on the retreat
(:mod:`robot_handover.planning.presentation`)."""

from __future__ import annotations

import functools
from dataclasses import replace
from typing import Callable

import numpy as np
from numpy.typing import NDArray

from robot_handover.geometry import angle_between_rotations
from robot_handover.kinematics.ik import DampedLeastSquaresIK
from robot_handover.planning.plans import GraspPlan, PresentationPlan
from robot_handover.planning.presentation.config import PresentationConfig
from robot_handover.planning.presentation.hand_clearance import (
    _hand_on_retract,
    _hand_on_way,
    _handle_geometry,
    gripper_limit_at,
    hand_robot_gap,
    palm_target,
)
from robot_handover.planning.presentation.orientation import _deviation_levels, _hull_and_handle, place_tool
from robot_handover.planning.presentation.robot_geometry import _ABOVE_TABLE, _GRIPPER, _WRIST, body_points
from robot_handover.planning.presentation.waiting_hand import _waiting_hand_on_way
from robot_handover.planning.presentation.way_check import _joint_turn_way, check_way
from robot_handover.planning.presentation.ways import release_and_retract_way, way_kinds, way_name, way_to_presentation
from robot_handover.planning.receiver_hand import default_receiver_body
from robot_handover.tools.model import ToolModel

Array = NDArray[np.float64]


#: Refusals on the way kept in a plan's info (``refused_on_way_reasons``).
_N_REASONS = 6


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
    """The presentation for the first grasp (of ``grasps``) and orientation that works.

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
    cfg = config
    cons = dict(constraints or {})
    z_only = bool(cons.get("z_rotation_only"))
    dq_lim = np.full(6, np.pi) if dq_max is None else np.asarray(dq_max, float)
    p_h = np.asarray(p_world_handover, float)
    if p_world_shoulder is not None:
        reach = float(np.linalg.norm(p_h - p_world_shoulder))
        if reach > max_reach_m:
            return 0, PresentationPlan(False, f"handover location {p_h.round(3).tolist()} is {reach:.2f} m from the "
                                              f"shoulder, beyond the arm's reach of {max_reach_m:.2f} m",
                                       p_world_handover=p_h, strategy=strategy, level=level, failure="unreachable")
    if not grasps:
        return 0, PresentationPlan(False, "no grasp to present from", p_world_handover=p_h, strategy=strategy, level=level)
    R_use = np.asarray(R_world_use, float).reshape(-1, 3, 3)
    H, c_h = _hull_and_handle(tool)
    # The tool-in-gripper transform held during the transport: the grasp's own
    # ``T_tool_tcp`` (a grasp planner that predicts how the tool settles in the pads gives
    # the settled one), which for a rigid grasp is T_world_tool_desk^-1 T_world_ee_grasp.
    T_tool_tcps = [np.asarray(g.T_tool_tcp, float) for g in grasps]
    distinct: list[int] = []
    for gi, T in enumerate(T_tool_tcps):
        if not any(np.linalg.norm(T[:3, 3] - T_tool_tcps[j][:3, 3]) < cfg.distinct_grasp_m
                   and angle_between_rotations(T[:3, :3], T_tool_tcps[j][:3, :3]) < cfg.distinct_grasp_rad
                   for j in distinct):
            distinct.append(gi)
    hg = _handle_geometry(tool) if p_world_palm is not None else None
    p_body = None
    if hg is not None:
        p_body = (np.asarray(p_world_receiver_body, float) if p_world_receiver_body is not None else
                  default_receiver_body(p_world_palm, np.zeros(3) if p_world_base is None else p_world_base,
                                        table_height_m))
    lifts: dict[int, tuple[Array, Array] | None] = {}

    def lift(gi: int):
        if gi not in lifts:
            g = grasps[gi]
            T_l = g.T_world_tcp_grasp.copy()
            T_l[2, 3] += cfg.lift_height_m
            sol = ik.solve(T_l, [q for q in (g.q_grasp,) if q is not None] or None)
            lifts[gi] = (T_l, sol.q) if sol.ok else None
        return lifts[gi]

    refused, way_refused = 0, 0
    cfg_retract = replace(cfg, wrist_singular_rad=cfg.present_wrist_singular_rad)
    # The handover location, then the same raised (see ``handover_raise_m``) within reach.
    locations = [p_h]
    for dz in cfg.handover_raise_m:
        p_up = p_h + np.array([0.0, 0.0, dz])
        if p_world_shoulder is None or float(np.linalg.norm(p_up - p_world_shoulder)) <= max_reach_m:
            locations.append(p_up)
    fails_loc = [0] * len(locations)
    way_reasons: list[str] = []
    last, last_way = "", ""
    held: tuple[int, int, PresentationPlan] | None = None  # (way rank, grasp, plan)
    for dev, level_R in _deviation_levels(R_use, cfg):
        for i_loc, p_loc in enumerate(locations):
            if fails_loc[i_loc] >= cfg.max_ik_failures:
                continue
            options = []
            for k, R in level_R:
                T_tool = place_tool(tool, R, p_loc, table_height_m, cfg, H, c_h)
                for gi in distinct:
                    g = grasps[gi]
                    T_tcp = T_tool @ T_tool_tcps[gi]
                    turn = angle_between_rotations(g.T_world_tcp_grasp[:3, :3], T_tcp[:3, :3])
                    options.append((turn, gi, k, T_tool, T_tcp))
            options.sort(key=lambda o: o[0])
            # Batches of up to n_ranked IK-feasible candidates, in the order of the rotation
            # from the grasp; within a batch the one nearest in joint space is checked first.
            i_opt = 0
            while i_opt < len(options) and fails_loc[i_loc] < cfg.max_ik_failures:
                ranked = []
                while i_opt < len(options) and len(ranked) < cfg.n_ranked and fails_loc[i_loc] < cfg.max_ik_failures:
                    turn, gi, k, T_tool, T_tcp = options[i_opt]
                    i_opt += 1
                    if p_world_base is not None:
                        r = T_tcp[:2, 3] - p_world_base[:2]
                        if np.dot(T_tcp[:2, 2], r) < cfg.min_outward * np.linalg.norm(r):
                            continue
                    if admissible is not None and not admissible(T_tool, T_tcp):
                        refused += 1
                        continue
                    lf = lift(gi)
                    if lf is None:
                        continue
                    g = grasps[gi]
                    seeds = [q for q in (lf[1], g.q_grasp, q_home) if q is not None]
                    sol = ik.solve(T_tcp, seeds or None)
                    if not sol.ok:
                        fails_loc[i_loc] += 1
                        last = (f"residual {sol.pos_err_m * 1000:.1f} mm, {np.degrees(sol.rot_err_rad):.1f} deg at "
                                f"{T_tcp[:3, 3].round(3).tolist()}")
                        continue
                    if abs(sol.q[2]) > cfg.elbow_max_rad or abs(np.sin(sol.q[4])) < np.sin(cfg.present_wrist_singular_rad):
                        way_refused += 1
                        last_way = (f"the presentation's configuration is at the elbow's fold or the wrist's singularity "
                                    f"(q3 {np.degrees(sol.q[2]):.0f}, q5 {np.degrees(sol.q[4]):.0f} deg)")
                        continue
                    low_w = float(body_points(ik, sol.q, _ABOVE_TABLE)[:, 2].min()) - table_height_m
                    if low_w < cfg.present_wrist_above_table_m:
                        way_refused += 1
                        last_way = (f"the wrist would hang {low_w * 1000:.0f} mm above the table at the presentation "
                                    f"(at least {cfg.present_wrist_above_table_m * 1000:.0f} mm)")
                        continue
                    if p_world_palm is not None:
                        pt = palm_target(T_tool, c_h, p_world_palm)
                        dw = np.linalg.norm(body_points(ik, sol.q, _WRIST) - pt, axis=1).min()
                        dg = np.linalg.norm(body_points(ik, sol.q, _GRIPPER) - pt, axis=1).min()
                        if dw < cfg.hand_clear_wrist_m or dg < cfg.hand_clear_gripper_m:
                            way_refused += 1
                            last_way = (f"the receiver's hand would touch the robot (wrist {dw * 1000:.0f} mm, gripper "
                                        f"{dg * 1000:.0f} mm from the palm)")
                            if len(way_reasons) < _N_REASONS:
                                way_reasons.append(f"{np.degrees(dev):.0f} deg/cand {k}/grasp {gi}: {last_way}")
                            continue
                        if hg is not None:
                            gap, near = hand_robot_gap(ik, sol.q, float(grasps[gi].width_m), T_tool, hg, p_world_palm,
                                                       p_body, cfg)
                            if gap < cfg.hand_gap_m:
                                way_refused += 1
                                last_way = (f"the receiver's hand would come {gap * 1000:.0f} mm from {near} (least gap "
                                            f"{cfg.hand_gap_m * 1000:.0f} mm)")
                                if len(way_reasons) < _N_REASONS:
                                    way_reasons.append(f"{np.degrees(dev):.0f} deg/cand {k}/grasp {gi}: {last_way}")
                                continue
                    jd = float(np.max(np.abs(sol.q - lf[1])))
                    ranked.append((jd, turn, gi, k, T_tool, T_tcp, sol.q))
                ranked.sort(key=lambda o: o[0])
                for jd, turn, gi, k, T_tool, T_tcp, q_sol in ranked:
                    T_l, q_l = lift(gi)
                    T_tcp_tool = np.linalg.inv(T_tool_tcps[gi])
                    on_sample = None
                    if hg is not None:
                        on_sample = functools.partial(_hand_on_way, ik, float(grasps[gi].width_m), T_tcp_tool, hg,
                                                      p_world_palm, p_body, cfg)
                    way_check = None
                    if hg is not None:
                        way_check = functools.partial(_waiting_hand_on_way, ik, float(grasps[gi].width_m), q_sol, T_tcp,
                                                      T_tool, hg, p_world_palm, p_body, cfg=cfg, cache={})
                    kinds = way_kinds(z_only, cfg)
                    refusals: list[str] = []
                    for rank, (turn_first, share) in enumerate(kinds):
                        way = way_to_presentation(T_l, T_tcp, turn_first, cfg, share)
                        why_w = "" if way_check is None else way_check(way)
                        if why_w:
                            ok, why_k = False, why_w
                        else:
                            ok, why_k, q_end = check_way(ik, q_l, way, dq_lim, cfg, T_tcp_tool, H, table_height_m,
                                                         admissible_on_way, on_sample)
                        if ok:
                            break
                        refusals.append(f"{way_name(turn_first, share)}: {why_k}")
                    why = "; ".join(refusals)
                    first_refused = refusals[0] if ok and refusals else ""
                    q_turn = None
                    if not ok and cfg.joint_turn:
                        # Neither Cartesian way tracks: turn in joint space above the grasp, then move.
                        okj, whyj, q_endj, q_turn = _joint_turn_way(ik, q_l, T_l, T_tcp, q_sol, dq_lim, cfg, T_tcp_tool, H,
                                                                    table_height_m, admissible_on_way, on_sample,
                                                                    way_check)
                        if okj:
                            ok, q_end, turn_first, share, rank = True, q_endj, True, 1.0, len(kinds)
                        else:
                            q_turn = None
                            why = f"{why}; joint-space turn: {whyj}"
                    if ok and p_world_base is not None:
                        on_retract, lim = None, None
                        if hg is not None:
                            lim = gripper_limit_at(ik, q_end, float(grasps[gi].width_m), T_tool, hg, p_body)
                            on_retract = functools.partial(_hand_on_retract, ik, T_tool, hg, p_body, cfg, lim)
                        if abs(np.sin(q_end[4])) < np.sin(cfg.present_wrist_singular_rad):
                            ok, why_r = False, (f"the wrist arrives {np.degrees(abs(np.arcsin(np.sin(q_end[4])))):.0f} deg "
                                                f"from its singularity")
                        else:
                            ok, why_r, _ = check_way(ik, q_end, release_and_retract_way(
                                T_tcp, T_tool, hg, p_body, lim, float(grasps[gi].width_m), p_world_base, cfg),
                                dq_lim, cfg_retract, table_height_m=table_height_m, sample_check=on_retract)
                        if not ok:
                            why = f"the retreat after the release fails: {why_r}"
                    if not ok:
                        way_refused += 1
                        last_way = why
                        if len(way_reasons) < _N_REASONS:
                            way_reasons.append(f"{np.degrees(dev):.0f} deg/cand {k}/grasp {gi}: {why}")
                        continue
                    info = {"deviation_deg": float(np.degrees(dev)), "candidate": int(k), "grasp_index": int(gi),
                            "ik_failures": int(sum(fails_loc)), "handover_raised_m": float(p_loc[2] - p_h[2]), "refused": refused, "refused_on_way": way_refused,
                            "turn_from_grasp_deg": float(np.degrees(turn)), "joint_distance_rad": jd,
                            "q_lift": q_l, "refused_on_way_reasons": way_reasons}
                    if q_turn is not None:
                        info["q_turn"] = np.asarray(q_turn, float)
                    # The configuration the tracker arrives in (continuous from the lift) is the
                    # one the episode will hold; report it rather than the planning seed's branch.
                    out_cons = dict(cons, z_rotation_only=True) if turn_first else cons
                    info["turn_first"] = bool(turn_first)
                    if not turn_first:
                        info["turn_share"] = float(share)
                    if first_refused:
                        info["first_way_refused"] = first_refused
                    plan = PresentationPlan(True, "", T_world_tool_present=T_tool, T_world_tcp_present=T_tcp,
                                            p_world_handover=p_loc, q_present=q_end, strategy=strategy, level=level,
                                            constraints=out_cons, info=info)
                    if rank == 0 or not cfg.prefer_turn_first:
                        return gi, plan
                    # A way other than the preferred one: kept while the batch's other
                    # candidates (and, for a way that turns over all of it, the other batches
                    # at this deviation and location) are tried for a better one (001 §V-B:
                    # turned away from the person first; a hammer still turning had met the
                    # held-out hand with its gripper).
                    if held is None or rank < held[0]:
                        held = (rank, gi, plan)
                if held is not None and held[0] <= 1:
                    return held[1], held[2]
            if held is not None:
                return held[1], held[2]
        if all(f >= cfg.max_ik_failures for f in fails_loc):
            break
    fails = int(sum(fails_loc))
    if refused and not fails and not way_refused:
        why = (f"every orientation within {np.degrees(cfg.max_deviation_rad):.0f} deg of the use orientations breaks "
               f"the strategy's rule ({refused} refused)")
    elif way_refused:
        why = (f"no presentation within {np.degrees(cfg.max_deviation_rad):.0f} deg of the use orientation at "
               f"{p_h.round(3).tolist()} can be reached on a trackable way ({way_refused} refused on the way; last: "
               f"{last_way}; {fails} without IK, {refused} breaking the rule)")
    else:
        why = (f"no inverse-kinematics solution for a presentation within {np.degrees(cfg.max_deviation_rad):.0f} deg of "
               f"the use orientation at {p_h.round(3).tolist()} ({fails} tried, {refused} refused; last: {last})")
    return 0, PresentationPlan(False, why, p_world_handover=p_h, strategy=strategy, level=level, failure="unreachable")

"""Presentation configuration (paper 000 §II-E) and the handover position (001 §V-B).

The presented orientation of the tool is its start orientation of use,
``R_world_tool_usage = R_world_manipulandum R_manipulandum_tool_usage`` (from the skill,
:func:`robot_handover.skills.usage.skill_for`), so the receiver begins the task with
minimal in-hand adjustment. The tool is held rigidly, so the end-effector pose follows
from the fixed tool-in-gripper transform fixed at the grasp,

    T_world_ee = T_world_tool_present T_tool_ee,   T_tool_ee = T_world_tool_desk^-1 T_world_ee_grasp

(the paper writes the same relation the other way round, ``T_tool.present = T_ee.candidate
T_tool^ee``). Among the orientations the contact-pose class allows (the symmetry
candidates), the planner keeps the IK-feasible one with the smallest rotation from a use
orientation; candidates of equal deviation are ordered by the rotation they need from
the tool's orientation at the grasp (less arm motion). When no exact candidate is
reachable (or admissible, see ``admissible``), rotations of the candidates about the
world axes by growing angles (``deviation_step_rad`` up to ``max_deviation_rad``) are
tried in that order; the paper is silent on this case.

The handover position is where the receiver's hand will hold the tool: the handle
centre goes to the configured handover location or to the point on the base→palm line
at the safety distance (001 §V-B, :func:`robot_handover.planning.handle_first.handover_point`),
raised when needed so that the tool's lowest point clears the table.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np
from numpy.typing import NDArray

from robot_handover.control.ik import DampedLeastSquaresIK
from robot_handover.geometry import R_from_axis_angle, angle_between_rotations, make_T
from robot_handover.planning.plans import GraspPlan, PresentationPlan
from robot_handover.tools.model import ToolModel

Array = NDArray[np.float64]


@dataclass(frozen=True)
class PresentationConfig:
    """Attributes:
    deviation_step_rad: step of the rotations tried away from the use orientations [rad].
    max_deviation_rad: largest rotation from a use orientation accepted [rad]; beyond it
        the presentation is infeasible (the task orientation cannot be offered).
    table_clearance_m: lowest tool point above the table at the presentation [m].
    max_ik_failures: IK attempts that may fail before giving up (each costs ~15 ms).
    min_outward: smallest cosine between the TCP's approach axis (z) and the horizontal
        direction from the robot base to the TCP: a gripper pointing back at the base from
        arm's length is out of the UR5e's workspace, so such poses are skipped before IK.
    """

    deviation_step_rad: float = float(np.deg2rad(15.0))
    max_deviation_rad: float = float(np.deg2rad(60.0))
    table_clearance_m: float = 0.06
    max_ik_failures: int = 24
    min_outward: float = -0.2


def handle_centre_tool(tool: ToolModel) -> Array:
    """Centre (3,) [m, tool frame] of the handle's bounding box (where the receiver's palm
    closes); the tool's bounding-box centre when it has no handle part."""
    hs = tool.parts_with_role("handle")
    V = np.concatenate([np.asarray(p.mesh.vertices) for p in (hs or tool.parts)])
    return 0.5 * (V.min(axis=0) + V.max(axis=0))


def _deviation_levels(R_use: Array, cfg: PresentationConfig):
    """Yield (deviation [rad], [(candidate index, R), ...]): first the exact candidates, then
    their rotations about the world x, y, z axes by growing multiples of the step."""
    yield 0.0, [(k, R) for k, R in enumerate(R_use)]
    n = int(round(cfg.max_deviation_rad / cfg.deviation_step_rad))
    for i in range(1, n + 1):
        a = i * cfg.deviation_step_rad
        level = []
        for k, R in enumerate(R_use):
            for axis in ((0, 0, 1), (1, 0, 0), (0, 1, 0)):
                for sgn in (1.0, -1.0):
                    level.append((k, R_from_axis_angle(axis, sgn * a) @ R))
        yield a, level


def place_tool(tool: ToolModel, R_world_tool: Array, p_world_handover: Array, table_height_m: float,
               cfg: PresentationConfig = PresentationConfig(), hull_tool: Array | None = None,
               c_tool_handle: Array | None = None) -> Array:
    """Tool pose (4, 4) with orientation ``R_world_tool`` and the handle centre at the
    handover location, raised until the lowest point clears the table. ``hull_tool``
    (N, 3) and ``c_tool_handle`` (3,) may be passed precomputed."""
    c = handle_centre_tool(tool) if c_tool_handle is None else c_tool_handle
    H = np.asarray(tool.mesh().convex_hull.vertices) if hull_tool is None else hull_tool
    p = np.asarray(p_world_handover, float) - R_world_tool @ c
    V = H @ R_world_tool.T + p
    low = float(V[:, 2].min())
    floor = table_height_m + cfg.table_clearance_m
    if low < floor:
        p = p + np.array([0.0, 0.0, floor - low])
    return make_T(R_world_tool, p)


def plan_presentation(tool: ToolModel, T_world_tool_desk: Array, grasps: list[GraspPlan], R_world_use: Array,
                      p_world_handover: Array, table_height_m: float, ik: DampedLeastSquaresIK,
                      strategy: str, level: str = "", config: PresentationConfig = PresentationConfig(),
                      admissible: Callable[[Array, Array], bool] | None = None,
                      p_world_shoulder: Array | None = None, max_reach_m: float = 0.85,
                      constraints: dict | None = None, q_home: Array | None = None,
                      p_world_base: Array | None = None) -> tuple[int, PresentationPlan]:
    """The presentation for the first grasp (of ``grasps``) and orientation that works.

    Args:
        T_world_tool_desk: the tool's pose on the table (4, 4).
        grasps: feasible grasps, best first (their ``T_world_tcp_grasp`` fixes ``T_tool_ee``).
        R_world_use: start-of-use orientations (K, 3, 3) allowed by the contact-pose class.
        p_world_handover: where the handle centre goes (3,) [m].
        admissible: optional test ``(T_world_tool_present, T_world_tcp_present) -> bool``
            (e.g. the hazard rule of the ``auto`` strategy).
    Returns:
        (index of the grasp used, the plan). The plan's ``info`` holds the deviation from
        the nearest use orientation (``deviation_deg``) and the candidate used.
    """
    cfg = config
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
    H = np.asarray(tool.mesh().convex_hull.vertices)
    c_h = handle_centre_tool(tool)
    T_tool_tcps = [np.linalg.inv(T_world_tool_desk) @ g.T_world_tcp_grasp for g in grasps]
    fails, refused = 0, 0
    last = ""
    for dev, level_R in _deviation_levels(R_use, cfg):
        options = []
        for k, R in level_R:
            T_tool = place_tool(tool, R, p_h, table_height_m, cfg, H, c_h)
            for gi, g in enumerate(grasps):
                T_tcp = T_tool @ T_tool_tcps[gi]
                turn = angle_between_rotations(g.T_world_tcp_grasp[:3, :3], T_tcp[:3, :3])
                options.append((turn, gi, k, T_tool, T_tcp))
        options.sort(key=lambda o: o[0])
        for turn, gi, k, T_tool, T_tcp in options:
            if p_world_base is not None:
                r = T_tcp[:2, 3] - p_world_base[:2]
                if np.dot(T_tcp[:2, 2], r) < cfg.min_outward * np.linalg.norm(r):
                    continue
            if admissible is not None and not admissible(T_tool, T_tcp):
                refused += 1
                continue
            g = grasps[gi]
            seeds = [q for q in (g.q_grasp, q_home) if q is not None]
            sol = ik.solve(T_tcp, seeds or None)
            if not sol.ok:
                fails += 1
                last = (f"residual {sol.pos_err_m * 1000:.1f} mm, {np.degrees(sol.rot_err_rad):.1f} deg at "
                        f"{T_tcp[:3, 3].round(3).tolist()}")
                if fails >= cfg.max_ik_failures:
                    break
                continue
            info = {"deviation_deg": float(np.degrees(dev)), "candidate": int(k), "grasp_index": int(gi),
                    "ik_failures": fails, "refused": refused, "turn_from_grasp_deg": float(np.degrees(turn))}
            return gi, PresentationPlan(True, "", T_world_tool_present=T_tool, T_world_tcp_present=T_tcp,
                                        p_world_handover=p_h, q_present=sol.q, strategy=strategy, level=level,
                                        constraints=dict(constraints or {}), info=info)
        if fails >= cfg.max_ik_failures:
            break
    if refused and not fails:
        why = (f"every orientation within {np.degrees(cfg.max_deviation_rad):.0f} deg of the use orientations breaks "
               f"the strategy's rule ({refused} refused)")
    else:
        why = (f"no inverse-kinematics solution for a presentation within {np.degrees(cfg.max_deviation_rad):.0f} deg of "
               f"the use orientation at {p_h.round(3).tolist()} ({fails} tried, {refused} refused; last: {last})")
    return 0, PresentationPlan(False, why, p_world_handover=p_h, strategy=strategy, level=level, failure="unreachable")

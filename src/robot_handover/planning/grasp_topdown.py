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

from robot_handover.control.ik import DampedLeastSquaresIK
from robot_handover.geometry import make_T
from robot_handover.planning.plans import GraspPlan
from robot_handover.tools.model import ToolModel

Array = np.ndarray


@dataclass(frozen=True)
class TopDownGraspConfig:
    """Attributes:
    offset_from_handle_m: distance from the handle's end to the grasp centre [m].
    pregrasp_height_m: height of the pre-grasp above the grasp [m].
    tip_clearance_m: finger tip clearance above the table [m].
    tcp_above_tip_m: how far the finger tips reach beyond the TCP once closed on the
        part [m] (2F-85 model: 9.5 mm for parts under 16 mm wide).
    width_margin_m: required free opening beyond the part's width [m].
    """

    offset_from_handle_m: float = 0.045
    pregrasp_height_m: float = 0.10
    tip_clearance_m: float = 0.003
    tcp_above_tip_m: float = 0.0095
    width_margin_m: float = 0.012


def _width_at(tool: ToolModel, x: float, band: float = 0.006) -> tuple[float, float, float, str]:
    """Width across y, top z and bottom z of the tool's non-handle parts near tool-frame
    ``x`` [m], and the part there."""
    best = (np.inf, -np.inf, np.inf, "")
    ys, zs_top, zs_bot, name = [], [], [], ""
    for part in tool.parts:
        if part.role == "handle":
            continue
        V = np.asarray(part.mesh.vertices)
        sl = part.mesh.section(plane_origin=[x, 0, 0], plane_normal=[1, 0, 0])
        if sl is None:
            continue
        P = np.asarray(sl.vertices)
        ys.extend(P[:, 1])
        zs_top.extend(P[:, 2])
        zs_bot.extend(P[:, 2])
        name = part.name
    if not ys:
        return best
    return float(np.ptp(ys)), float(np.max(zs_top)), float(np.min(zs_bot)), name


def plan_topdown_grasp(tool: ToolModel, T_world_tool: Array, table_height_m: float, ik: DampedLeastSquaresIK,
                       max_opening_m: float, config: TopDownGraspConfig = TopDownGraspConfig()) -> GraspPlan:
    """Plan the grasp of ``tool`` lying at ``T_world_tool`` (4, 4)."""
    handles = tool.parts_with_role("handle")
    if not handles:
        return GraspPlan(False, f"tool {tool.name!r} has no handle part", "grasp_infeasible")
    handle_x = np.concatenate([np.asarray(p.mesh.vertices)[:, 0] for p in handles])
    others = [p for p in tool.parts if p.role != "handle"]
    if not others:
        return GraspPlan(False, f"tool {tool.name!r} has only handle parts: no place to grasp away from the handle",
                         "grasp_infeasible")
    rest_x = np.concatenate([np.asarray(p.mesh.vertices)[:, 0] for p in others])
    forward = 1.0 if rest_x.mean() > handle_x.mean() else -1.0
    x_end = handle_x.max() if forward > 0 else handle_x.min()
    x_far = rest_x.max() if forward > 0 else rest_x.min()
    tried = []
    for off in np.arange(config.offset_from_handle_m, abs(x_far - x_end) - 0.005, 0.01):
        x = x_end + forward * off
        width, z_top, z_bot, part = _width_at(tool, x)
        tried.append((round(float(x), 3), round(width, 4)))
        if not part or width + config.width_margin_m > max_opening_m:
            continue
        p_tool = np.array([x, 0.0, 0.5 * (z_top + z_bot)])
        p_world = T_world_tool[:3, :3] @ p_tool + T_world_tool[:3, 3]
        z_min_tcp = table_height_m + config.tip_clearance_m + config.tcp_above_tip_m
        p_world[2] = max(p_world[2], z_min_tcp)
        # TCP: z down, y (closing) across the tool axis, x along it; both signs tried.
        a = T_world_tool[:3, 0].copy()
        a[2] = 0.0
        a /= np.linalg.norm(a)
        for sign in (1.0, -1.0):
            x_tcp = sign * a
            z_tcp = np.array([0.0, 0.0, -1.0])
            y_tcp = np.cross(z_tcp, x_tcp)
            R = np.column_stack([x_tcp, y_tcp, z_tcp])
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
                             info={"offset_from_handle_m": float(off), "sign": sign, "q_pregrasp": sol_pre.q})
    if not tried:
        return GraspPlan(False, f"tool {tool.name!r}: no non-handle section beyond the handle", "grasp_infeasible")
    widths = [w for _, w in tried]
    if min(widths) + config.width_margin_m > max_opening_m:
        return GraspPlan(False, failure="grasp_infeasible", reason=f"tool {tool.name!r} is wider than the gripper's opening ({max_opening_m * 1000:.0f} mm) "
                                f"everywhere beyond the handle (narrowest {min(widths) * 1000:.0f} mm)")
    return GraspPlan(False, failure="ik_failed", reason=f"no inverse-kinematics solution for a top-down grasp of {tool.name!r} "
                            f"at {T_world_tool[:3, 3].round(3).tolist()}")

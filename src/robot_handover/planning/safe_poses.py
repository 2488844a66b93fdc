"""The poses of 001's safe strategy (:class:`~robot_handover.planning.strategies.SafePlanner`):
the family of delivery orientations (handle up, functional end down, tilted away from the
receiver) with its handover location, and the footprint grasp it falls back to where no
grasp across or along the axis holds."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from numpy.typing import NDArray

from robot_handover.geometry import R_from_axis_angle, R_from_two_axes
from robot_handover.planning.grasp_footprint import FootprintGraspConfig, plan_footprint_grasp
from robot_handover.planning.planner import PlanningContext
from robot_handover.planning.plans import GraspPlan
from robot_handover.tools.view import adjusted_tool_view

Array = NDArray[np.float64]


def upright_family(ctx: PlanningContext, up_tool: Array, tilts_rad: tuple[float, ...],
                   below_palm_m: float) -> tuple[Array, Array]:
    """The delivery orientations (K, 3, 3) and the handover location (3,) [m] for the
    tilts ``tilts_rad`` [rad]: the tool-frame direction functional -> handle
    (``up_tool`` (3,)) on world +z, then tilted so that the lower end leans away from
    the receiver (a margin for the hazard angle on the way, where the tool passes the
    palm's height at arm's length), 24 yaws each; the handle centre lowered so that the
    functional centre is ``below_palm_m`` [m] under the palm at the least tilt."""
    L = float(np.linalg.norm(up_tool))
    R0 = _R_axis_to(up_tool / L, np.array([0.0, 0.0, 1.0]))
    yaws = np.deg2rad(np.arange(0.0, 360.0, 15.0))
    p_h = ctx.handover_location().copy()
    palm = np.asarray(ctx.p_world_palm, float)
    u = palm - p_h
    u[2] = 0.0
    u = u / max(np.linalg.norm(u), 1e-9)
    axis = np.cross([0.0, 0.0, 1.0], u)
    R_family = []
    for tilt in tilts_rad:
        R_t = R_from_axis_angle(axis, tilt) if np.linalg.norm(axis) > 1e-9 else np.eye(3)
        if np.dot(R_t @ [0.0, 0.0, -1.0], u) > 0:
            R_t = R_t.T
        R_family += [R_t @ R_from_axis_angle([0, 0, 1], y) @ R0 for y in yaws]
    drop = L * float(np.cos(min(tilts_rad)))
    p_h[2] = min(p_h[2], palm[2] + drop - below_palm_m)
    return np.stack(R_family), p_h


def footprint_grasps(ctx: PlanningContext, why: str, config: FootprintGraspConfig) -> tuple[list[GraspPlan], str]:
    """The footprint grasp of ``ctx.tool`` (closing in any direction on one piece off the
    handle, planned on its adjusted view and returned in the tool frame), as a one-grasp
    list with the reason that names both searches; ([], the reasons) when it refuses too."""
    view, T_tv = adjusted_tool_view(ctx.tool)
    f = plan_footprint_grasp(view, ctx.T_world_tool @ T_tv, ctx.table_height_m, ctx.ik, ctx.kin.gripper_max_opening_m,
                             config)
    if not f.feasible:
        return [], f"{why}; other closing directions: {f.reason}"
    g = replace(f, T_tool_tcp=T_tv @ f.T_tool_tcp)
    return [g], f"{why}; closing {f.info['closing_angle_deg']:+.0f} deg from the lateral axis on {f.part!r}"


def _R_axis_to(a_tool: Array, a_world: Array) -> Array:
    """A rotation mapping the unit tool-frame vector ``a_tool`` onto ``a_world``."""
    B_tool = R_from_two_axes(a_tool, np.array([0.0, 0.0, 1.0]) if abs(a_tool[2]) < 0.9 else np.array([1.0, 0, 0]))
    B_world = R_from_two_axes(a_world, np.array([1.0, 0.0, 0.0]))
    return B_world @ B_tool.T

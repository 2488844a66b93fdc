"""The handle-first planner's grasp: the top-down rule first, the footprint search when it
refuses (layer 5).

Order (each keeps the receiver's handle free):

1. a tool whose parts are all handles gets a shaft beyond the person's end
   (:func:`~robot_handover.planning.grasp_footprint.split_handle_for_grasp`);
2. :func:`~robot_handover.planning.grasp_topdown.plan_topdown_grasp`, across the primary
   axis (unchanged plans for every tool it could grasp before);
3. :func:`~robot_handover.planning.grasp_footprint.plan_footprint_grasp`: other closing
   directions, one piece between the pads (wide heads by a neck or an edge, frames by a
   bar). When both refuse, the plan carries both reasons, and the code ``too_flat`` when
   either refused for that (else ``ik_failed`` when either found no IK solution).
"""

from __future__ import annotations

from dataclasses import replace

from robot_handover.kinematics.ik import DampedLeastSquaresIK
from robot_handover.planning.grasp_footprint import FootprintGraspConfig, plan_footprint_grasp, split_handle_for_grasp
from robot_handover.planning.grasp_topdown import TopDownGraspConfig, plan_topdown_grasp
from robot_handover.planning.plans import GraspPlan
from robot_handover.refusal import Refusal, RefusalCode
from robot_handover.tools.model import ToolModel


def plan_handle_free_grasp(view: ToolModel, T_world_view, table_height_m: float, ik: DampedLeastSquaresIK,
                           max_opening_m: float, topdown: TopDownGraspConfig = TopDownGraspConfig(),
                           footprint: FootprintGraspConfig = FootprintGraspConfig()) -> tuple[GraspPlan, ToolModel]:
    """A grasp of ``view`` (the tool in its adjusted frame) lying at ``T_world_view`` (4, 4),
    and the view it was planned on (with a split handle where step 1 applied)."""
    split = split_handle_for_grasp(view)
    if split is not None:
        view = split
    g = plan_topdown_grasp(view, T_world_view, table_height_m, ik, max_opening_m, topdown)
    if g.feasible:
        return g, view
    f = plan_footprint_grasp(view, T_world_view, table_height_m, ik, max_opening_m, footprint)
    if f.feasible:
        return replace(f, info={**f.info, "topdown_refused": g.reason}), view
    failure = "ik_failed" if "ik_failed" in (g.failure, f.failure) else "grasp_infeasible"
    return GraspPlan(False, failure=failure, info=dict(g.info), refusal=Refusal(
        _combined_code(g, f), f"{g.reason}; other closing directions: {f.reason}")), view


def _combined_code(*refused: GraspPlan) -> RefusalCode:
    """The code of several infeasible plans together: too flat when one is, else no IK
    solution when one is that, else no grasp."""
    codes = {g.refusal.code for g in refused if g.refusal is not None}
    for code in (RefusalCode.TOO_FLAT, RefusalCode.IK_FAILED):
        if code in codes:
            return code
    return RefusalCode.NO_GRASP

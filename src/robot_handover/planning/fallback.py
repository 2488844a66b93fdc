"""A handover planner that tries strategies in order: the task-oriented plan when one can
be presented, else the safety-first one, else the handle-first one.

A task-oriented presentation (000) may have no reachable, trackable way for a given tool
pose and receiver (the use orientation hangs the wrist under the gripper, or the elbow
would fold); the person still needs the tool, so the robot hands it over the safe way (001)
and the receiver turns it in the hand. The plan that is executed names its strategy
(``PresentationPlan.strategy``) and carries the refusals of the ones before it in
``info["fallback_from"]``, so the record says what was given up.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

from robot_handover.planning.planner import HandoverPlanner, PlanningContext
from robot_handover.planning.plans import GraspPlan, PresentationPlan


@dataclass(frozen=True)
class FallbackPlanner:
    """Plans with each of ``planners`` in turn until one is feasible (grasp and presentation);
    the last one's refusal stands when none is.

    Attributes:
        planners: the strategies, most task-oriented first.
        name: the strategy name reported when none plans.
    """

    planners: tuple[HandoverPlanner, ...]
    name: str = "auto-fallback"

    def __post_init__(self) -> None:
        if not self.planners:
            raise ValueError("FallbackPlanner needs at least one planner")

    def plan(self, ctx: PlanningContext) -> tuple[GraspPlan, PresentationPlan]:
        refused: list[dict] = []
        g = pres = None
        for planner in self.planners:
            g, pres = planner.plan(ctx)
            if g.feasible and pres.feasible:
                if refused:
                    pres = replace(pres, info={**pres.info, "fallback_from": refused})
                return g, pres
            bad = g if not g.feasible else pres
            refused.append({"strategy": getattr(pres, "strategy", "") or getattr(planner, "name", ""),
                            "failure": bad.failure, "reason": bad.reason})
        assert g is not None and pres is not None
        return g, pres

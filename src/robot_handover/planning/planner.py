"""The planning seam of an episode: from where the tool and the receiver are to a grasp
and a presentation (layer 5).

A :class:`HandoverPlanner` gets a :class:`PlanningContext` and returns the pair
(:class:`GraspPlan`, :class:`PresentationPlan`); the episode executes them. The
task-oriented, safety-first and typical strategies are planners; the first one,
:class:`HandleFirstPlanner`, grasps away from the handle and offers the handle.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Callable, Protocol

import numpy as np
from numpy.typing import NDArray

from robot_handover.kinematics.ik import DampedLeastSquaresIK
from robot_handover.planning.grasp_handle_free import plan_handle_free_grasp
from robot_handover.planning.grasp_topdown import TopDownGraspConfig
from robot_handover.planning.handle_first import HandoverPointConfig, handover_point, plan_handle_first
from robot_handover.planning.plans import GraspPlan, PresentationPlan
from robot_handover.planning.presentation_refusals import no_grasp_refusal
from robot_handover.planning.receiver_hand import default_receiver_body
from robot_handover.signals import KinematicModel
from robot_handover.tools.model import ToolModel

Array = NDArray[np.float64]


@dataclass(frozen=True)
class PlanningContext:
    """What a planner knows.

    Attributes:
        tool: the tool model. T_world_tool: its located pose (4, 4).
        p_world_palm: the receiver's palm centre (3,) [m].
        p_world_handover: a configured handover location (3,) [m], or None to derive it.
        table_height_m: table top height [m].
        kin: the robot's kinematics; ik: a solver on it.
        task: the receiver's next task (e.g. "screw"), or None when unknown.
        T_world_manipulandum: the manipulandum's pose (4, 4) when known (level III).
        handover: the handover-location rule (001 §V-B).
        p_world_receiver_body: the receiver's upper body (3,) [m], from where the palm
            faces a presented handle (``receiver_hand.palm_orientation``); None: assumed
            behind the palm (``receiver_hand.default_receiver_body``).
        pose_error_bound_m: how far ``T_world_tool`` may misplace the tool along its axis
            [m] (``ToolEstimate.error_bound_m``; 0 for a pose known exactly): the margin the
            grasp keeps from the ends of its feasible interval.
        T_world_tool_equivalents: poses (4, 4) the observation cannot tell from
            ``T_world_tool`` (``ToolEstimate.T_world_tool_equivalents``: the tool's shape
            symmetries), tried by :func:`plan_over_equivalent_poses`.
    """

    tool: ToolModel
    T_world_tool: Array
    p_world_palm: Array
    p_world_handover: Array | None
    table_height_m: float
    kin: KinematicModel
    ik: DampedLeastSquaresIK
    task: str | None = None
    T_world_manipulandum: Array | None = None
    handover: HandoverPointConfig = HandoverPointConfig()
    p_world_receiver_body: Array | None = None
    pose_error_bound_m: float = 0.0
    T_world_tool_equivalents: tuple[Array, ...] = ()

    def receiver_body(self) -> Array:
        """The receiver's upper body (3,) [m]: observed, or assumed behind the palm."""
        if self.p_world_receiver_body is not None:
            return np.asarray(self.p_world_receiver_body, float)
        return default_receiver_body(self.p_world_palm, self.kin.p_world_base, self.table_height_m)

    def handover_location(self) -> Array:
        """The configured handover location or the one on the base→palm line."""
        if self.p_world_handover is not None:
            return np.asarray(self.p_world_handover, float)
        return handover_point(self.kin.p_world_base, self.p_world_palm, self.table_height_m, self.handover)

    def p_world_shoulder(self) -> Array:
        """The UR5e shoulder joint centre (3,) [m] (0.163 m above the base)."""
        return self.kin.p_world_base + np.array([0.0, 0.0, 0.163])


class HandoverPlanner(Protocol):
    def plan(self, ctx: PlanningContext) -> tuple[GraspPlan, PresentationPlan]: ...


def plan_over_equivalent_poses(plan_at: Callable[[PlanningContext], tuple[GraspPlan, PresentationPlan]],
                               ctx: PlanningContext) -> tuple[GraspPlan, PresentationPlan]:
    """``plan_at(ctx)``; where it grasps but cannot present, the same from each pose the
    observation cannot tell from the located one (``ctx.T_world_tool_equivalents``, in
    order) until one plans. A located frame's roll about a symmetric handle is the
    registration's choice, not the tool's: the use orientation presented in another of
    the equivalent frames puts the same surface in the same place. The plan's info names
    the equivalent used (``equivalent_pose``, 1-based) and the located frame's refusal.
    """
    g, p = plan_at(ctx)
    if not g.feasible or p.feasible or p.failure != "unreachable":
        return g, p
    for k, T in enumerate(ctx.T_world_tool_equivalents, start=1):
        g_k, p_k = plan_at(replace(ctx, T_world_tool=np.asarray(T, float), T_world_tool_equivalents=()))
        if g_k.feasible and p_k.feasible:
            return g_k, replace(p_k, info={**p_k.info, "equivalent_pose": k, "located_frame_refused": p.reason})
    return g, p


def handle_centre_and_axis(tool: ToolModel) -> tuple[Array, Array]:
    """Centre of the handle's bounding box and the tool-frame axis (±x) pointing from the
    handle toward the rest of the tool."""
    V = np.concatenate([np.asarray(p.mesh.vertices) for p in tool.parts_with_role("handle")])
    c = 0.5 * (V.min(axis=0) + V.max(axis=0))
    others = np.concatenate([np.asarray(p.mesh.vertices) for p in tool.parts if p.role != "handle"])
    axis = np.array([1.0, 0, 0]) if others[:, 0].mean() > c[0] else np.array([-1.0, 0, 0])
    return c, axis


@dataclass(frozen=True)
class HandleFirstPlanner:
    """Top-down grasp away from the handle; the tool offered horizontal, handle first.

    The rules read the primary axis off the tool frame's x, so they plan on the tool's
    adjusted-frame view (000 §II-D1: x along the longest edge of the minimum bounding
    box); the plans are converted back to the tool's own frame, which for a Workshop
    Tools mesh is the file's frame.
    """

    grasp: TopDownGraspConfig = TopDownGraspConfig()

    def plan(self, ctx: PlanningContext) -> tuple[GraspPlan, PresentationPlan]:
        from dataclasses import replace

        view, T_tool_view = _view(ctx.tool)
        T_world_view = ctx.T_world_tool @ T_tool_view
        g, view = plan_handle_free_grasp(view, T_world_view, ctx.table_height_m, ctx.ik,
                                         ctx.kin.gripper_max_opening_m, self.grasp)
        if not g.feasible:
            return g, PresentationPlan(False, strategy="handle_first", refusal=no_grasp_refusal("no grasp", g.refusal))
        c, axis = handle_centre_and_axis(view)
        pres = plan_handle_first(ctx.handover_location(), ctx.p_world_palm, g.T_tool_tcp, c, axis, ctx.ik, g.q_grasp,
                                 ctx.p_world_shoulder(), ctx.handover.max_reach_m, R_world_tool_now=T_world_view[:3, :3])
        g = replace(g, T_tool_tcp=T_tool_view @ g.T_tool_tcp)
        pres = replace(pres, T_world_tool_present=pres.T_world_tool_present @ np.linalg.inv(T_tool_view))
        return g, pres


_VIEWS: dict[int, tuple[ToolModel, ToolModel, Array]] = {}


def _view(tool: ToolModel) -> tuple[ToolModel, Array]:
    """The adjusted-frame view of ``tool`` and ``T_tool_view`` (cached per tool object)."""
    hit = _VIEWS.get(id(tool))
    if hit is not None and hit[0] is tool:
        return hit[1], hit[2]
    from robot_handover.planning.task_grasp import adjusted_tool_view

    view, T = adjusted_tool_view(tool)
    _VIEWS[id(tool)] = (tool, view, T)
    return view, T

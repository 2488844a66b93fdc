"""Handover strategies: planners implementing :class:`~robot_handover.planning.planner.HandoverPlanner`.

* ``task`` (paper 000): grasp at the contact area's centre projected on the primary
  axis (§II-D, :mod:`task_grasp`), present in the start orientation of use obtained
  through the manipulandum's pose (§II-E, :mod:`presentation`).
* ``auto``: the ``task`` orientation, constrained by the **hazard rule**: when the tool
  has a hazardous part, the direction of that part (handle centre → hazardous part
  centre) must stay at least ``90 deg + hazard_margin_rad`` away from the direction from
  the hazardous part to the receiver's palm at the presentation, and at least
  ``90 deg + hazard_margin_way_rad`` on the whole way there after the tool has been turned
  into its delivery orientation above the grasp point (001 §V-B: the plan carries
  ``z_rotation_only``, so the episode turns the tool in place and then only translates
  it). The handover location is first lowered so that the hazardous part lies below the
  palm (as ``safe`` does); the use orientation is kept when it satisfies the rule,
  otherwise the nearest rotation of it (world-axis rotations by growing steps) that does.
  A tool without a hazardous part is presented exactly as ``task`` does. This is the
  context-dependent choice of 000's taxonomy (task first, safety as a constraint).
* ``safe`` (paper 001): grasp from the affordance keypoints (§IV-D: α from grasp→danger,
  :mod:`keypoint_grasp`), present with the handle up and the functional part down,
  rotating about world Z only on a straight line (§V-B): the PresentationPlan carries
  ``{"z_rotation_only": True, "straight_line": True}`` for the transport.
* ``typical`` (the baseline of 000 Fig. 4): a fixed grasp location (the first section
  45 mm past the handle, :mod:`grasp_topdown`), the handle horizontal toward the receiver.
  Both rules read the primary axis off the tool frame's x, so they plan on the tool's
  adjusted-frame view (:func:`~robot_handover.planning.task_grasp.adjusted_tool_view`;
  a Workshop mesh's frame is the file's) and the plans are mapped back to the tool frame.

Every plan reports the task-oriented level: ``"I"`` designated use of the tool, ``"II"``
improvised use, ``"III"`` the manipulandum's pose decides the presentation (a task whose
goal is defined in the manipulandum frame, with that pose given).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Callable

import numpy as np
from numpy.typing import NDArray

from robot_handover.errors import ConfigError
from robot_handover.planning.grasp_footprint import FootprintGraspConfig
from robot_handover.planning.grasp_topdown import TopDownGraspConfig, plan_topdown_grasp
from robot_handover.planning.handle_first import plan_handle_first
from robot_handover.planning.in_hand import usage_adjustment_deg
from robot_handover.planning.keypoint_grasp import KeypointGraspConfig, keypoint_grasp
from robot_handover.planning.planner import PlanningContext, handle_centre_and_axis, plan_over_equivalent_poses
from robot_handover.planning.plans import GraspPlan, PresentationPlan
from robot_handover.planning.presentation import PresentationConfig, handle_centre_tool, plan_presentation
from robot_handover.planning.presentation_refusals import no_grasp_refusal
from robot_handover.planning.safe_poses import footprint_grasps, upright_family
from robot_handover.planning.task_grasp import (
    AdjustedFrame,
    TaskGraspConfig,
    adjusted_frame,
    adjusted_tool_view,
    plan_along_axis_grasps,
    project_on_primary_axis,
    search_task_grasps,
)
from robot_handover.planning.tool_centres import (
    _centre,
    functional_centre_tool,
    hazard_angle_deg,
    hazard_centre_tool,
    neck_centre_tool,
)
from robot_handover.planning.strategy_names import STRATEGIES
from robot_handover.refusal import Refusal, RefusalCode
from robot_handover.tools.designated import DESIGNATED_TASKS  # noqa: F401  (importable from here as before)
from robot_handover.tools.model import ToolModel

Array = NDArray[np.float64]


def designated_tasks(tool: ToolModel) -> tuple[str, ...]:
    """Tasks the tool is made for (000 §II-B: level I): its ``designated_tasks`` field, set
    where the tool is made (:mod:`robot_handover.tools.designated`); empty when its kind is
    not known."""
    return tool.designated_tasks


def designated_task(tool: ToolModel) -> str | None:
    """The task ``--task designated`` stands for: the first of the tool's designated tasks
    (:func:`designated_tasks`), or None when it has none."""
    tasks = designated_tasks(tool)
    return tasks[0] if tasks else None


def task_level(tool: ToolModel, task: str, goal_frame: str, manipulandum_given: bool) -> str:
    """000's level: III when the manipulandum's pose decides, else I (designated) or II."""
    if goal_frame == "manipulandum" and manipulandum_given:
        return "III"
    return "I" if task in designated_tasks(tool) else "II"


def _fail(strategy: str, level: str, refusal: Refusal,
          failure: str = "grasp_infeasible") -> tuple[GraspPlan, PresentationPlan]:
    """A strategy's refusal before any grasp is planned: the grasp and the presentation
    refused for the same ``refusal`` (their ``reason`` its text), mapped to ``failure``."""
    return (GraspPlan(False, failure=failure, refusal=refusal),
            PresentationPlan(False, strategy=strategy, level=level, failure=failure, refusal=refusal))


def _no_grasp(g: GraspPlan, why: str, strategy: str, level: str) -> PresentationPlan:
    """The presentation of a strategy that found no grasp (``g``, refused for ``why``)."""
    return PresentationPlan(False, strategy=strategy, level=level, failure=g.failure,
                            refusal=no_grasp_refusal(f"no grasp: {why}", g.refusal))


@dataclass(frozen=True, eq=False)
class _PresentationRule:
    """How :class:`TaskOrientedPlanner` presents the task orientation.

    Attributes:
        admissible: test of a presentation pose ``(T_world_tool, T_world_tcp)``, or None (any).
        on_way: test of a tool pose on the way after the turn above the grasp, or None (any).
        constraints: the transport constraints the plan carries.
        p_world_handover: the handover location (3,) [m].
        description: the rule as reported in the plan's info.
    """

    admissible: Callable[[Array, Array], bool] | None
    on_way: Callable[[Array], bool] | None
    constraints: dict
    p_world_handover: Array
    description: str


@dataclass(frozen=True)
class TaskOrientedPlanner:
    """Paper 000's task-oriented handover (strategy ``task``; ``auto`` adds the hazard rule).

    Attributes:
        grasp: grasp checks and geometry. presentation: orientation search.
        T_world_manipulandum: the manipulandum pose used when the context has none (a
            scenario's configured prop), as a 4x4 nested tuple, or None.
        hazard_rule: apply the ``auto`` hazard rule.
        hazard_margin_rad: margin beyond 90 deg of the hazard rule at the presentation [rad].
        hazard_margin_way_rad: margin beyond 90 deg kept on the way to it, after the
            re-orientation above the grasp point [rad] (against the resting palm).
        below_palm_m: with the hazard rule, the handover location is lowered (as in
            ``safe``) so that the hazardous part's centre is this far below the palm when the
            use orientation has the handle above it [m]: the part then points away from the
            hand without turning the tool from its use orientation.
        name: the strategy name reported in the plans.
    """

    grasp: TaskGraspConfig = TaskGraspConfig()
    presentation: PresentationConfig = PresentationConfig()
    T_world_manipulandum: tuple | None = None
    hazard_rule: bool = False
    hazard_margin_rad: float = float(np.deg2rad(10.0))
    hazard_margin_way_rad: float = float(np.deg2rad(5.0))
    below_palm_m: float = 0.03
    name: str = "task"

    def plan(self, ctx: PlanningContext) -> tuple[GraspPlan, PresentationPlan]:
        """The plan from the located pose, else from a pose the observation cannot tell from
        it (:func:`~robot_handover.planning.planner.plan_over_equivalent_poses`)."""
        return plan_over_equivalent_poses(self._plan_at, ctx)

    def _plan_at(self, ctx: PlanningContext) -> tuple[GraspPlan, PresentationPlan]:
        from robot_handover.skills.usage import skill_for

        if ctx.task is None:
            return _fail(self.name, "", Refusal(RefusalCode.NO_TASK,
                                                "the task-oriented strategy needs the receiver's task (none given)"))
        T_m = ctx.T_world_manipulandum
        if T_m is None and self.T_world_manipulandum is not None:
            T_m = np.asarray(self.T_world_manipulandum, float)
        try:
            usage = skill_for(ctx.task, ctx.tool, T_m)
        except (KeyError, FileNotFoundError, ValueError) as e:
            msg = e.args[0] if e.args else str(e)
            return _fail(self.name, "", Refusal(RefusalCode.NO_SKILL, f"no usable skill for task {ctx.task!r} with "
                                                                      f"tool {ctx.tool.name!r}: {msg}"))
        level = task_level(ctx.tool, ctx.task, usage.goal_frame, T_m is not None)
        grasps, why, g = search_task_grasps(ctx.tool, ctx.T_world_tool, usage.contact_center_tool,
                                            ctx.table_height_m, ctx.ik, ctx.kin.gripper_max_opening_m, self.grasp,
                                            max_positions=2, margin_m=ctx.pose_error_bound_m)
        if not grasps:
            return g, _no_grasp(g, why, self.name, level)
        rule = self._presentation_rule(ctx, usage)
        gi, pres, twin = self._present_use_or_twins(ctx, grasps, usage, level, rule)
        return grasps[gi], self._described(ctx, usage, pres, rule.description, why, twin)

    def _presentation_rule(self, ctx: PlanningContext, usage) -> _PresentationRule:
        """The task orientation as it is, or with the hazard rule (module docstring) when it
        applies: its tests, the transport constraints and the lowered handover location."""
        p_h = ctx.handover_location()
        palm = np.asarray(ctx.p_world_palm, float)
        if not (self.hazard_rule and hazard_centre_tool(ctx.tool) is not None):
            description = "task orientation (no hazardous part)" if self.hazard_rule else "task orientation"
            return _PresentationRule(None, None, {}, p_h, description)
        limit = 90.0 + float(np.degrees(self.hazard_margin_rad))
        limit_way = 90.0 + float(np.degrees(self.hazard_margin_way_rad))
        admissible = lambda T_tool, T_tcp: hazard_angle_deg(ctx.tool, T_tool, palm) >= limit  # noqa: E731
        on_way = lambda T_tool: hazard_angle_deg(ctx.tool, T_tool, palm) >= limit_way  # noqa: E731
        # 001 §V-B: the delivery orientation is taken above the grasp point and kept on the
        # way (rotation about world z only), so the rule holds during the whole approach.
        constraints = {"z_rotation_only": True, "straight_line": True}
        p_h = _below_palm_handover(ctx.tool, usage.R_world_tool_candidates[0], p_h, palm, self.below_palm_m)
        description = (f"task orientation with the hazardous part >= {limit:.0f} deg from the palm direction at the "
                       f"presentation and >= {limit_way:.0f} deg on the way after the turn above the grasp")
        return _PresentationRule(admissible, on_way, constraints, p_h, description)

    def _present(self, ctx: PlanningContext, grasps: list[GraspPlan], R_use: Array, level: str,
                 rule: _PresentationRule) -> tuple[int, PresentationPlan]:
        """:func:`plan_presentation` of the orientations ``R_use`` (K, 3, 3) under ``rule``."""
        return plan_presentation(ctx.tool, ctx.T_world_tool, grasps, R_use,
                                 rule.p_world_handover, ctx.table_height_m, ctx.ik, self.name, level,
                                 self.presentation, rule.admissible, ctx.p_world_shoulder(), ctx.handover.max_reach_m,
                                 constraints=rule.constraints, q_home=ctx.kin.q_home, p_world_base=ctx.kin.p_world_base,
                                 admissible_on_way=rule.on_way, dq_max=ctx.kin.dq_max, p_world_palm=ctx.p_world_palm,
                                 p_world_receiver_body=ctx.receiver_body())

    def _present_use_or_twins(self, ctx: PlanningContext, grasps: list[GraspPlan], usage, level: str,
                              rule: _PresentationRule) -> tuple[int, PresentationPlan, bool]:
        """The presentation of the learned orientations, else of their mirror twins; the grasp's
        index, the plan, and whether the twins were presented."""
        gi, pres = self._present(ctx, grasps, usage.R_world_tool_candidates, level, rule)
        if pres.feasible or pres.failure != "unreachable" or usage.R_world_tool_twins is None:
            return gi, pres, False
        # The learned orientations cannot be presented: their mirror twins (the tool
        # turned half a turn about its axis) do the same task with this tool.
        gi_t, pres_t = self._present(ctx, grasps, usage.R_world_tool_twins, level, rule)
        if pres_t.feasible:
            return gi_t, pres_t, True
        pres = _with_info(PresentationPlan(False, f"{pres.reason}; its mirror twins: {pres_t.reason}",
                                           p_world_handover=pres.p_world_handover, strategy=pres.strategy,
                                           level=pres.level, failure=pres.failure, refusal=pres.refusal),
                          dict(pres.info))
        return gi, pres, False

    def _described(self, ctx: PlanningContext, usage, pres: PresentationPlan, rule: str, why: str,
                   twin: bool) -> PresentationPlan:
        """``pres`` with the task, the skill, the rule and the grasp's fallback in its info, and
        when feasible the in-hand adjustment and the hazard angle at the presentation."""
        info = dict(pres.info)
        info.update(task=ctx.task, goal_frame=usage.goal_frame, alignment=usage.alignment, fitness=usage.fitness,
                    rule=rule, grasp_fallback=why, p_tool_contact=usage.contact_center_tool.tolist(),
                    mirror_twin=twin, mirror_twin_reason=usage.twin_reason)
        if pres.feasible:
            info["in_hand_adjustment_deg"] = usage_adjustment_deg(usage, pres.T_world_tool_present[:3, :3])
            info["hazard_angle_deg"] = hazard_angle_deg(ctx.tool, pres.T_world_tool_present, ctx.p_world_palm)
        return _with_info(pres, info)


def _with_info(pres: PresentationPlan, info: dict) -> PresentationPlan:
    """``pres`` with ``info`` as its info (its reason and refusal kept)."""
    return PresentationPlan(pres.feasible, pres.reason, pres.T_world_tool_present, pres.T_world_tcp_present,
                            pres.p_world_handover, pres.q_present, pres.strategy, pres.level, pres.constraints,
                            pres.failure, info, pres.refusal)


def _level_if_known(ctx: PlanningContext, T_m) -> str:
    if ctx.T_world_manipulandum is not None:
        T_m = ctx.T_world_manipulandum
    if ctx.task is None:
        return ""
    try:
        from robot_handover.skills.tasks import get_task

        spec = get_task(ctx.task)
    except KeyError:
        return ""
    return task_level(ctx.tool, ctx.task, spec.default_goal_frame, T_m is not None)


@dataclass(frozen=True)
class SafePlanner:
    """Paper 001's safety-first handover (strategy ``safe``).

    Keypoints from the tool model: handle = handle centre, danger = the hazardous (else
    functional) part's centre, grasp = the centre of the parts between them (the
    "other" parts: shaft, neck), else (a tool with only a handle and a functional part,
    e.g. parts inferred from a bare mesh) the functional part's section nearest the handle
    (``neck_centre_tool``: 001 grasps between handle and danger, and with the functional
    centre as the grasp point the grasp would sit on the danger keypoint and α would be
    undefined). The grasp point is
    checked like the task grasp (off the handle, width, approach, IK; same fallback);
    its orientation is the 001 angle α (the task grasp's orientation closest to it).
    Presentation: handle up, functional part down, yaw free (24 yaws, the one needing
    the least rotation first), the handle centre at the handover location lowered so
    that the functional centre is ``below_palm_m`` under the palm when the arm allows.

    Attributes:
        grasp: grasp checks. keypoint: 001 grasp parameters. presentation: search settings.
        below_palm_m: functional centre below the palm height at the presentation [m].
        hazard_margin_way_rad: margin beyond 90 deg of the hazard angle kept on the way
            after the re-orientation above the grasp point [rad].
        tilts_rad: tilts of the upright delivery pose, lower end away from the receiver
            [rad] (001 keeps the handle up; the paper's robot presents at the person's
            height, where an upright tool points its danger straight down, away from the
            hand; at arm's length the hand is level with the tool, so a slight lean keeps
            the angle above 90 deg with a margin).
        lean_tilts_rad: tilts tried only when no upright one works [rad]: a tool too long
            to stand at the handover height (a 48 cm hacksaw upright reaches the table) is
            leaned further, its functional end still down and away from the hand (001
            §V-B: "this pose can be set arbitrarily by using the object's box model"; the
            hazard angle is kept on the way as for the upright ones). Empty: upright only.
        footprint_fallback: where no grasp across or along the axis holds, a grasp closing in
            another direction on one piece of the tool off the handle
            (:func:`planning.grasp_footprint.plan_footprint_grasp`: the Workshop allen key's
            short arm, shorter than the pads beyond the handle), presented like the others.
        footprint: its settings (the fingers' footprint 20 mm from the handle, as for the
            handle-first planner). At 8 mm the Workshop C-clamp is grasped by its screw end
            beyond the frame, 94 mm from its centre of mass, and slipped out of the pads in
            the lift or the carry at the 111 N the hold rule asks (seeds 0 and 1): refused
            at 20 mm instead.
        T_world_manipulandum: reported for the level only (the safe pose ignores the task).
        neck_slab_m: length along the handle → danger direction of the functional part's
            section nearest the handle whose centre is the grasp keypoint when the tool has
            no "other" part [m] (10 mm: the shaft right beyond the handle; a Workshop
            hammer's head starts 15 mm beyond its inferred handle, and a longer section
            would pull the centre off the shaft).
    """

    grasp: TaskGraspConfig = TaskGraspConfig()
    keypoint: KeypointGraspConfig = KeypointGraspConfig()
    presentation: PresentationConfig = PresentationConfig(max_deviation_rad=0.0)
    below_palm_m: float = 0.03
    hazard_margin_way_rad: float = float(np.deg2rad(5.0))
    tilts_rad: tuple[float, ...] = (0.0, float(np.deg2rad(15.0)), float(np.deg2rad(30.0)))
    lean_tilts_rad: tuple[float, ...] = tuple(float(np.deg2rad(a)) for a in (45.0, 60.0, 75.0))
    footprint_fallback: bool = True
    footprint: FootprintGraspConfig = FootprintGraspConfig()
    T_world_manipulandum: tuple | None = None
    neck_slab_m: float = 0.01
    name: str = "safe"

    def __post_init__(self) -> None:
        if not self.tilts_rad:
            raise ConfigError("SafePlanner.tilts_rad=() must name at least one tilt [rad] (0.0: upright)")

    def plan(self, ctx: PlanningContext) -> tuple[GraspPlan, PresentationPlan]:
        tool = ctx.tool
        level = _level_if_known(ctx, self.T_world_manipulandum)
        if not tool.parts_with_role("handle"):
            return _fail(self.name, level, Refusal(RefusalCode.NO_HANDLE, f"tool {tool.name!r} has no handle part: the "
                                                                          "safe pose needs handle and danger"))
        others = tool.parts_with_role("other")
        p_danger_tool = functional_centre_tool(tool)
        R, t = ctx.T_world_tool[:3, :3], ctx.T_world_tool[:3, 3]
        try:
            p_grasp_tool = _centre(others) if others else neck_centre_tool(tool, self.neck_slab_m)
            kg = keypoint_grasp(R @ p_grasp_tool + t, R @ p_danger_tool + t, ctx.table_height_m, self.keypoint)
        except ValueError as e:
            return _fail(self.name, level, Refusal(RefusalCode.NO_KEYPOINT_GRASP, str(e)))
        grasps, why, g = search_task_grasps(tool, ctx.T_world_tool, p_grasp_tool, ctx.table_height_m, ctx.ik,
                                            min(ctx.kin.gripper_max_opening_m, kg.beta_m), self.grasp,
                                            max_positions=2, margin_m=ctx.pose_error_bound_m)
        if not grasps and self.footprint_fallback:
            grasps, why = footprint_grasps(ctx, why, self.footprint)
        if not grasps:
            return g, _no_grasp(g, why, self.name, level)
        x_alpha = kg.T_world_tcp[:3, 0]
        grasps.sort(key=lambda g: -float(np.dot(g.T_world_tcp_grasp[:3, 0], x_alpha)))
        c_h = handle_centre_tool(tool)
        palm = np.asarray(ctx.p_world_palm, float)
        for tilts in (self.tilts_rad, self.lean_tilts_rad) if self.lean_tilts_rad else (self.tilts_rad,):
            R_family, p_h = upright_family(ctx, c_h - p_danger_tool, tilts, self.below_palm_m)
            gi, pres = plan_presentation(
                tool, ctx.T_world_tool, grasps, R_family, p_h, ctx.table_height_m, ctx.ik, self.name, level,
                self.presentation, None, ctx.p_world_shoulder(), ctx.handover.max_reach_m,
                constraints={"z_rotation_only": True, "straight_line": True}, q_home=ctx.kin.q_home,
                p_world_base=ctx.kin.p_world_base,
                admissible_on_way=lambda T_tool: hazard_angle_deg(tool, T_tool, palm) >= 90.0
                + float(np.degrees(self.hazard_margin_way_rad)), dq_max=ctx.kin.dq_max, p_world_palm=ctx.p_world_palm,
                p_world_receiver_body=ctx.receiver_body())
            if pres.feasible:
                pres = _with_info(pres, dict(pres.info, tilts_deg=[round(float(np.degrees(t)), 1) for t in tilts]))
                break
        info = dict(pres.info, alpha_rad=kg.alpha_rad, beta_m=kg.beta_m, grasp_fallback=why,
                    rule="handle up, functional part down, rotation about world Z only")
        if pres.feasible:
            info["hazard_angle_deg"] = hazard_angle_deg(tool, pres.T_world_tool_present, palm)
        return grasps[gi], _with_info(pres, info)


def _below_palm_handover(tool: ToolModel, R_world_tool: Array, p_world_handover: Array, p_world_palm: Array,
                         below_palm_m: float) -> Array:
    """The handover location lowered so that, at orientation ``R_world_tool``, the
    functional (hazardous) centre lies ``below_palm_m`` under the palm when the handle is
    above it; unchanged otherwise."""
    d = R_world_tool @ (handle_centre_tool(tool) - functional_centre_tool(tool))
    p = np.asarray(p_world_handover, float).copy()
    if d[2] > 0:
        p[2] = min(p[2], float(p_world_palm[2]) + float(d[2]) - below_palm_m)
    return p


@dataclass(frozen=True)
class TypicalPlanner:
    """The typical handover of prior work (000 Fig. 4): the same grasp location on every
    tool (the first section ``offset_from_handle_m`` past the handle) and the handle
    horizontal toward the receiver. A tool too flat to close on across its axis there (a
    spoon's bowl) is closed on along the axis at the block nearest that location (the
    along-axis grasp the task strategies fall back to), so that the baseline is compared on
    the same tools rather than failing on them."""

    grasp: TopDownGraspConfig = TopDownGraspConfig()
    T_world_manipulandum: tuple | None = None
    name: str = "typical"

    def plan(self, ctx: PlanningContext) -> tuple[GraspPlan, PresentationPlan]:
        level = _level_if_known(ctx, self.T_world_manipulandum)
        # grasp_topdown and handle_first read the primary axis off the tool frame's x: give
        # them the tool in its adjusted frame (a Workshop mesh's frame is the file's).
        try:
            frame = adjusted_frame(ctx.tool, ctx.T_world_tool)
        except ValueError as e:  # the tool stands: 000's top-down grasp needs it lying down
            return _fail(self.name, level, Refusal(RefusalCode.STANDS, str(e)))
        view, T_tv = adjusted_tool_view(ctx.tool)
        T_vt = np.linalg.inv(T_tv)
        T_world_view = ctx.T_world_tool @ T_tv
        g = plan_topdown_grasp(view, T_world_view, ctx.table_height_m, ctx.ik,
                               ctx.kin.gripper_max_opening_m, self.grasp)
        rule = "fixed grasp location, handle horizontal toward the receiver"
        if g.feasible:
            g = replace(g, T_tool_tcp=T_tv @ g.T_tool_tcp)
        elif g.refusal is not None and g.refusal.code is RefusalCode.TOO_FLAT:
            # A tool too flat to close on across its axis (a spoon's bowl) is closed on along
            # it, at the block nearest the same fixed location (the task strategies'
            # fallback, ``plan_along_axis_grasps``): the baseline keeps its grasp rule's
            # location and presentation, and needs a grasp that holds.
            g_along = self._along_axis_grasp(ctx, view, T_world_view, frame)
            if g_along is None:
                return g, _no_grasp(g, g.reason, self.name, level)
            g = g_along
            rule += " (closed along the axis: too flat across it)"
        else:
            return g, _no_grasp(g, g.reason, self.name, level)
        c, axis = handle_centre_and_axis(view)
        p = plan_handle_first(ctx.handover_location(), ctx.p_world_palm, T_vt @ g.T_tool_tcp, c, axis, ctx.ik,
                              g.q_grasp, ctx.p_world_shoulder(), ctx.handover.max_reach_m)
        info = dict(p.info, rule=rule)
        T_tool_present = p.T_world_tool_present @ T_vt
        if p.feasible:
            info["hazard_angle_deg"] = hazard_angle_deg(ctx.tool, T_tool_present, ctx.p_world_palm)
        return g, PresentationPlan(p.feasible, p.reason, T_tool_present, p.T_world_tcp_present,
                                   p.p_world_handover, p.q_present, self.name, level, {}, p.failure, info, p.refusal)

    def _along_axis_grasp(self, ctx: PlanningContext, view: ToolModel, T_world_view: NDArray[np.float64],
                          frame: AdjustedFrame) -> GraspPlan | None:
        """The along-axis grasp nearest the rule's location (``offset_from_handle_m`` past
        the handle's end on the primary axis), in the tool frame, or None."""
        handle_x = np.concatenate([np.asarray(p.mesh.vertices)[:, 0] for p in view.parts_with_role("handle")])
        rest_x = np.concatenate([np.asarray(p.mesh.vertices)[:, 0] for p in view.parts if p.role != "handle"])
        forward = 1.0 if rest_x.mean() > handle_x.mean() else -1.0
        x_end = handle_x.max() if forward > 0 else handle_x.min()
        p_view = np.array([x_end + forward * self.grasp.offset_from_handle_m, 0.0, 0.0, 1.0])
        s0 = project_on_primary_axis(frame, (T_world_view @ p_view)[:3])
        plans, _ = plan_along_axis_grasps(ctx.tool, frame, s0, ctx.table_height_m, ctx.ik,
                                          ctx.kin.gripper_max_opening_m, ctx.T_world_tool)
        return plans[0] if plans else None


#: Strategy name -> planner made with the manipulandum pose (a 4x4 nested tuple or None).
_MAKERS: dict[str, Callable[[tuple | None], object]] = {
    "task": lambda Tm: TaskOrientedPlanner(T_world_manipulandum=Tm),
    "auto": lambda Tm: TaskOrientedPlanner(T_world_manipulandum=Tm, hazard_rule=True, name="auto"),
    "safe": lambda Tm: SafePlanner(T_world_manipulandum=Tm),
    "typical": lambda Tm: TypicalPlanner(T_world_manipulandum=Tm),
}
if tuple(_MAKERS) != STRATEGIES:
    raise ImportError(f"the planners {tuple(_MAKERS)} and strategy_names.STRATEGIES {STRATEGIES} differ")


def make_strategy(name: str, T_world_manipulandum: Array | None = None):
    """The planner of strategy ``name`` (one of :data:`STRATEGIES`: "task", "auto", "safe", "typical")."""
    Tm = None if T_world_manipulandum is None else tuple(map(tuple, np.asarray(T_world_manipulandum, float)))
    if name not in _MAKERS:
        raise KeyError(f"unknown strategy {name!r}; known: {', '.join(sorted(_MAKERS))}")
    return _MAKERS[name](Tm)


__all__ = ["TaskOrientedPlanner", "SafePlanner", "TypicalPlanner", "make_strategy", "STRATEGIES", "hazard_angle_deg",
           "task_level", "designated_tasks", "designated_task"]

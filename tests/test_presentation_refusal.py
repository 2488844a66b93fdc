"""Typed refusals of the presentation plans (:class:`~robot_handover.planning.plans.PresentationPlan`'s
``refusal``): each way a presentation fails has its code, the reason text is derived from it, and a
feasible plan has none."""

from __future__ import annotations

import numpy as np
import pytest

from robot_handover.planning.plans import PresentationPlan
from robot_handover.refusal import Refusal, RefusalCode

TABLE = 0.75
#: The cell's resting palm of the receiver [m] (``plan_report.NOMINAL_PALM_M``).
PALM = (0.5, 0.72, 0.92)


@pytest.fixture(scope="module")
def kin_ik():
    from robot_handover.kinematics.ik import DampedLeastSquaresIK
    from robot_handover.robot.description import RobotMount, kinematic_model

    kin = kinematic_model(RobotMount((0.0, 0.0, TABLE)))
    return kin, DampedLeastSquaresIK(kin)


def _ctx(kin_ik, name: str, task: str | None, palm=PALM, handover=None):
    """The planning context of ``handover plan``: the tool at the cell's rest, the palm (3,) [m]
    and a configured handover location (3,) [m] or None."""
    from robot_handover.eval.plan_report import rest_pose
    from robot_handover.planning.planner import PlanningContext
    from robot_handover.tools import get_tool

    kin, ik = kin_ik
    tool = get_tool(name)
    return PlanningContext(tool, rest_pose(tool, TABLE), np.asarray(palm, float),
                           None if handover is None else np.asarray(handover, float), TABLE, kin, ik, task)


def _plan(kin_ik, strategy: str, name: str, task: str | None, **kw):
    from robot_handover.planning.strategies import make_strategy

    return make_strategy(strategy).plan(_ctx(kin_ik, name, task, **kw))


def test_a_presentation_plan_derives_its_reason_from_the_refusal() -> None:
    r = Refusal(RefusalCode.OUT_OF_REACH, "handover location [1.0, 1.0, 1.0] is 1.30 m from the shoulder")
    assert PresentationPlan(False, refusal=r).reason == str(r) == r.detail
    # A combined text given explicitly is kept (the mirror twins' refusal appended).
    assert PresentationPlan(False, "a; its mirror twins: b", refusal=r).reason == "a; its mirror twins: b"
    assert PresentationPlan(True).refusal is None and PresentationPlan(True).reason == ""
    assert PresentationPlan(False, "untyped").refusal is None  # a text alone still reads as before


def test_a_palm_out_of_reach_is_refused_out_of_reach_by_every_strategy(kin_ik) -> None:
    for strategy in ("task", "safe", "typical", "auto"):
        g, p = _plan(kin_ik, strategy, "screwdriver", "screw", palm=(3.0, 3.0, 1.0))
        assert g.feasible and not p.feasible and p.failure == "unreachable", strategy
        assert p.refusal is not None and p.refusal.code is RefusalCode.OUT_OF_REACH, (strategy, p.reason)
        assert p.reason == ("handover location [2.845, 2.845, 1.03] is 4.02 m from the shoulder, beyond the arm's "
                            "reach of 0.85 m")
        assert p.refusal.values["reach_m"] == pytest.approx(4.02, abs=0.005)


def test_the_handle_first_rule_refuses_reach_and_ik_with_their_codes(kin_ik) -> None:
    from robot_handover.planning.handle_first import plan_handle_first

    kin, ik = kin_ik
    # The handle centre at the tool origin, its axis along the tool's x; the TCP at the tool.
    far = plan_handle_first(np.array([2.0, 2.0, 1.0]), np.array(PALM), np.eye(4), np.zeros(3), np.array([1.0, 0, 0]),
                            ik, kin.q_home, p_world_shoulder=kin.p_world_base + [0.0, 0.0, 0.163])
    assert not far.feasible and far.refusal.code is RefusalCode.OUT_OF_REACH
    assert far.reason.startswith("handover location [2.0, 2.0, 1.0] is ") and "beyond the arm's reach" in far.reason
    # Within reach but no IK solution: the typical strategy presenting right above the base.
    g, p = _plan(kin_ik, "typical", "screwdriver", "screw", handover=(0.05, 0.1, 0.8))
    assert g.feasible and not p.feasible and p.failure == "unreachable"
    assert p.refusal.code is RefusalCode.PRESENT_IK_FAILED
    assert p.reason.startswith("no inverse-kinematics solution for the presentation at [0.05, 0.1, 0.8] (residual ")


def test_a_handover_location_the_arm_cannot_reach_on_a_trackable_way(kin_ik) -> None:
    g, p = _plan(kin_ik, "task", "screwdriver", "screw", handover=(0.05, 0.1, 0.8))
    assert g.feasible and not p.feasible and p.failure == "unreachable"
    assert p.refusal.code is RefusalCode.NO_TRACKABLE_WAY, p.reason
    assert p.reason.startswith("no presentation within 60 deg of the use orientation at [0.05, 0.1, 0.8] can be "
                               "reached on a trackable way (")
    assert p.refusal.values["way_refused"] > 0


def test_no_ik_solution_for_any_presentation_is_present_ik_failed(kin_ik) -> None:
    g, p = _plan(kin_ik, "task", "hammer", "knock", handover=(0.0, 0.0, 1.6))
    assert g.feasible and not p.feasible
    assert p.refusal.code is RefusalCode.PRESENT_IK_FAILED, p.reason
    assert p.reason.startswith("no inverse-kinematics solution for a presentation within 60 deg of the use "
                               "orientation at [0.0, 0.0, 1.6] (")


def test_the_search_refuses_a_rule_no_orientation_keeps_and_a_request_without_grasps(kin_ik) -> None:
    from robot_handover.planning.presentation import plan_presentation
    from robot_handover.planning.task_grasp import search_task_grasps
    from robot_handover.skills.usage import skill_for

    kin, ik = kin_ik
    ctx = _ctx(kin_ik, "screwdriver", "screw")
    use = skill_for("screw", ctx.tool)
    grasps, _, _ = search_task_grasps(ctx.tool, ctx.T_world_tool, use.contact_center_tool, TABLE, ik,
                                      kin.gripper_max_opening_m, max_positions=2)
    assert grasps
    common = dict(p_world_shoulder=ctx.p_world_shoulder(), q_home=kin.q_home, p_world_base=kin.p_world_base)
    _, p = plan_presentation(ctx.tool, ctx.T_world_tool, grasps, use.R_world_tool_candidates, ctx.handover_location(),
                             TABLE, ik, "task", admissible=lambda T_tool, T_tcp: False, **common)
    assert not p.feasible and p.refusal.code is RefusalCode.BREAKS_RULE
    assert p.reason.startswith("every orientation within 60 deg of the use orientations breaks the strategy's rule (")
    _, p = plan_presentation(ctx.tool, ctx.T_world_tool, [], use.R_world_tool_candidates, ctx.handover_location(),
                             TABLE, ik, "task", **common)
    assert not p.feasible and p.refusal.code is RefusalCode.NO_GRASP and p.reason == "no grasp to present from"


def test_strategies_refuse_a_missing_task_an_unknown_one_and_an_ungraspable_tool(kin_ik) -> None:
    g, p = _plan(kin_ik, "task", "knife", None)
    assert p.refusal.code is g.refusal.code is RefusalCode.NO_TASK
    assert p.reason == g.reason == "the task-oriented strategy needs the receiver's task (none given)"
    g, p = _plan(kin_ik, "auto", "spoon", "juggle")
    assert p.refusal.code is RefusalCode.NO_SKILL and "unknown task 'juggle'" in p.reason
    # The knife lies too flat for the typical grasp: no grasp to present from, the grasp's code kept.
    g, p = _plan(kin_ik, "typical", "knife", "cut")
    assert not g.feasible and p.refusal.code is RefusalCode.NO_GRASP and p.failure == g.failure
    assert p.refusal.values["grasp_code"] == RefusalCode.TOO_FLAT == g.refusal.code
    assert p.reason == f"no grasp: {g.reason}"


def test_a_feasible_presentation_has_no_refusal(kin_ik) -> None:
    for strategy in ("task", "typical"):
        g, p = _plan(kin_ik, strategy, "screwdriver", "screw")
        assert g.feasible and p.feasible and p.refusal is None and p.reason == "", (strategy, p.reason)


def test_a_turn_that_reaches_the_table_at_every_height_is_known_before_the_ways():
    """A 48 cm bar held 5 cm from its top end, turned upright above a grasp 1 cm above the
    table, reaches the table even 12 + 10 cm up (the lift and the highest joint-space turn):
    the candidate is refused before its inverse kinematics and ways; held level, or upright
    with enough height, it is not."""
    import numpy as np

    from robot_handover.geometry import make_T
    from robot_handover.planning.presentation import PresentationConfig
    from robot_handover.planning.presentation.present_checks import turn_reaches_table

    cfg = PresentationConfig()
    table = 0.75
    hull = np.array([[x, y, z] for x in (-0.05, 0.43) for y in (-0.01, 0.01) for z in (-0.01, 0.01)])
    T_tcp_tool = np.eye(4)  # the bar along the TCP's x
    T_lift = make_T(np.diag([1.0, -1.0, -1.0]), [0.5, 0.0, table + 0.01 + cfg.lift_height_m])
    R_upright = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])  # TCP x (the bar) down
    assert turn_reaches_table(T_lift, R_upright, T_tcp_tool, hull, table, cfg)
    assert not turn_reaches_table(T_lift, T_lift[:3, :3], T_tcp_tool, hull, table, cfg)
    T_high = T_lift.copy()
    T_high[2, 3] += 0.40
    assert not turn_reaches_table(T_high, R_upright, T_tcp_tool, hull, table, cfg)

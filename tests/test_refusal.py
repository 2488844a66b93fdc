"""Typed refusals of planners and perception (:mod:`robot_handover.refusal`): the codes,
the reason text derived from them, and consumers that read the code, not the text."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from robot_handover.geometry import R_from_axis_angle, make_T
from robot_handover.refusal import Refusal, RefusalCode

TABLE = 0.75


# ---------------------------------------------------------------- the codes
def test_every_code_is_unique_and_round_trips_through_json() -> None:
    values = [m.value for m in RefusalCode.__members__.values()]  # aliases would show here
    assert len(values) == len(set(values)) == len(RefusalCode)
    text = json.dumps({"codes": list(RefusalCode)})
    back = json.loads(text)["codes"]
    assert back == values
    assert [RefusalCode(v) for v in back] == list(RefusalCode)
    # A code is its tag: a record holding it reads as before.
    assert json.dumps(RefusalCode.TOO_FLAT) == '"too_flat"' and RefusalCode.POSE_AMBIGUOUS == "pose_ambiguous"


def test_perception_constants_are_the_codes() -> None:
    from robot_handover.perception import results

    consts = {k: v for k, v in vars(results).items() if k.startswith("REASON_")}
    assert len(consts) == 10
    for name, value in consts.items():
        assert isinstance(value, RefusalCode) and value.tagged, name
    assert not RefusalCode.TOO_FLAT.tagged and not RefusalCode.IK_FAILED.tagged


def test_reason_text_is_the_tag_and_detail_for_perception_and_the_detail_for_planners() -> None:
    assert str(Refusal(RefusalCode.EMPTY_DEPTH)) == "empty_depth"
    assert str(Refusal(RefusalCode.HAND_STALE, "0.200 s old", {"age_s": 0.2})) == "hand_stale: 0.200 s old"
    assert str(Refusal(RefusalCode.TOO_FLAT, "tool 'x' lies too flat")) == "tool 'x' lies too flat"
    # values inform but do not make two refusals different
    assert Refusal(RefusalCode.TOO_WIDE, "w", {"width_m": 0.1}) == Refusal(RefusalCode.TOO_WIDE, "w")


def test_results_derive_their_reason_from_the_refusal() -> None:
    from robot_handover.perception.locator import ToolEstimate
    from robot_handover.perception.results import REASON_HAND_LOST, HandState, ToolPoseResult
    from robot_handover.planning.plans import GraspPlan

    r = Refusal(RefusalCode.POSE_AMBIGUOUS, "a near-symmetric pose costs only 0.001 more (< 0.01)")
    res = ToolPoseResult(False, refusal=r)
    assert res.reason == "pose_ambiguous: a near-symmetric pose costs only 0.001 more (< 0.01)"
    assert ToolEstimate(False, refusal=r).reason == res.reason
    assert HandState(False, refusal=Refusal(REASON_HAND_LOST)).reason == "hand_lost"
    g = GraspPlan(False, failure="grasp_infeasible", refusal=Refusal(RefusalCode.TOO_FLAT, "too flat"))
    assert g.reason == "too flat" and g.refusal.code is RefusalCode.TOO_FLAT
    # A combined text given explicitly is kept.
    assert GraspPlan(False, "a; b", refusal=Refusal(RefusalCode.TOO_FLAT, "a")).reason == "a; b"
    assert GraspPlan(True).refusal is None and GraspPlan(True).reason == ""


# ---------------------------------------------------------------- perception
def test_registration_gates_refuse_with_codes_and_the_same_text() -> None:
    from robot_handover.perception.registration import RegistrationConfig, _gate_refusal, _GateValues

    cfg = RegistrationConfig()
    good = _GateValues(fitness=0.99, rmse_m=0.5 * cfg.max_rmse_m, free_space_violation=0.0, penetration_m=0.0)
    assert _gate_refusal(good, math.inf, cfg) is None
    amb = _gate_refusal(good, 0.5 * cfg.min_flip_margin, cfg)
    assert amb.code is RefusalCode.POSE_AMBIGUOUS
    assert str(amb) == (f"pose_ambiguous: a near-symmetric pose costs only {0.5 * cfg.min_flip_margin:.3f} more "
                        f"(< {cfg.min_flip_margin})")
    bad = _GateValues(fitness=0.5 * cfg.min_fitness, rmse_m=0.5 * cfg.max_rmse_m, free_space_violation=0.0,
                      penetration_m=0.0)
    unrel = _gate_refusal(bad, 0.0, cfg)
    assert unrel.code is RefusalCode.POSE_UNRELIABLE
    assert str(unrel) == f"pose_unreliable: fitness {0.5 * cfg.min_fitness:.2f} < {cfg.min_fitness}"


def _record(i: int, refusal: Refusal | None, reason: str | None = None):
    """A fabricated scene record refused with ``refusal``, its reason that text unless given."""
    from robot_handover.eval.studies.perception_study import SceneRecord

    nan = float("nan")
    reason = (str(refusal) if refusal else "") if reason is None else reason
    return SceneRecord(tool="hammer", scene=i, ok=refusal is None, reason=reason,
                       trans_err_mm=1.0, rot_err_deg=1.0, fitness=0.9, rmse_mm=1.0, free_space_violation=0.0,
                       t_cloud_ms=nan, t_segmentation_ms=nan, t_registration_ms=nan, t_total_ms=nan,
                       keypoints_ok=True, handle_hit=True, handle_kp_err_mm=1.0, t_keypoints_ms=nan,
                       refusal=refusal)


def test_perception_study_counts_ambiguous_poses_from_the_code() -> None:
    from robot_handover.eval.studies.perception_study import _jsonable, summarise

    amb = Refusal(RefusalCode.POSE_AMBIGUOUS, "a near-symmetric pose costs only 0.001 more (< 0.01)")
    unrel = Refusal(RefusalCode.POSE_UNRELIABLE, "fitness 0.20 < 0.5")
    # The count and the reasons follow the codes, whatever the texts say: scene 3's text is
    # worded without its tag, scene 4's reads like an ambiguity but its code is not one.
    records = [_record(0, None), _record(1, amb), _record(2, unrel), _record(3, amb, "near-symmetric: ambiguous"),
               _record(4, unrel, "pose_ambiguous? fitness 0.20 < 0.5"),
               _record(5, Refusal(RefusalCode.TOUCHING, "cluster 300 mm long, tool 200 mm")),
               _record(6, amb, "")]
    row = summarise(records, "none")
    assert row["ambiguous"] == 3
    assert row["reasons"] == ["pose_ambiguous", "pose_unreliable", "touching_objects"]
    assert all(type(r) is str for r in json.loads(json.dumps(row["reasons"])))
    # results.json keeps the records' fields as they were: no refusal key, the reason text.
    rec = _jsonable(records[1])
    assert "refusal" not in rec and rec["reason"] == str(amb)


# ---------------------------------------------------------------- planners
@pytest.fixture(scope="module")
def kin_ik():
    from robot_handover.kinematics.ik import DampedLeastSquaresIK
    from robot_handover.robot.description import RobotMount, kinematic_model

    kin = kinematic_model(RobotMount((0.0, 0.0, TABLE)))
    return kin, DampedLeastSquaresIK(kin)


def _lying(tool, yaw=np.pi / 2, xy=(0.48, -0.22)):
    zmin = float(tool.bounds_m()[0, 2])
    return make_T(R_from_axis_angle([0, 0, 1], yaw), [xy[0], xy[1], TABLE - zmin])


def test_a_too_flat_tool_is_refused_with_the_code_and_the_reason_as_before(kin_ik) -> None:
    from robot_handover.planning.grasp_topdown import plan_topdown_grasp
    from robot_handover.tools import get_tool
    from robot_handover.tools.view import adjusted_tool_view

    kin, ik = kin_ik
    knife = get_tool("knife")
    view, T_tv = adjusted_tool_view(knife)
    g = plan_topdown_grasp(view, _lying(knife) @ T_tv, TABLE, ik, kin.gripper_max_opening_m)
    assert not g.feasible and g.failure == "grasp_infeasible"
    assert g.refusal is not None and g.refusal.code is RefusalCode.TOO_FLAT
    assert g.reason == ("tool 'knife': where it fits the gripper it lies too flat for a top-down grasp (the pads "
                        "would touch less than 4 mm of its side above the table)")
    assert "too_flat" not in g.info  # the tag lives in the code now


def test_task_grasp_search_refuses_a_too_flat_tool_with_the_code(kin_ik) -> None:
    from robot_handover.planning.task_grasp import plan_task_grasps, search_task_grasps
    from robot_handover.skills.usage import skill_for
    from robot_handover.tools import get_tool

    kin, ik = kin_ik
    knife = get_tool("knife")
    T = _lying(knife)
    c = skill_for("screw", knife).contact_center_tool
    plans, why, refused = search_task_grasps(knife, T, c, TABLE, ik, kin.gripper_max_opening_m)
    assert plans == [] and refused is not None and not refused.feasible
    assert refused.refusal.code is RefusalCode.TOO_FLAT and refused.failure == "grasp_infeasible"
    assert refused.reason == why and why.startswith("tool 'knife' lies too flat for a top-down grasp wherever")
    assert plan_task_grasps(knife, T, c, TABLE, ik, kin.gripper_max_opening_m) == ([], why)


def test_task_grasp_search_out_of_reach_is_an_ik_refusal(kin_ik) -> None:
    from robot_handover.planning.task_grasp import search_task_grasps
    from robot_handover.skills.usage import skill_for
    from robot_handover.tools import get_tool

    kin, ik = kin_ik
    sd = get_tool("screwdriver")
    T = _lying(sd, yaw=0.3, xy=(0.95, -0.6))
    _, why, refused = search_task_grasps(sd, T, skill_for("screw", sd).contact_center_tool, TABLE, ik,
                                         kin.gripper_max_opening_m)
    assert refused.refusal.code is RefusalCode.IK_FAILED and refused.failure == "ik_failed"
    assert why.startswith("no inverse-kinematics solution for a top-down grasp at")

"""``handover plan``: the plan's JSON fields, level III and bad input (feasible false, never a crash)."""

from __future__ import annotations

import json

import numpy as np
import pytest
import trimesh

from robot_handover.cli.main import main
from robot_handover.eval.plan_report import PlanRequest, plan_report, pose_from_text
from robot_handover.sim.task_props import prop_pose


def _run(argv: list[str], capsys) -> tuple[int, dict]:
    rc = main(["plan", *argv, "--json"])
    return rc, json.loads(capsys.readouterr().out)


def test_plan_json_has_the_fields_and_reaches_the_use_orientation(capsys):
    rc, r = _run(["--tool", "stubby_screwdriver", "--task", "screw"], capsys)
    assert rc == 0 and r["feasible"] and r["level"] == "I"
    T_ee = np.asarray(r["grasp"]["T_world_ee"])
    T_tool = np.asarray(r["T_world_tool_on_table"])
    # p_tool_grasp is the grasp TCP expressed in the tool frame.
    p = np.linalg.inv(T_tool) @ T_ee[:, 3]
    np.testing.assert_allclose(p[:3], r["grasp"]["p_tool_grasp"], atol=1e-5)
    # The TCP is top-down at the grasp (000 §II-D), tilted at most 10 deg about the primary
    # axis where a hexagonal shaft lies corners across (the squeeze decides its turn).
    assert T_ee[2, 2] <= -np.cos(np.deg2rad(10.0)) + 1e-6
    # The grasp is off the handle: the receiver's handle point and the grasp are apart.
    assert np.linalg.norm(np.subtract(r["grasp"]["p_tool_grasp"], r["p_tool_handle"])) > 0.02
    pres = r["presentation"]
    # Presentation: tool pose = TCP pose x fixed tool-in-gripper transform.
    T_tool_ee = np.asarray(r["grasp"]["T_tool_ee"])
    np.testing.assert_allclose(np.asarray(pres["T_world_ee"]), np.asarray(pres["T_world_tool"]) @ T_tool_ee, atol=1e-4)
    # A screwdriver for a screw in the table: the functional end points down, handle up.
    assert pres["d_world_functional"][2] < -0.95 and pres["d_world_handle"][2] > 0.95
    assert r["in_hand_adjustment_deg"] == pytest.approx(0.0, abs=1.0)


def test_level_three_turns_the_presentation_with_the_manipulandum():
    a = plan_report(PlanRequest("stubby_screwdriver", "screw", T_world_manipulandum=prop_pose("screw_table", 0.75)))
    b = plan_report(PlanRequest("stubby_screwdriver", "screw", T_world_manipulandum=prop_pose("screw_wall", 0.75)))
    assert a["level"] == b["level"] == "III" and a["feasible"] and b["feasible"]
    fa, fb = np.asarray(a["presentation"]["d_world_functional"]), np.asarray(b["presentation"]["d_world_functional"])
    # Table screw: tip down; wall screw (wall normal -x): tip toward +x, i.e. 90 deg apart, each
    # within the deviation its presentation reports from its use orientation.
    tol_deg = a["info"]["deviation_deg"] + b["info"]["deviation_deg"] + 0.5
    assert np.degrees(np.arccos(np.clip(fa @ fb, -1, 1))) == pytest.approx(90.0, abs=tol_deg)
    assert fb[0] > 0.8


def test_unknown_task_is_infeasible_with_the_reason(capsys):
    rc, r = _run(["--tool", "spoon", "--task", "fly"], capsys)
    assert rc == 1 and not r["feasible"] and "fly" in r["reason"] and "stir" in r["reason"]


def test_unreachable_presentation_is_infeasible(capsys):
    rc, r = _run(["--tool", "stubby_screwdriver", "--task", "screw", "--palm", "3 3 1"], capsys)
    assert rc == 1 and not r["feasible"] and r["failure"] == "unreachable" and "reach" in r["reason"]


def test_too_wide_mesh_everywhere_is_infeasible(tmp_path, capsys):
    path = tmp_path / "slab.stl"
    trimesh.creation.box((0.25, 0.10, 0.03)).export(path)
    # No end of a plain slab looks like a handle: the inference is refused with its reason...
    rc, r = _run(["--tool", str(path), "--task", "push"], capsys)
    assert rc == 1 and not r["feasible"] and "confidence 0.00" in r["reason"] and "--infer-parts" in r["reason"]
    # ...and, confirmed, the slab is too wide for the gripper everywhere.
    rc, r = _run(["--tool", str(path), "--task", "push", "--infer-parts"], capsys)
    assert rc == 1 and not r["feasible"] and "wider than the gripper" in r["reason"] and "100 mm" in r["reason"]
    assert "inferred_parts" in r  # a bare mesh gets parts inferred from its shape


def test_unknown_tool_and_bad_pose_text(capsys):
    rc, r = _run(["--tool", "no_such_tool", "--task", "stir"], capsys)
    assert rc == 1 and "no_such_tool" in r["reason"]
    with pytest.raises(ValueError, match="seven"):
        pose_from_text("1 2 3", "--tool-pose")
    with pytest.raises(ValueError, match="unit length"):
        pose_from_text("0 0 0 2 0 0 0", "--tool-pose")

"""Mirror twins of the start-of-use pose (skills.mirror_twin): measured shape and motion
tests, the twins' geometry, the in-hand metric over them, and the cut with the metal
spoon that only its twin makes presentable."""

from __future__ import annotations

import numpy as np
import pytest

from robot_handover.geometry import angle_between_rotations
from robot_handover.planning.in_hand import usage_adjustment_deg
from robot_handover.skills.mirror_twin import (
    MIRROR_SHAPE_TOL_M,
    T_TWIN,
    effective_motion,
    mirror_error_m,
    twin_allowed,
)
from robot_handover.skills.usage import load_task_skill, skill_for
from robot_handover.tools import get_tool


def test_mirror_error_separates_symmetric_tools_from_a_hammer():
    assert mirror_error_m(get_tool("metal_spoon")) < 0.5 * MIRROR_SHAPE_TOL_M + 0.0003
    assert mirror_error_m(get_tool("stubby_screwdriver")) < MIRROR_SHAPE_TOL_M
    # the claw hammer's head is not mirror-symmetric across its x-z plane
    assert mirror_error_m(get_tool("hammer")) > MIRROR_SHAPE_TOL_M


def test_cut_and_knock_move_in_the_mirror_plane_stir_and_push_do_not():
    spoon = get_tool("metal_spoon")
    got = {}
    for task in ("cut", "knock", "stir", "push", "screw"):
        u = skill_for(task, spoon)
        got[task] = u.T_world_tool_twins is not None
    assert got == {"cut": True, "knock": True, "stir": False, "push": False, "screw": False}
    # the cut's effective motion: strokes along the blade, in its plane
    D, R = effective_motion(load_task_skill("cut"))
    assert D.shape[1] == 3 and R.shape == D.shape
    assert float(np.max(np.linalg.norm(D, axis=1))) > 0.01


def test_twins_are_the_candidates_turned_half_a_turn_about_the_tool_axis():
    u = skill_for("cut", get_tool("metal_spoon"))
    assert u.T_world_tool_twins is not None and u.twin_reason.startswith("mirror-symmetric")
    assert len(u.T_world_tool_twins) == len(u.T_world_tool_candidates) >= 1  # one twin per candidate
    for T, Tt in zip(u.T_world_tool_candidates, u.T_world_tool_twins):
        np.testing.assert_allclose(Tt, T @ T_TWIN, atol=1e-12)
        assert np.isclose(np.degrees(angle_between_rotations(T[:3, :3], Tt[:3, :3])), 180.0)
        # same primary axis in the world, the other two axes reversed
        np.testing.assert_allclose(Tt[:3, 0], T[:3, 0], atol=1e-12)
        np.testing.assert_allclose(Tt[:3, 1:3], -T[:3, 1:3], atol=1e-12)
    # the in-hand adjustment counts the twin as a start of use
    R_twin = u.T_world_tool_twins[0, :3, :3]
    assert usage_adjustment_deg(u, R_twin) == pytest.approx(0.0, abs=1e-6)
    assert usage_adjustment_deg(u, u.T_world_tool_candidates[0, :3, :3]) == pytest.approx(0.0, abs=1e-6)


def test_the_source_tool_gets_no_twins():
    skill = load_task_skill("cut")
    knife = get_tool(skill.source_tool)
    u = skill_for("cut", knife)
    assert u.T_world_tool_twins is None
    assert "source tool" in u.twin_reason
    # the shape test alone would not refuse the knife (a mesh cannot tell edge from spine)
    ok, _ = twin_allowed(skill, knife, np.eye(3))
    assert ok


def test_the_spoon_cut_is_presented_through_its_twin():
    from robot_handover.eval.plan_report import PlanRequest, plan_report

    out = plan_report(PlanRequest(tool="metal_spoon", task="cut", strategy="task"))
    assert out["feasible"], out["reason"]
    assert out["info"]["mirror_twin"] is True
    # within one deviation step (15 deg) of a start-of-use orientation
    assert out["in_hand_adjustment_deg"] <= 15.0 + 1e-6

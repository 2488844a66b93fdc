"""One piece of a section (``planning.task_grasp.piece``): a frame wider than the opening is
grasped by one of its bars when the other bar leaves the fingers room, and refused with the
reason when it does not."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from robot_handover.geometry import R_from_axis_angle, make_T
from robot_handover.planning.task_grasp import TaskGraspConfig, plan_task_grasps
from robot_handover.tools.model import ToolModel, ToolPart

TABLE = 0.75
OPENING = 0.085


def _box(extents, centre) -> trimesh.Trimesh:
    b = trimesh.creation.box(extents)
    b.apply_translation(centre)
    return b


def frame_tool(gap_m: float, bar_m: float = 0.02) -> ToolModel:
    """A bow-saw-like frame lying flat: a 100 mm handle at -x, two ``bar_m`` x 15 mm bars
    along x ``gap_m`` apart (inner faces), joined by a cross bar at +x."""
    half = 0.5 * (gap_m + bar_m)
    outer = 2 * half + bar_m
    parts = (ToolPart("handle", _box([0.10, 0.03, 0.03], [-0.20, 0.0, 0.0]), role="handle"),
             ToolPart("bar_a", _box([0.30, bar_m, 0.015], [0.0, half, -0.0075]), role="other"),
             ToolPart("bar_b", _box([0.30, bar_m, 0.015], [0.0, -half, -0.0075]), role="other"),
             ToolPart("cross", _box([0.02, outer, 0.015], [0.16, 0.0, -0.0075]), role="functional"),
             ToolPart("neck", _box([0.05, outer, 0.015], [-0.125, 0.0, -0.0075]), role="other"))
    return ToolModel(name=f"frame_{gap_m * 1000:.0f}", parts=parts, mass_kg=0.4, com_tool_m=np.array([-0.05, 0.0, 0.0]),
                     inertia_com_kgm2=np.eye(3) * 2e-3)


def _pose(tool: ToolModel) -> np.ndarray:
    zmin = float(tool.bounds_m()[0, 2])
    return make_T(R_from_axis_angle([0, 0, 1], np.pi / 2), [0.48, -0.22, TABLE - zmin])


def test_a_frame_wider_than_the_opening_is_grasped_by_one_bar(ik):
    tool = frame_tool(0.08)
    T = _pose(tool)
    grasps, why = plan_task_grasps(tool, T, np.array([0.05, 0.0, 0.0]), TABLE, ik, OPENING, TaskGraspConfig())
    assert grasps, why
    assert "one piece of the section" in why
    g = grasps[0]
    y0, y1 = g.info["piece_y_m"]
    assert y1 - y0 == pytest.approx(0.020, abs=0.003)
    assert g.width_m == pytest.approx(0.020, abs=0.003)
    assert g.part in ("bar_a", "bar_b")
    # The TCP sits over the bar, off the tool's axis by half the gap plus half the bar.
    T_tool_tcp = g.T_tool_tcp
    assert abs(float(T_tool_tcp[1, 3])) == pytest.approx(0.05, abs=0.004)


def test_bars_too_close_for_a_finger_are_not_grasped_one_at_a_time(ik):
    """35 mm bars 20 mm apart: 90 mm across, wider than the opening, and no room for a
    finger between them (the fingers need 12 mm each beside a piece plus the margin)."""
    tool = frame_tool(0.02, bar_m=0.035)
    T = _pose(tool)
    grasps, why = plan_task_grasps(tool, T, np.array([0.05, 0.0, 0.0]), TABLE, ik, OPENING, TaskGraspConfig())
    assert not grasps
    assert "wider than the gripper's opening" in why

"""The planner's prediction of the receiver's grasp measured against the receiver's palm
(eval/grasp_prediction.py): zero for a palm where the planner expects it, the offsets of a
moved and turned palm, nothing before the receiver grasped."""

from __future__ import annotations

import numpy as np
import pytest

from robot_handover.eval.grasp_prediction import grasp_prediction_metrics, predicted_palm, prediction_errors
from robot_handover.geometry import R_from_axis_angle
from robot_handover.planning import receiver_hand as rh
from robot_handover.sim.cell import ReceiverGraspMoment, SimCell
from robot_handover.tools import get_tool


@pytest.fixture(scope="module")
def cell():
    c = SimCell(get_tool("screwdriver"))
    c.reset(1)
    yield c
    c.close()


def _moment(cell: SimCell, T_world_palm: np.ndarray) -> ReceiverGraspMoment:
    d = cell.data
    return ReceiverGraspMoment(cell.time(), cell.truth_T_world_tool(), T_world_palm, d.geom_xpos.copy(), d.geom_xmat.copy())


def test_the_prediction_is_the_planners_rule_on_the_scene(cell):
    T = cell.truth_T_world_tool()
    h = rh.HandleGeometry.of(cell.tool)
    R = rh.palm_orientation(T, h, cell.p_world_receiver_body)
    T_pred = predicted_palm(_moment(cell, np.eye(4)), cell.model, cell.tool, cell.p_world_receiver_body)
    np.testing.assert_allclose(T_pred[:3, :3], R, atol=1e-12)
    # the robot at home lies far from the handle on the table: no gripper limit
    np.testing.assert_allclose(T_pred[:3, 3], rh.palm_grasp_target(T, h, R), atol=1e-12)


def test_a_moved_and_turned_palm_gives_its_offsets(cell):
    T = cell.truth_T_world_tool()
    h = rh.HandleGeometry.of(cell.tool)
    a = T[:3, :3] @ h.axis
    T_pred = predicted_palm(_moment(cell, np.eye(4)), cell.model, cell.tool, cell.p_world_receiver_body)
    assert prediction_errors(_moment(cell, T_pred), T_pred, cell.tool)["receiver_grasp_prediction_error_m"] == 0.0
    T_true = T_pred.copy()
    across = np.cross(a, T_pred[:3, 2])
    T_true[:3, 3] += 0.006 * a + 0.003 * across
    T_true[:3, :3] = R_from_axis_angle(a, np.radians(4.0)) @ T_pred[:3, :3]
    m = prediction_errors(_moment(cell, T_true), T_pred, cell.tool)
    assert m["receiver_grasp_prediction_error_along_handle_m"] == pytest.approx(0.006, abs=1e-12)
    assert m["receiver_grasp_prediction_error_m"] == pytest.approx(np.hypot(0.006, 0.003), abs=1e-12)
    assert m["receiver_grasp_prediction_error_deg"] == pytest.approx(4.0, abs=1e-6)
    assert m["receiver_grasp_along_handle_m"] - m["planner_grasp_along_handle_m"] == pytest.approx(0.006, abs=1e-12)


def test_nothing_is_measured_before_the_receiver_grasps(cell):
    assert cell.receiver_grasp_moment is None
    assert grasp_prediction_metrics(cell, cell.tool) == {}

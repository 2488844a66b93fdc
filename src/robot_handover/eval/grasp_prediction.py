"""How well the robot's planner predicts where the receiver holds the handle.

The planner keeps its own model of the receiver's grasp (``planning.receiver_hand``: palm
orientation from the receiver's body, palm centre on the handle's free part); the simulated
receiver, proxy or physical, decides for itself (``sim.person``). At the moment the
receiver's hand closes on the handle the cell keeps the scene
(``sim.cell.ReceiverGraspMoment``); here the planner's model is applied to that scene (the
true tool pose, the robot's geometry as it stood, the receiver's body point the episode
gives the planner) and compared with the receiver's actual palm.

Metrics (absent when the receiver never grasped, or the tool has no handle):

- ``receiver_grasp_prediction_error_m``: distance between the predicted and the actual palm
  centre [m];
- ``receiver_grasp_prediction_error_along_handle_m``: its part along the planner's handle
  axis, absolute [m];
- ``receiver_grasp_prediction_error_deg``: angle between the predicted and the actual palm
  normal [deg] (the normal, not the whole frame: the physical hand's thumb side flips with
  the hand's side);
- ``receiver_grasp_along_handle_m`` and ``planner_grasp_along_handle_m``: the actual and
  the predicted palm centre's coordinate along the handle axis from the planner's handle
  centre [m].
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from robot_handover.planning.receiver_hand import (
    HandleGeometry,
    gripper_limit_along_handle,
    hand_clear_geom_ids,
    palm_grasp_target,
    palm_orientation,
    posed_geom_points,
)
from robot_handover.sim.cell import ReceiverGraspMoment, SimCell
from robot_handover.tools.model import ToolModel

Array = NDArray[np.float64]


def predicted_palm(moment: ReceiverGraspMoment, model: object, tool: ToolModel, p_world_body: Array) -> Array:
    """The planner's palm pose T_world_palm (4, 4) for the scene of ``moment``: its palm
    orientation from the receiver's body ``p_world_body`` (3,) [m] and its grasp target with
    the gripper's limit along the handle from the robot's geoms of MuJoCo ``model`` as posed
    then. ValueError when ``tool`` has no handle."""
    h = HandleGeometry.of(tool)
    T = moment.T_world_tool
    R = palm_orientation(T, h, p_world_body)
    ids = hand_clear_geom_ids(model)
    P = posed_geom_points(model, ids, moment.geom_xpos[ids], moment.geom_xmat[ids])
    out = np.eye(4)
    out[:3, :3], out[:3, 3] = R, palm_grasp_target(T, h, R, gripper_limit_along_handle(T, h, R, P))
    return out


def prediction_errors(moment: ReceiverGraspMoment, T_world_palm_pred: Array, tool: ToolModel) -> dict[str, float]:
    """The metrics of the module for a predicted palm pose (4, 4) against ``moment``'s."""
    h = HandleGeometry.of(tool)
    T = moment.T_world_tool
    a, c = T[:3, :3] @ h.axis, T[:3, :3] @ h.center + T[:3, 3]
    p_pred, p_true = T_world_palm_pred[:3, 3], moment.T_world_palm[:3, 3]
    cos = float(np.clip(np.dot(T_world_palm_pred[:3, 2], moment.T_world_palm[:3, 2]), -1.0, 1.0))
    return {"receiver_grasp_prediction_error_m": float(np.linalg.norm(p_pred - p_true)),
            "receiver_grasp_prediction_error_along_handle_m": abs(float(np.dot(p_pred - p_true, a))),
            "receiver_grasp_prediction_error_deg": float(np.degrees(np.arccos(cos))),
            "receiver_grasp_along_handle_m": float(np.dot(p_true - c, a)),
            "planner_grasp_along_handle_m": float(np.dot(p_pred - c, a))}


def grasp_prediction_metrics(cell: SimCell, tool: ToolModel) -> dict[str, float]:
    """The module's metrics for a finished episode in ``cell`` (empty when the receiver never
    grasped or ``tool`` has no handle)."""
    moment = getattr(cell, "receiver_grasp_moment", None)
    if moment is None or not tool.parts_with_role("handle"):
        return {}
    T_pred = predicted_palm(moment, cell.model, tool, cell.p_world_receiver_body)
    return prediction_errors(moment, T_pred, tool)

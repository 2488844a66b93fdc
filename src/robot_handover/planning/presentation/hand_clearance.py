"""The receiver's hand kept clear of the robot: the hand's volume placed on the presented
handle by the receiver's own rule (:mod:`robot_handover.planning.receiver_hand`), its gap
to the robot's collision geometry at the presentation, over the last samples of the way
there and on the retreat with the gripper open (:mod:`robot_handover.planning.presentation`)."""

from __future__ import annotations

import functools

import numpy as np
from numpy.typing import NDArray

from robot_handover.kinematics.ik import DampedLeastSquaresIK
from robot_handover.planning.presentation.config import PresentationConfig
from robot_handover.planning.presentation.robot_geometry import _geom_shapes, _posed_geoms, spheres_to_robot
from robot_handover.planning.receiver_hand import (
    CURL_CLOSED,
    HandleGeometry,
    gripper_limit_along_handle,
    hand_spheres_local,
    palm_grasp_target,
    palm_orientation,
    posed_geom_points,
)
from robot_handover.tools.model import ToolModel

Array = NDArray[np.float64]


@functools.lru_cache(maxsize=64)
def _handle_geometry(tool: ToolModel) -> HandleGeometry | None:
    """The receiver's view of the tool's handle (cached), None without a handle part."""
    try:
        return HandleGeometry.of(tool)
    except ValueError:
        return None


def gripper_limit_at(ik: DampedLeastSquaresIK, q: Array, width_m: float, T_world_tool: Array,
                     handle: HandleGeometry, p_world_body: Array) -> float | None:
    """Where the robot's gripper begins along the handle's axis, from the handle's side [m]
    (``receiver_hand.gripper_limit_along_handle``, tool frame from the handle centre), at arm
    configuration ``q`` (6,) with the gripper closed to ``width_m``: the hull vertices of the
    same collision geoms the cell's receiver looks at (``ROBOT_HAND_CLEAR_ROOTS``), posed by
    the IK model. None when none lies within the hand's radius about the axis."""
    _, P, R = _posed_geoms(ik, q, width_m)
    pts = posed_geom_points(ik.model, _geom_shapes(ik).ids, P, R)
    return gripper_limit_along_handle(T_world_tool, handle, palm_orientation(T_world_tool, handle, p_world_body), pts)


def hand_samples_world(T_world_tool: Array, handle: HandleGeometry, p_world_palm_from: Array,
                       p_world_body: Array, cfg: PresentationConfig,
                       gripper_limit_m: float | None = None) -> tuple[Array, Array]:
    """The receiver's hand volume at the presented tool ``T_world_tool`` (4, 4) as spheres
    in the world: centres (N, 3) [m] and radii (N,) [m], for the palm on the handle (the
    receiver's rule, on the handle's free part short of ``gripper_limit_m``, see
    ``gripper_limit_at``) with the fingers flat over the last ``hand_approach_m`` of the reach
    from ``p_world_palm_from`` (3,) and with the fingers closing at the handle."""
    R_p = palm_orientation(T_world_tool, handle, p_world_body)
    p_t = palm_grasp_target(T_world_tool, handle, R_p, gripper_limit_m)
    u = np.asarray(p_world_palm_from, float) - p_t
    n = float(np.linalg.norm(u))
    u = np.zeros(3) if n < 1e-9 else u / n
    poses = [(p_t + dd * u, 0.0) for dd in np.linspace(0.0, cfg.hand_approach_m, cfg.hand_approach_samples)]
    poses += [(p_t, CURL_CLOSED * k / cfg.hand_curl_samples) for k in range(1, cfg.hand_curl_samples + 1)]
    Ps, rs = [], []
    for p, curl in poses:
        C, r = hand_spheres_local(curl)
        Ps.append(C @ R_p.T + p)
        rs.append(r)
    return np.concatenate(Ps), np.concatenate(rs)


def hand_robot_gap(ik: DampedLeastSquaresIK, q: Array, width_m: float, T_world_tool: Array, handle: HandleGeometry,
                   p_world_palm_from: Array, p_world_body: Array,
                   cfg: PresentationConfig) -> tuple[float, str]:
    """Least gap [m] between the receiver's hand (``hand_samples_world``) and the robot's
    collision geometry (``spheres_to_robot``) at ``q`` (6,), and the robot geom nearest to it;
    the hand on the handle's free part short of the gripper as it is at ``q``
    (``gripper_limit_at``, as the cell's receiver picks its grasp)."""
    lim = gripper_limit_at(ik, q, width_m, T_world_tool, handle, p_world_body)
    P, r = hand_samples_world(T_world_tool, handle, p_world_palm_from, p_world_body, cfg, lim)
    return spheres_to_robot(ik, q, width_m, P, r, cfg.hand_gap_m)


def _hand_on_way(ik: DampedLeastSquaresIK, width_m: float, T_tcp_tool: Array, handle: HandleGeometry,
                 p_world_palm_from: Array, p_world_body: Array, cfg: PresentationConfig,
                 k: int, n: int, T_world_tcp: Array, q: Array, leg: str) -> str:
    """``check_way`` sample check of the way there: over the last ``hand_way_samples`` samples
    of the move toward the receiver (who reaches for the handle as it comes and may close on
    it before the arm stops), the hand on the handle where it is then keeps ``hand_gap_m``
    from the robot. Returns the reason to refuse, or ""."""
    if leg != "move" or k < n - cfg.hand_way_samples:
        return ""
    gap, near = hand_robot_gap(ik, q, width_m, T_world_tcp @ T_tcp_tool, handle, p_world_palm_from, p_world_body, cfg)
    if gap < cfg.hand_gap_m:
        return (f"the receiver's hand would come {gap * 1000:.0f} mm from {near} on the way (sample {k + 1}/{n}; "
                f"least gap {cfg.hand_gap_m * 1000:.0f} mm)")
    return ""


def _hand_on_retract(ik: DampedLeastSquaresIK, T_world_tool_present: Array, handle: HandleGeometry,
                     p_world_body: Array, cfg: PresentationConfig, gripper_limit_m: float | None,
                     k: int, n: int, T_world_tcp: Array, q: Array, leg: str) -> str:
    """``check_way`` sample check of the retreat after the release: the open gripper
    (``gripper_open_width_m``) keeps ``hand_gap_m`` from the closed hand on the handle, both
    where the robot let go and after the receiver's own first withdrawal (up
    ``hand_clear_lift_m`` and ``hand_clear_pull_m`` toward the body; the two move together,
    so the hand is checked at both ends at every sample). The hand holds the handle where it
    took it: short of ``gripper_limit_m``, the gripper's limit at the presentation
    (``gripper_limit_at``). Returns the reason, or ""."""
    R_p = palm_orientation(T_world_tool_present, handle, p_world_body)
    p_t = palm_grasp_target(T_world_tool_present, handle, R_p, gripper_limit_m)
    C, r = hand_spheres_local(CURL_CLOSED)
    to_body = np.asarray(p_world_body, float) - p_t
    to_body[2] = 0.0
    nb = float(np.linalg.norm(to_body))
    to_body = np.zeros(3) if nb < 1e-9 else to_body / nb
    P0 = C @ R_p.T + p_t
    P1 = P0 + np.array([0.0, 0.0, cfg.hand_clear_lift_m]) + cfg.hand_clear_pull_m * to_body
    gap, near = spheres_to_robot(ik, q, cfg.gripper_open_width_m, np.concatenate([P0, P1]), np.concatenate([r, r]),
                                 cfg.hand_gap_m)
    if gap < cfg.hand_gap_m:
        return (f"the open gripper would come {gap * 1000:.0f} mm from the receiver's hand on the retreat (sample "
                f"{k + 1}/{n}; least gap {cfg.hand_gap_m * 1000:.0f} mm)")
    return ""


def palm_target(T_world_tool: Array, c_tool_handle: Array, p_world_palm: Array, offset_m: float = 0.03) -> Array:
    """Where the receiver's palm will be on the presented handle (3,) [m]: the handle
    centre moved ``offset_m`` toward the palm across the handle (the palm closes on its
    side facing the receiver)."""
    c = T_world_tool[:3, :3] @ c_tool_handle + T_world_tool[:3, 3]
    v = np.asarray(p_world_palm, float) - c
    n = float(np.linalg.norm(v))
    return c if n < 1e-9 else c + offset_m * v / n

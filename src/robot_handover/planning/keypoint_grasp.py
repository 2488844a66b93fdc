"""Grasp from affordance keypoints alone (paper 001 §IV-D).

When only the keypoints danger / handle / grasp are known (no mesh, no skill), the
object is a box whose dangerous and handle parts lie at opposite ends of its major
axis, lying flat on the table, grasped with a parallel gripper from above. The grasp
is a point, an angle and an aperture:

* grasp point: the grasp keypoint in the world frame;
* α: the angle between the projection of δ = p_danger - p_grasp on the X_w-Y_w plane
  and the Y_w axis, i.e. the rotation about Z_w that takes Y_w onto δ_xy:
  ``α = atan2(-δ_x, δ_y)``;
* β: the aperture, "the maximum width of any graspable object" (a configured value).

The gripper closes across the major axis: its x axis (along the fingers' width) is
δ̂_xy = R_z(α) Y_w, its closing axis y perpendicular to it, its z down.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from robot_handover.kinematics.ik import DampedLeastSquaresIK
from robot_handover.geometry import R_from_axis_angle, make_T
from robot_handover.planning.plans import GraspPlan
from robot_handover.refusal import Refusal, RefusalCode

Array = NDArray[np.float64]


@dataclass(frozen=True)
class KeypointGraspConfig:
    """Attributes:
    aperture_m: β, the opening before closing [m]: the widest graspable object (the
        2F-85 opens 85 mm; 001 sets it to the largest object width).
    tip_clearance_m / tcp_above_tip_m: finger-tip height above the table and tip depth
        below the TCP [m] (as in ``grasp_topdown``).
    pregrasp_height_m: pre-grasp height above the grasp [m].
    """

    aperture_m: float = 0.085
    tip_clearance_m: float = 0.003
    tcp_above_tip_m: float = 0.0095
    pregrasp_height_m: float = 0.10


@dataclass(frozen=True)
class KeypointGrasp:
    """The 001 grasp: point (3,) [m], α [rad] about Z_w, β [m], and the TCP pose (4, 4)."""

    p_world_grasp: Array
    alpha_rad: float
    beta_m: float
    T_world_tcp: Array


def keypoint_grasp(p_world_grasp: ArrayLike, p_world_danger: ArrayLike, table_height_m: float,
                   config: KeypointGraspConfig = KeypointGraspConfig()) -> KeypointGrasp:
    """The grasp of 001 §IV-D from the grasp and danger keypoints (3,) [m].

    Raises:
        ValueError: non-finite keypoints, or δ with no horizontal component (the danger
            keypoint straight above or below the grasp keypoint: α is undefined).
    """
    g = np.asarray(p_world_grasp, float).reshape(3)
    dgr = np.asarray(p_world_danger, float).reshape(3)
    if not (np.all(np.isfinite(g)) and np.all(np.isfinite(dgr))):
        raise ValueError(f"keypoints must be finite, got grasp {g.tolist()} and danger {dgr.tolist()}")
    delta = dgr - g
    if np.hypot(delta[0], delta[1]) < 1e-6:
        raise ValueError(f"danger keypoint {dgr.tolist()} is straight above/below the grasp keypoint: "
                         f"the grasp angle alpha is undefined")
    alpha = float(np.arctan2(-delta[0], delta[1]))
    x_tcp = R_from_axis_angle([0, 0, 1], alpha) @ np.array([0.0, 1.0, 0.0])
    z_tcp = np.array([0.0, 0.0, -1.0])
    R = np.column_stack([x_tcp, np.cross(z_tcp, x_tcp), z_tcp])
    p = g.copy()
    p[2] = max(p[2], table_height_m + config.tip_clearance_m + config.tcp_above_tip_m)
    return KeypointGrasp(p, alpha, float(config.aperture_m), make_T(R, p))


def keypoint_grasp_plan(kg: KeypointGrasp, T_world_tool: Array, width_m: float, ik: DampedLeastSquaresIK,
                        max_opening_m: float, config: KeypointGraspConfig = KeypointGraspConfig(),
                        part: str = "") -> GraspPlan:
    """The keypoint grasp as an executable :class:`GraspPlan` (IK for pre-grasp and grasp).

    ``width_m`` is the object's width at the grasp point [m]: it must be below the
    aperture β, which must be within the gripper's opening.
    """
    if kg.beta_m > max_opening_m + 1e-9:
        return GraspPlan(False, failure="grasp_infeasible", refusal=Refusal(
            RefusalCode.TOO_WIDE, f"aperture beta {kg.beta_m * 1000:.0f} mm exceeds the gripper's opening "
                                  f"{max_opening_m * 1000:.0f} mm", {"beta_m": kg.beta_m, "max_opening_m": max_opening_m}))
    if width_m >= kg.beta_m:
        return GraspPlan(False, failure="grasp_infeasible", refusal=Refusal(
            RefusalCode.TOO_WIDE, f"the object is {width_m * 1000:.0f} mm wide at the grasp keypoint, not below the "
                                  f"aperture beta = {kg.beta_m * 1000:.0f} mm", {"width_m": width_m, "beta_m": kg.beta_m}))
    T_pre = kg.T_world_tcp.copy()
    T_pre[2, 3] += config.pregrasp_height_m
    pre = ik.solve(T_pre)
    if not pre.ok:
        return GraspPlan(False, failure="ik_failed", refusal=Refusal(
            RefusalCode.IK_FAILED, f"no inverse-kinematics solution for the pre-grasp at {T_pre[:3, 3].round(3).tolist()}"))
    sol = ik.solve(kg.T_world_tcp, [pre.q])
    if not sol.ok:
        return GraspPlan(False, failure="ik_failed", refusal=Refusal(
            RefusalCode.IK_FAILED, f"no inverse-kinematics solution for the grasp at {kg.p_world_grasp.round(3).tolist()}"))
    return GraspPlan(True, "", "", T_world_tcp_grasp=kg.T_world_tcp, T_world_tcp_pregrasp=T_pre,
                     T_tool_tcp=np.linalg.inv(T_world_tool) @ kg.T_world_tcp, width_m=width_m, part=part,
                     q_grasp=sol.q, info={"q_pregrasp": pre.q, "alpha_rad": kg.alpha_rad, "beta_m": kg.beta_m})

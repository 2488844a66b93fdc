"""How the arm follows the transport's commanded TCP pose in the transport study
(:mod:`robot_handover.eval.studies.transport_study`): ideally, or by one
damped-least-squares IK step per tick on the UR5e + 2F-85 kinematic model."""

from __future__ import annotations

import functools

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]


class IdealFollower:
    """The TCP is where the transport commands it."""

    def __init__(self, T_world_tcp_start: Array) -> None:
        self.T = T_world_tcp_start.copy()

    def start_pose(self) -> Array:
        return self.T.copy()

    def follow(self, T_des: Array, dt: float) -> Array:
        self.T = T_des
        return T_des


class IKFollower:
    """One damped-least-squares IK step per tick on the robot's kinematic model, joint
    steps limited to ``dq_max dt``."""

    def __init__(self, q_start: Array) -> None:
        from robot_handover.kinematics.ik import DampedLeastSquaresIK

        kin = kinematic_model()
        self.ik = DampedLeastSquaresIK(kin)
        self.kin = kin
        self.q = np.asarray(q_start, float).copy()

    def start_pose(self) -> Array:
        return self.ik.fk(self.q)

    def follow(self, T_des: Array, dt: float) -> Array:
        self.q, _, _ = self.ik.step(self.q, T_des, max_dq=float(np.min(self.kin.dq_max)) * dt)
        return self.ik.fk(self.q)


@functools.lru_cache(maxsize=1)
def kinematic_model():
    """The UR5e + 2F-85 kinematic model with its base at the world origin (built once)."""
    from robot_handover.robot.description import ARM_JOINTS, DQ_MAX, GRIPPER_MAX_OPENING_M, Q_HOME, build_robot_spec, tcp_site_name
    from robot_handover.signals import KinematicModel

    model = build_robot_spec().compile()
    ids = [model.joint(j).id for j in ARM_JOINTS]
    return KinematicModel(
        model=model,
        T_world_model=np.eye(4),
        p_world_base=np.zeros(3),
        joint_names=ARM_JOINTS,
        tcp_site=tcp_site_name(),
        q_home=Q_HOME.copy(),
        q_min=np.array([model.jnt_range[i][0] for i in ids]),
        q_max=np.array([model.jnt_range[i][1] for i in ids]),
        dq_max=DQ_MAX.copy(),
        gripper_max_opening_m=GRIPPER_MAX_OPENING_M,
    )

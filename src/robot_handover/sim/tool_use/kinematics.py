"""The cell's robot as a kinematic model for the tool-use planning (IK on its own MJCF)."""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from robot_handover.control.ik import DampedLeastSquaresIK, IKConfig
from robot_handover.robot.interface import KinematicModel
from robot_handover.sim.robot_model import (
    ARM_JOINTS,
    DQ_MAX,
    GRIPPER_MAX_OPENING_M,
    Q_HOME,
    RobotMount,
    build_robot_spec,
    tcp_site_name,
)

#: IK seeds: home (gripper down) and a forward-reaching posture with the hand horizontal.
Q_SEEDS: tuple[np.ndarray, ...] = (
    Q_HOME,
    np.array([-1.87, -0.43, 1.88, -4.6, -1.27, 3.14]),
    np.array([-1.39, -0.63, 1.36, -0.73, -2.96, 0.0]),
)


@lru_cache(maxsize=1)
def robot_kinematics() -> KinematicModel:
    """UR5e + 2F-85 alone at the default mount (base at the world origin on the table top)."""
    model = build_robot_spec(RobotMount()).compile()
    q_min = np.array([model.joint(j).range[0] for j in ARM_JOINTS])
    q_max = np.array([model.joint(j).range[1] for j in ARM_JOINTS])
    return KinematicModel(model, np.eye(4), np.zeros(3), ARM_JOINTS, tcp_site_name(), Q_HOME, q_min, q_max, DQ_MAX, GRIPPER_MAX_OPENING_M)


def reach_ik() -> DampedLeastSquaresIK:
    """A DLS IK that holds the skill's orientation firmly (rotation weighted like position)."""
    return DampedLeastSquaresIK(robot_kinematics(), IKConfig(rot_weight=1.0, max_iters=300))

"""Closed-loop IK for control; the solver lives in :mod:`robot_handover.kinematics.ik`."""

from robot_handover.kinematics.ik import DampedLeastSquaresIK, IKConfig, IKResult  # noqa: F401

"""The robot's MuJoCo description, re-exported for simulated scenes.

The description itself lives in :mod:`robot_handover.robot.description`, since a
real robot driver builds its kinematics model from the same MJCF.
"""

from robot_handover.robot.description import (  # noqa: F401
    ARM_ACTUATORS,
    ARM_JOINTS,
    DQ_MAX,
    FORCE_SENSOR,
    FT_SITE,
    GRIPPER_ACTUATOR,
    GRIPPER_MAX_OPENING_M,
    GRIPPER_PREFIX,
    PAD_GEOMS,
    Q_HOME,
    TCP_SITE,
    TORQUE_SENSOR,
    RobotMount,
    build_robot_spec,
    tcp_site_name,
)

"""Velocity feed-forward to the robot's position servos (the handover and tool-use cells).

The Menagerie servos are PD toward a fixed target (force = kp (ctrl - q) - kv dq), which
lags a moving target by kv/kp (0.2 s on the UR5e). A UR controller tracks its trajectory;
the cells model that with a velocity feed-forward on the target: ctrl = q + (kv/kp) dq_des.
"""

from __future__ import annotations

import mujoco
import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]


def servo_lag_s(model: mujoco.MjModel, actuator_ids: NDArray[np.int_]) -> Array:
    """kv/kp [s] of the position actuators ``actuator_ids`` (n,): their lag behind a moving
    target (MuJoCo position actuators: biasprm = (0, -kp, -kv))."""
    return model.actuator_biasprm[actuator_ids, 2] / model.actuator_biasprm[actuator_ids, 1]


def feedforward_ctrl(q_des: Array, dq_des: Array, lag_s: Array) -> Array:
    """Servo targets (n,) [rad] for desired joint positions ``q_des`` (n,) [rad] and velocities
    ``dq_des`` (n,) [rad/s]: ``q_des + lag_s * dq_des``."""
    return q_des + lag_s * dq_des

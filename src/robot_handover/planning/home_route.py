"""The arm's way home after the handover, clear of itself.

The home move is a straight line in joint space. From a handover pose with the wrist
turned far from home that line can swing the gripper into the arm's own wrist: the
Workshop screwdriver at seed 1 put ``wrist_1_link`` against the gripper's coupler and
driver, and the 51 mm tracking error stopped the arm after a finished handover. The route
is checked on the robot's own collision model (the IK model's geoms: robot against robot
only, nothing else is in it) at ``samples`` points per leg; where the straight line meets
the robot, single joints are moved home one at a time, wrist first, as long as each leg is
clear, until the straight line from there is.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from robot_handover.kinematics.ik import DampedLeastSquaresIK

Array = NDArray[np.float64]
#: Penetration of the IK model's collision shapes taken as contact [m]: its wrist capsule
#: overlaps the gripper's coupler by 0.7 mm in poses where the cell's meshes do not touch.
PENETRATION_TOL_M = 0.003
#: Joints tried alone, in order: the wrist's three (they swing the gripper), then the arm's.
JOINT_ORDER = (5, 4, 3, 2, 1, 0)
_DATA: dict[int, object] = {}


def _data(ik: DampedLeastSquaresIK):
    """A MuJoCo data of the IK model kept for these checks (the IK's own is left alone)."""
    import mujoco

    key = id(ik.model)
    if key not in _DATA:
        _DATA[key] = mujoco.MjData(ik.model)
    return _DATA[key]


def meets_itself(ik: DampedLeastSquaresIK, q: Array, depth_m: float = PENETRATION_TOL_M) -> bool:
    """Whether the robot runs into itself at arm configuration ``q`` (6,) [rad], the gripper
    open: a contact of its collision model deeper than ``depth_m`` [m]."""
    import mujoco

    d = _data(ik)
    d.qpos[:] = 0.0
    d.qpos[:6] = np.asarray(q, float)
    mujoco.mj_kinematics(ik.model, d)
    mujoco.mj_collision(ik.model, d)
    return any(float(d.contact[i].dist) < -depth_m for i in range(int(d.ncon)))


def leg_clear(ik: DampedLeastSquaresIK, q_a: Array, q_b: Array, samples: int = 40) -> bool:
    """Whether the straight joint-space line from ``q_a`` to ``q_b`` (6,) [rad] stays clear of
    the robot itself at ``samples`` evenly spaced points, both ends included."""
    q_a, q_b = np.asarray(q_a, float), np.asarray(q_b, float)
    return not any(meets_itself(ik, q_a + s * (q_b - q_a)) for s in np.linspace(0.0, 1.0, samples))


def home_route(ik: DampedLeastSquaresIK, q_start: Array, q_home: Array, samples: int = 40) -> list[Array] | None:
    """Joint configurations (each (6,) [rad]) to move through in turn, the last ``q_home``:
    ``[q_home]`` when the straight line is clear, else single joints home one at a time
    (:data:`JOINT_ORDER`, each leg clear) until the straight line is; None when no joint can
    move alone and the line is not clear."""
    q = np.asarray(q_start, float).copy()
    q_home = np.asarray(q_home, float)
    route: list[Array] = []
    for _ in range(len(JOINT_ORDER)):
        if leg_clear(ik, q, q_home, samples):
            return route + [q_home.copy()]
        for j in JOINT_ORDER:
            if abs(q[j] - q_home[j]) < 1e-9:
                continue
            q_next = q.copy()
            q_next[j] = q_home[j]
            if leg_clear(ik, q, q_next, samples):
                route.append(q_next)
                q = q_next
                break
        else:
            return None
    return route + [q_home.copy()] if np.allclose(q, q_home) else None

"""The transfer bench's geometry (:mod:`robot_handover.sim.transfer_bench`): the planar
three-joint arm's links, the held object and the finger pads, the arm's kinematics and
the handover pose.

Units SI; world z up; the arm moves in the x–z plane, the pads close along y.
The arm has three joints, so the seam's joint arrays have length 3 here
(shoulder 0, elbow 1, wrist 2).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]

#: Arm joint indices in the seam's joint arrays.
SHOULDER, ELBOW, WRIST = 0, 1, 2
UPPER_ARM_M = 0.30
FOREARM_M = 0.30
WRIST_TO_TCP_M = 0.12
SHOULDER_POS = np.array([0.0, 0.0, 1.25])
OBJECT_HALF = (0.015, 0.0125, 0.10)
#: How far the object's top reaches above the tool centre point [m] (pads are 30 mm tall).
OBJECT_TOP_ABOVE_TCP_M = 0.015
#: Receiver grasp point on the object, object frame [m].
RECEIVER_GRASP_OBJ = np.array([0.0, 0.0, -0.06])
PAD_HALF = (0.012, 0.004, 0.015)


def fk_tcp(q: Array) -> Array:
    """Tool centre point (3,) [m] for arm joints ``q`` (3,) [rad] (hinges about +y)."""
    q1, q12, q123 = q[0], q[0] + q[1], q[0] + q[1] + q[2]
    p = SHOULDER_POS + UPPER_ARM_M * np.array([-math.sin(q1), 0.0, -math.cos(q1)])
    p = p + FOREARM_M * np.array([math.cos(q12), 0.0, -math.sin(q12)])
    return p + WRIST_TO_TCP_M * np.array([math.cos(q123), 0.0, -math.sin(q123)])


def ik_tcp_level(p_tcp: Array, q_guess: Array) -> Array:
    """Joints placing the TCP at ``p_tcp`` (3,) with the gripper level (Newton, 2 unknowns)."""
    q = np.array(q_guess, dtype=float)
    w = np.asarray(p_tcp, dtype=float) - np.array([WRIST_TO_TCP_M, 0.0, 0.0]) - SHOULDER_POS
    for _ in range(20):
        q1, q12 = q[0], q[0] + q[1]
        f = np.array([
            -UPPER_ARM_M * math.sin(q1) + FOREARM_M * math.cos(q12) - w[0],
            -UPPER_ARM_M * math.cos(q1) - FOREARM_M * math.sin(q12) - w[2],
        ])
        if float(np.abs(f).max()) < 1e-10:
            break
        J = np.array([
            [-UPPER_ARM_M * math.cos(q1) - FOREARM_M * math.sin(q12), -FOREARM_M * math.sin(q12)],
            [UPPER_ARM_M * math.sin(q1) - FOREARM_M * math.cos(q12), -FOREARM_M * math.cos(q12)],
        ])
        q[:2] -= np.linalg.solve(J, f)
    q[2] = -(q[0] + q[1])
    return q


#: The handover pose: upper arm down, forearm and gripper level, TCP at (0.42, 0, 0.95).
Q_HANDOVER = np.zeros(3)
P_TCP_TRANSPORT_START = np.array([0.27, 0.0, 0.95])

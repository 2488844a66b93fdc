"""What the person sees of the giver near the offered tool: points on the surfaces of the
robot's forearm, wrist and gripper as they stand in the scene now (the person's own view of
the giver's "hand"; the robot's planner keeps its own model of its geometry)."""

from __future__ import annotations

import mujoco
import numpy as np
from numpy.typing import NDArray

from robot_handover.kinematics.geom_points import geom_ids_on_bodies, geom_points_local

Array = NDArray[np.float64]

#: The giver's bodies the person watches near a handle: the arm beyond the elbow and the
#: gripper (a name ending in "/" is a prefix). The upper arm and the shoulder stay far from
#: a handle held at arm's length.
GIVER_HAND_BODIES = ("forearm_link", "wrist_1_link", "wrist_2_link", "wrist_3_link", "gripper/")

def giver_geom_ids(model: mujoco.MjModel, bodies: tuple[str, ...] = GIVER_HAND_BODIES) -> Array:
    """Ids (M,) of the colliding geoms (contype or conaffinity set) on ``bodies`` of ``model``."""
    return geom_ids_on_bodies(model, bodies)


def giver_points(model: mujoco.MjModel, geom_ids: Array, geom_xpos: Array, geom_xmat: Array) -> Array:
    """The giver's surface points (K, 3) [m, world] of the geoms ``geom_ids`` (M,) posed at
    ``geom_xpos`` (ngeom, 3) [m] and ``geom_xmat`` (ngeom, 9) (MuJoCo's arrays, all geoms)."""
    out = [geom_points_local(model, int(g)) @ np.asarray(geom_xmat[g], float).reshape(3, 3).T + geom_xpos[g]
           for g in geom_ids]
    return np.concatenate(out) if out else np.zeros((0, 3))

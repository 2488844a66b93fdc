"""What the person sees of the giver near the offered tool: points on the surfaces of the
robot's forearm, wrist and gripper as they stand in the scene now (the person's own view of
the giver's "hand"; the robot's planner keeps its own model of its geometry)."""

from __future__ import annotations

import mujoco
import numpy as np
from numpy.typing import NDArray
from scipy.spatial import ConvexHull

Array = NDArray[np.float64]

#: The giver's bodies the person watches near a handle: the arm beyond the elbow and the
#: gripper (a name ending in "/" is a prefix). The upper arm and the shoulder stay far from
#: a handle held at arm's length.
GIVER_HAND_BODIES = ("forearm_link", "wrist_1_link", "wrist_2_link", "wrist_3_link", "gripper/")

_LOCAL_POINTS: dict[tuple[int, int], Array] = {}


def giver_geom_ids(model: mujoco.MjModel, bodies: tuple[str, ...] = GIVER_HAND_BODIES) -> Array:
    """Ids (M,) of the colliding geoms (contype or conaffinity set) on ``bodies`` of ``model``."""
    ids = []
    for g in range(model.ngeom):
        if model.geom_contype[g] == 0 and model.geom_conaffinity[g] == 0:
            continue
        name = model.body(model.geom_bodyid[g]).name
        if any(name == b or (b.endswith("/") and name.startswith(b)) for b in bodies):
            ids.append(g)
    return np.asarray(ids, int)


def _local_points(model: mujoco.MjModel, g: int) -> Array:
    """Points (K, 3) [m] in geom ``g``'s frame whose hull holds the geom: a mesh's hull
    vertices, else the corners of its bounding box. Cached per model and geom."""
    key = (id(model), int(g))
    if key not in _LOCAL_POINTS:
        if model.geom_type[g] == mujoco.mjtGeom.mjGEOM_MESH and model.geom_dataid[g] >= 0:
            k = int(model.geom_dataid[g])
            V = np.asarray(model.mesh_vert[model.mesh_vertadr[k]: model.mesh_vertadr[k] + model.mesh_vertnum[k]], float)
            P = V[ConvexHull(V).vertices]
        else:
            c, h = np.asarray(model.geom_aabb[g, :3], float), np.asarray(model.geom_aabb[g, 3:], float)
            signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], float)
            P = c + signs * h
        P.setflags(write=False)
        _LOCAL_POINTS[key] = P
    return _LOCAL_POINTS[key]


def giver_points(model: mujoco.MjModel, geom_ids: Array, geom_xpos: Array, geom_xmat: Array) -> Array:
    """The giver's surface points (K, 3) [m, world] of the geoms ``geom_ids`` (M,) posed at
    ``geom_xpos`` (ngeom, 3) [m] and ``geom_xmat`` (ngeom, 9) (MuJoCo's arrays, all geoms)."""
    out = [_local_points(model, int(g)) @ np.asarray(geom_xmat[g], float).reshape(3, 3).T + geom_xpos[g]
           for g in geom_ids]
    return np.concatenate(out) if out else np.zeros((0, 3))

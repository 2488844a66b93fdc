"""Points on a MuJoCo model's collision geoms: a geom's hull vertices in its own frame, the
same posed in the world, and the colliding geoms of named bodies.

Plain scene geometry with no model of anyone's behaviour, read by the robot's planner (its
clearance from the receiver's hand) and by the simulated person (what it sees of the giver)
alike; each side chooses its own bodies.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]

_POINTS_CACHE: dict[tuple[int, int], tuple[tuple, Array]] = {}


def geom_ids_on_bodies(model: object, roots: tuple[str, ...]) -> Array:
    """Ids (M,) of ``model``'s colliding geoms (contype or conaffinity set) on the bodies
    named in ``roots`` (a name ending in "/" is a prefix)."""
    ids = []
    for g in range(model.ngeom):
        if model.geom_contype[g] == 0 and model.geom_conaffinity[g] == 0:
            continue
        b = model.body(model.geom_bodyid[g]).name
        if any(b == r or (r.endswith("/") and b.startswith(r)) for r in roots):
            ids.append(g)
    return np.asarray(ids, int)


def geom_points_local(model: object, geom_id: int) -> Array:
    """Points (K, 3) [m] in the frame of MuJoCo geom ``geom_id`` of ``model`` whose convex
    hull contains the geom: a mesh's convex-hull vertices, else the corners of its bounding
    box (``geom_aabb``). Cached per model and geom; the array returned is shared."""
    import mujoco
    from scipy.spatial import ConvexHull

    m = model
    g = int(geom_id)
    # Keyed by the model's id, which a new model may reuse once the old one is freed: the
    # entry also holds the geom's shape, and a mismatch recomputes it (a stale entry had
    # given a later model another model's geometry, depending on the garbage collector).
    key = (id(model), g)
    sig = (int(m.geom_type[g]), int(m.geom_dataid[g]), *np.round(m.geom_size[g], 9), *np.round(m.geom_aabb[g], 9))
    hit = _POINTS_CACHE.get(key)
    if hit is not None and hit[0] == sig:
        return hit[1]
    if m.geom_type[g] == mujoco.mjtGeom.mjGEOM_MESH and m.geom_dataid[g] >= 0:
        k = int(m.geom_dataid[g])
        V = np.asarray(m.mesh_vert[m.mesh_vertadr[k]: m.mesh_vertadr[k] + m.mesh_vertnum[k]], float)
        P = V[ConvexHull(V).vertices]
    else:
        c, h = np.asarray(m.geom_aabb[g, :3], float), np.asarray(m.geom_aabb[g, 3:], float)
        signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], float)
        P = c + signs * h
    P.setflags(write=False)
    _POINTS_CACHE[key] = (sig, P)
    return P


def posed_geom_points(model: object, geom_ids: Array, geom_xpos: Array, geom_xmat: Array) -> Array:
    """The points of :func:`geom_points_local` of the geoms ``geom_ids`` (M,) posed at their
    world positions ``geom_xpos`` (M, 3) [m] and rotations ``geom_xmat`` (M, 3, 3) or (M, 9):
    (K, 3) [m]."""
    R = np.asarray(geom_xmat, float).reshape(-1, 3, 3)
    out = [geom_points_local(model, int(g)) @ R[i].T + geom_xpos[i] for i, g in enumerate(geom_ids)]
    return np.concatenate(out) if out else np.zeros((0, 3))

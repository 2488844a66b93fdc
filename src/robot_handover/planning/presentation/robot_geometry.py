"""The robot's geometry as the planner queries it through the IK model: the origins of named
bodies, the held tool and the gripper against the arm's link chain, and the collision geoms
from the forearm to the gripper (posed with the gripper closed to a width) against spheres,
by bounding boxes refined by each geom's own shape
(:mod:`robot_handover.planning.presentation`)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np
from numpy.typing import NDArray

from robot_handover.kinematics.ik import DampedLeastSquaresIK
from robot_handover.planning.receiver_hand import ROBOT_HAND_CLEAR_ROOTS, geom_ids_on_bodies

Array = NDArray[np.float64]


#: Arm bodies whose origins chain the links the held tool must not meet (the wrist 3 and
#: the gripper hold the tool and are left out).
_ARM_CHAIN = ("shoulder_link", "upper_arm_link", "forearm_link", "wrist_1_link", "wrist_2_link")
_WRIST = ("wrist_1_link", "wrist_2_link", "wrist_3_link")
_GRIPPER = ("gripper/base", "gripper/right_follower", "gripper/left_follower", "gripper/right_pad", "gripper/left_pad")
#: Gripper bodies checked against the forearm (self-collision of a folded wrist).
_GRIPPER_BODIES = ("gripper/base", "gripper/right_follower", "gripper/left_follower")
#: Links that must stay above the table on the way (their origins, with ``arm_radius_m``).
_ABOVE_TABLE = ("forearm_link", "wrist_1_link", "wrist_2_link", "wrist_3_link")


def body_points(ik: DampedLeastSquaresIK, q: Array, names: tuple[str, ...]) -> Array:
    """World positions (K, 3) [m] of the named bodies' origins at ``q`` (missing names skipped)."""
    ik.fk(q)
    ids = [i for i in (mujoco_body_id(ik, n) for n in names) if i >= 0]
    P = ik.data.xpos[ids]
    T = ik.kin.T_world_model
    return P @ T[:3, :3].T + T[:3, 3]


def mujoco_body_id(ik: DampedLeastSquaresIK, name: str) -> int:
    import mujoco

    return int(mujoco.mj_name2id(ik.model, mujoco.mjtObj.mjOBJ_BODY, name))


def _seg_dist(P: Array, a: Array, b: Array) -> Array:
    """Distances (N,) of points P (N, 3) to the segment a-b."""
    ab = b - a
    t = np.clip(((P - a) @ ab) / max(float(ab @ ab), 1e-12), 0.0, 1.0)
    return np.linalg.norm(P - (a + t[:, None] * ab), axis=1)


def tool_meets_arm(ik: DampedLeastSquaresIK, q: Array, hull_world: Array, radius_m: float) -> bool:
    """Whether any tool hull point (N, 3) lies within ``radius_m`` of the arm's link chain."""
    C = body_points(ik, q, _ARM_CHAIN)
    return any(float(_seg_dist(hull_world, C[i], C[i + 1]).min()) < radius_m for i in range(len(C) - 1))


def gripper_meets_arm(ik: DampedLeastSquaresIK, q: Array, clear_m: float) -> bool:
    """Whether a gripper body's origin lies within ``clear_m`` [m] of the arm's links from
    the upper arm to wrist 1 at ``q`` (the wrist folded back onto the forearm)."""
    C = body_points(ik, q, _ARM_CHAIN[1:4])
    P = body_points(ik, q, _GRIPPER_BODIES)
    return any(float(_seg_dist(P, C[i], C[i + 1]).min()) < clear_m for i in range(len(C) - 1))


#: The 2F-85's linkage joints in the IK model and their share of the closure angle: the
#: driver and the spring link turn by theta, the follower by -theta (the pads stay
#: parallel), the coupler stays (measured in the cell: closing on nothing gives driver
#: 0.782, spring link 0.781, follower -0.758, coupler 0.000 rad).
_GRIPPER_LINKAGE = (("right_driver_joint", 1.0), ("right_spring_link_joint", 1.0), ("right_follower_joint", -1.0),
                    ("left_driver_joint", 1.0), ("left_spring_link_joint", 1.0), ("left_follower_joint", -1.0))
_CLOSURE_TABLE: dict[int, tuple[Array, Array, Array]] = {}


def _linkage(ik: DampedLeastSquaresIK) -> tuple[Array, Array, Array]:
    """(qpos addresses (K,), signs (K,), and the closure table (2, M): pad-body distance [m]
    (decreasing) against theta [rad]) of the IK model's gripper linkage (cached per model)."""
    import mujoco

    key = id(ik.model)
    if key in _CLOSURE_TABLE:
        return _CLOSURE_TABLE[key]
    m = ik.model
    adr, sgn = [], []
    prefix = next((m.joint(j).name[: -len(_GRIPPER_LINKAGE[0][0])] for j in range(m.njnt)
                   if m.joint(j).name.endswith(_GRIPPER_LINKAGE[0][0])), None)
    if prefix is None:
        _CLOSURE_TABLE[key] = (np.zeros(0, int), np.zeros(0), np.zeros((2, 0)))
        return _CLOSURE_TABLE[key]
    for name, s in _GRIPPER_LINKAGE:
        j = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, prefix + name)
        adr.append(int(m.jnt_qposadr[j]))
        sgn.append(s)
    adr_a, sgn_a = np.asarray(adr), np.asarray(sgn, float)
    pads = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, prefix + n) for n in ("right_pad", "left_pad")]
    d = mujoco.MjData(m)
    th = np.linspace(0.0, 0.8, 17)
    dist = []
    for t in th:
        d.qpos[adr_a] = sgn_a * t
        mujoco.mj_kinematics(m, d)
        dist.append(float(np.linalg.norm(d.xpos[pads[0]] - d.xpos[pads[1]])))
    _CLOSURE_TABLE[key] = (adr_a, sgn_a, np.array([dist, th]))
    return _CLOSURE_TABLE[key]


#: Pad-body distance when the pads touch (theta ~ 0.78 in the cell) minus the pad gap [m]:
#: the pads' own thickness between the bodies' origins (IK model at theta 0.78: 15.3 mm).
_PAD_BODY_OFFSET_M = 0.0153

#: Bodies whose collision geoms the receiver's hand must stay clear of (the arm's links
#: beyond the elbow and the gripper: the only ones that come near a handle at arm's length).
_HAND_CLEAR_ROOTS = ROBOT_HAND_CLEAR_ROOTS


def robot_boxes(ik: DampedLeastSquaresIK, q: Array, width_m: float) -> tuple[list[str], Array, Array, Array]:
    """The robot's collision geoms from the forearm to the gripper as oriented boxes (each
    geom's ``geom_aabb`` in its own frame, posed after ``mj_kinematics``) at arm
    configuration ``q`` (6,) [rad] with the gripper closed to ``width_m`` [m] between the
    pads: names (M), centres (M, 3) [m, world], rotations (M, 3, 3), half sizes (M, 3) [m].
    The IK model's gripper joints are restored afterwards."""
    names, P, R = _posed_geoms(ik, q, width_m)
    shapes = _geom_shapes(ik)
    C = P + np.einsum("mij,mj->mi", R, shapes.aabb_centre)
    return names, C, R, shapes.aabb_half.copy()


@dataclass(frozen=True)
class _GeomShapes:
    """Shapes of the robot geoms the hand must clear, in each geom's frame: the model's geom
    ids (M,), names, types (MuJoCo ``mjtGeom``), sizes (M, 3), bounding boxes (centre and
    half sizes, (M, 3) each) and, for meshes, the convex hull's face planes (F, 4):
    ``n . x + d <= 0`` inside."""

    ids: Array
    names: tuple[str, ...]
    types: Array
    sizes: Array
    aabb_centre: Array
    aabb_half: Array
    planes: tuple[Array | None, ...]


_SHAPES_CACHE: dict[int, tuple[tuple, _GeomShapes]] = {}


def _geom_shapes(ik: DampedLeastSquaresIK) -> _GeomShapes:
    import mujoco
    from scipy.spatial import ConvexHull

    m = ik.model
    # Keyed by the model's id (which a later model may reuse), checked against its sizes.
    key = id(m)
    hit = _SHAPES_CACHE.get(key)
    sig = (m.ngeom, m.nbody, m.nmesh, m.nmeshvert, round(float(np.sum(m.geom_size)), 9))
    if hit is not None and hit[0] == sig:
        return hit[1]
    ids = [int(g) for g in geom_ids_on_bodies(m, _HAND_CLEAR_ROOTS)]
    planes: list[Array | None] = []
    for g in ids:
        if m.geom_type[g] == mujoco.mjtGeom.mjGEOM_MESH and m.geom_dataid[g] >= 0:
            k = int(m.geom_dataid[g])
            V = m.mesh_vert[m.mesh_vertadr[k]: m.mesh_vertadr[k] + m.mesh_vertnum[k]]
            planes.append(np.asarray(ConvexHull(V).equations, float))
        else:
            planes.append(None)
    ida = np.asarray(ids, int)
    out = _GeomShapes(ida, tuple(m.geom(g).name or m.body(m.geom_bodyid[g]).name for g in ids),
                      np.asarray(m.geom_type[ida], int), np.asarray(m.geom_size[ida], float),
                      np.asarray(m.geom_aabb[ida, :3], float), np.asarray(m.geom_aabb[ida, 3:], float), tuple(planes))
    _SHAPES_CACHE[key] = (sig, out)
    return out


def _posed_geoms(ik: DampedLeastSquaresIK, q: Array, width_m: float) -> tuple[list[str], Array, Array]:
    """Names, world positions (M, 3) [m] and rotations (M, 3, 3) of the hand-clearance geoms
    at ``q`` (6,) with the gripper closed to ``width_m`` [m] (restored afterwards)."""
    import mujoco

    m, d = ik.model, ik.data
    adr, sgn, table = _linkage(ik)
    saved = d.qpos[adr].copy()
    if len(adr):
        th = float(np.interp(width_m + _PAD_BODY_OFFSET_M, table[0][::-1], table[1][::-1]))
        d.qpos[adr] = sgn * th
    ik.fk(q)
    sh = _geom_shapes(ik)
    R = d.geom_xmat[sh.ids].reshape(-1, 3, 3).copy()
    P = d.geom_xpos[sh.ids].copy()
    if len(adr):
        d.qpos[adr] = saved
        mujoco.mj_kinematics(m, d)
    T = ik.kin.T_world_model
    return list(sh.names), P @ T[:3, :3].T + T[:3, 3], np.einsum("ij,mjk->mik", T[:3, :3], R)


def spheres_to_boxes(P: Array, r: Array, C: Array, R: Array, H: Array) -> tuple[float, int, int]:
    """Least gap [m] between spheres (centres P (N, 3), radii r (N,)) and oriented boxes
    (centres C (M, 3), rotations R (M, 3, 3), half sizes H (M, 3)), negative when they
    overlap, with the indices (sphere, box) of the closest pair."""
    gap = _box_gaps(P, r, C, R, H)
    k = int(np.argmin(gap))
    i, j = divmod(k, gap.shape[1])
    return float(gap[i, j]), i, j


def _box_gaps(P: Array, r: Array, C: Array, R: Array, H: Array) -> Array:
    """Gaps (N, M) [m] between spheres and oriented boxes (see ``spheres_to_boxes``)."""
    local = np.einsum("mji,nmj->nmi", R, P[:, None, :] - C[None, :, :])
    out = np.maximum(np.abs(local) - H[None], 0.0)
    return np.linalg.norm(out, axis=2) - r[:, None]


def spheres_to_robot(ik: DampedLeastSquaresIK, q: Array, width_m: float, P: Array, r: Array,
                     refine_below_m: float) -> tuple[float, str]:
    """Least gap [m] (a lower bound) between spheres (centres P (N, 3) [m, world], radii r
    (N,)) and the robot's hand-clearance geoms at ``q`` with the gripper closed to
    ``width_m``, and the nearest geom's name. Every pair is first bounded by the geom's
    bounding box; pairs closer than ``refine_below_m`` are refined by the geom's own shape:
    a capsule exactly, a mesh by its convex hull's face planes (the largest signed plane
    distance, a lower bound of the distance to the hull)."""
    names, Pg, Rg = _posed_geoms(ik, q, width_m)
    sh = _geom_shapes(ik)
    C = Pg + np.einsum("mij,mj->mi", Rg, sh.aabb_centre)
    gap = _box_gaps(P, r, C, Rg, sh.aabb_half)
    _refine_by_shape(gap, P, r, Pg, Rg, sh.types, sh.sizes, sh.planes, refine_below_m)
    k = int(np.argmin(gap))
    i, j = divmod(k, gap.shape[1])
    return float(gap[i, j]), names[j]


def _refine_by_shape(gap: Array, P: Array, r: Array, Pg: Array, Rg: Array, types: Array, sizes: Array,
                     planes: Sequence[Array | None], refine_below_m: float) -> None:
    """Raise, in place, the box-bounded gaps ``gap`` (N, M) [m] between spheres (centres P
    (N, 3) [m], radii r (N,)) and geoms (origins Pg (M, 3) [m], rotations Rg (M, 3, 3), MuJoCo
    types (M,), sizes (M, 3), mesh hull face planes (F, 4) or None) to each geom's own shape
    where they are below ``refine_below_m`` [m]: a capsule exactly, a mesh by its convex
    hull's largest signed plane distance (a lower bound); other geoms keep their box's gap."""
    import mujoco

    for j in np.flatnonzero(gap.min(axis=0) < refine_below_m):
        rows = np.flatnonzero(gap[:, j] < refine_below_m)
        local = (P[rows] - Pg[j]) @ Rg[j]
        t = int(types[j])
        if t == mujoco.mjtGeom.mjGEOM_CAPSULE:
            rad, half = sizes[j, 0], sizes[j, 1]
            z = np.clip(local[:, 2], -half, half)
            dd = np.linalg.norm(local - np.column_stack([np.zeros_like(z), np.zeros_like(z), z]), axis=1) - rad
        elif t == mujoco.mjtGeom.mjGEOM_MESH and planes[j] is not None:
            E = planes[j]
            dd = np.max(local @ E[:, :3].T + E[:, 3], axis=1)
        else:
            continue
        gap[rows, j] = np.maximum(gap[rows, j], dd - r[rows])

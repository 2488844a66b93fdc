"""The receiver's open hand waiting at the handover: the move toward the receiver must not
sweep the gripper through it (:mod:`robot_handover.planning.presentation`)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from robot_handover.geometry import angle_between_rotations, make_T
from robot_handover.kinematics.ik import DampedLeastSquaresIK
from robot_handover.planning.presentation.config import PresentationConfig
from robot_handover.planning.presentation.hand_clearance import gripper_limit_at
from robot_handover.planning.presentation.robot_geometry import _box_gaps, _geom_shapes, _posed_geoms
from robot_handover.planning.presentation.ways import _slerp_R
from robot_handover.planning.receiver_hand import HandleGeometry, hand_spheres_local, palm_grasp_target, palm_orientation

Array = NDArray[np.float64]


#: The farthest a gripper point lies from the TCP [m] (the 2F-85 and wrist_3 link: ~0.17),
#: with a margin: bounds the points' motion under a TCP rotation.
_GRIPPER_REACH_M = 0.25


def _waiting_hand_on_way(ik: DampedLeastSquaresIK, width_m: float, q_present: Array, T_world_tcp_present: Array,
                        T_world_tool_present: Array, handle: HandleGeometry, p_world_palm_from: Array,
                        p_world_body: Array, way: list[tuple[Array, float, str]], *, cfg: PresentationConfig,
                        cache: dict | None = None) -> str:
    """The move toward the receiver must not sweep the gripper through the place where the
    receiver's open hand waits for the handle: a person who asked for the tool holds the
    open hand out near the handover and waits there, still, until the handle comes
    (``_hand_on_way`` only covers a hand that rides with the moving handle). The open hand
    (fingers flat) at its grasp place on the presented handle and over the last
    ``hand_approach_m`` of its reach from ``p_world_palm_from`` is held fixed in the world;
    along the "move" leg of ``way``, sampled every ``waiting_hand_step_m`` [m], the gripper
    (the geoms rigid to the TCP: ``gripper/`` and ``wrist_3_link``, posed as at the
    presentation ``q_present``) keeps ``hand_gap_m`` from it (checked with the hand moved
    into the presentation's TCP frame). A way that carries the tool along its own axis
    gripper-first into the presentation passes the gripper through the handle's goal, where
    the hand waits (the Workshop hammer's "knock" presentation, every seed). Returns the
    reason to refuse, or "" (``cache``: a dict kept over the ways of one presentation, which
    holds the hand and the gripper's geoms).
    """
    if cfg.waiting_hand_step_m <= 0.0:
        return ""
    if cache is None:
        cache = {}
    if "prep" not in cache:
        cache["prep"] = _waiting_hand_prep(ik, width_m, q_present, T_world_tcp_present, T_world_tool_present, handle,
                                           p_world_palm_from, p_world_body, cfg)
    prep = cache["prep"]
    if prep is None:
        return ""
    P, r, Pg, Rg, ah, Cg, kept, planes, types, sizes, c_h, R_g, R_h = prep
    moves = [T for T, _, leg in way if leg == "move"]
    if not moves:
        return ""
    first = [i for i, (_, _, leg) in enumerate(way) if leg == "move"][0]
    T_prev = way[first - 1][0] if first > 0 else moves[0]
    poses = []
    for T in moves:
        d = float(np.linalg.norm(T[:3, 3] - T_prev[:3, 3]))
        m = max(1, int(np.ceil(d / cfg.waiting_hand_step_m)))
        for j in range(1, m + 1):
            a = j / m
            poses.append(make_T(_slerp_R(T_prev[:3, :3], T[:3, :3], a), T_prev[:3, 3] + a * (T[:3, 3] - T_prev[:3, 3])))
        T_prev = T
    import mujoco

    # Conservative advancement: between two checks the gripper's points move by at most the
    # TCP's travel plus its rotation times the gripper's reach from the TCP, so a pose is
    # checked only once that bound has used up the last gap measured (exact, and it skips
    # most samples of a way that stays clear of the hand).
    reach = _GRIPPER_REACH_M
    budget, T_last = -1.0, None
    for i, T in enumerate(poses):
        if T_last is not None:
            budget -= float(np.linalg.norm(T[:3, 3] - T_last[:3, 3])) + reach * angle_between_rotations(
                T[:3, :3], T_last[:3, :3])
        T_last = T
        if budget > 0.0:
            continue
        far = float(np.linalg.norm(T[:3, 3] - c_h)) - (R_g + R_h)
        if far > cfg.hand_gap_m:
            budget = far - cfg.hand_gap_m
            continue
        # The gripper at T sees the world hand as the gripper at the presentation sees the
        # hand moved by T_present T^-1.
        M = T_world_tcp_present @ np.linalg.inv(T)
        Pm = P @ M[:3, :3].T + M[:3, 3]
        gap = _box_gaps(Pm, r, Cg, Rg, ah)
        for j in np.flatnonzero(gap.min(axis=0) < cfg.hand_gap_m):
            rows = np.flatnonzero(gap[:, j] < cfg.hand_gap_m)
            local = (Pm[rows] - Pg[j]) @ Rg[j]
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
        g = float(gap.min())
        budget = g - cfg.hand_gap_m
        if g < cfg.hand_gap_m:
            j = int(np.argmin(gap.min(axis=0)))
            return (f"the gripper would sweep through the receiver's waiting hand on the way ({g * 1000:.0f} mm from "
                    f"{kept[j]} at {T[:3, 3].round(3).tolist()}, {i + 1}/{len(poses)}; least gap "
                    f"{cfg.hand_gap_m * 1000:.0f} mm)")
    return ""


def _waiting_hand_prep(ik, width_m, q_present, T_world_tcp_present, T_world_tool_present, handle, p_world_palm_from,
                       p_world_body, cfg):
    """``_waiting_hand_on_way``'s hand spheres and gripper geoms (None without gripper geoms)."""
    lim = gripper_limit_at(ik, q_present, width_m, T_world_tool_present, handle, p_world_body)
    R_p = palm_orientation(T_world_tool_present, handle, p_world_body)
    p_t = palm_grasp_target(T_world_tool_present, handle, R_p, lim)
    u = np.asarray(p_world_palm_from, float) - p_t
    n = float(np.linalg.norm(u))
    u = np.zeros(3) if n < 1e-9 else u / n
    C, r0 = hand_spheres_local(0.0)
    P = np.concatenate([C @ R_p.T + p_t + dd * u
                        for dd in np.linspace(0.0, cfg.hand_approach_m, cfg.hand_approach_samples)])
    r = np.concatenate([r0] * cfg.hand_approach_samples)
    names, Pg, Rg = _posed_geoms(ik, q_present, width_m)
    sh = _geom_shapes(ik)
    keep = np.array([nm.startswith("gripper/") or nm.startswith("wrist_3") for nm in names])
    if not keep.any():
        return None
    Pg, Rg = Pg[keep], Rg[keep]
    ac, ah = sh.aabb_centre[keep], sh.aabb_half[keep]
    Cg = Pg + np.einsum("mij,mj->mi", Rg, ac)
    kept = [nm for nm, k in zip(names, keep) if k]
    planes = [pl for pl, k in zip(sh.planes, keep) if k]
    types = sh.types[keep]
    sizes = sh.sizes[keep]
    p_tcp = T_world_tcp_present[:3, 3]
    R_g = float(np.max(np.linalg.norm(Cg - p_tcp, axis=1) + np.linalg.norm(ah, axis=1)))
    c_h = P.mean(axis=0)
    R_h = float(np.max(np.linalg.norm(P - c_h, axis=1) + r))
    return P, r, Pg, Rg, ah, Cg, kept, planes, types, sizes, c_h, R_g, R_h

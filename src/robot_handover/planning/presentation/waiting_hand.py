"""The receiver's open hand waiting at the handover: the move toward the receiver must not
sweep the gripper through it (:mod:`robot_handover.planning.presentation`)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from robot_handover.geometry import angle_between_rotations, make_T
from robot_handover.kinematics.ik import DampedLeastSquaresIK
from robot_handover.planning.presentation.config import PresentationConfig
from robot_handover.planning.presentation.hand_clearance import gripper_limit_at
from robot_handover.planning.presentation.robot_geometry import (
    _box_gaps,
    _geom_shapes,
    _posed_geoms,
    _refine_by_shape,
)
from robot_handover.planning.presentation.ways import _slerp_R
from robot_handover.planning.receiver_hand import HandleGeometry, hand_spheres_local, palm_grasp_target, palm_orientation

Array = NDArray[np.float64]


#: The farthest a gripper point lies from the TCP [m] (the 2F-85 and wrist_3 link: ~0.17),
#: with a margin: bounds the points' motion under a TCP rotation.
_GRIPPER_REACH_M = 0.25


@dataclass(frozen=True, eq=False)
class _WaitingScene:
    """The open hand waiting at the presentation and the gripper's geoms rigid to the TCP,
    posed as at the presentation (world frame).

    Attributes:
        P / r: the hand's sphere centres (N, 3) [m] and radii (N,) [m].
        Pg / Rg: the geoms' origins (M, 3) [m] and rotations (M, 3, 3).
        aabb_half / Cg: the geoms' bounding-box half sizes (M, 3) [m] and centres (M, 3) [m].
        names: the geoms' names (M); types (M,) MuJoCo ``mjtGeom``; sizes (M, 3); planes:
            each mesh's convex-hull face planes (F, 4), else None.
        c_hand / R_hand: a sphere about the hand, centre (3,) [m] and radius [m].
        R_gripper: radius [m] of a sphere about the TCP holding the geoms' boxes.
    """

    P: Array
    r: Array
    Pg: Array
    Rg: Array
    aabb_half: Array
    Cg: Array
    names: list[str]
    planes: list[Array | None]
    types: Array
    sizes: Array
    c_hand: Array
    R_gripper: float
    R_hand: float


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
    scene = cache["prep"]
    if scene is None:
        return ""
    poses = _move_poses(way, cfg.waiting_hand_step_m)
    if not poses:
        return ""
    return _sweep_refusal(scene, poses, T_world_tcp_present, cfg.hand_gap_m)


def _move_poses(way: list[tuple[Array, float, str]], step_m: float) -> list[Array]:
    """TCP poses (4, 4) along the "move" leg of ``way``, from the sample before it, at most
    ``step_m`` [m] apart (slerp and straight line between the way's samples); [] without one."""
    moves = [T for T, _, leg in way if leg == "move"]
    if not moves:
        return []
    first = [i for i, (_, _, leg) in enumerate(way) if leg == "move"][0]
    T_prev = way[first - 1][0] if first > 0 else moves[0]
    poses = []
    for T in moves:
        d = float(np.linalg.norm(T[:3, 3] - T_prev[:3, 3]))
        m = max(1, int(np.ceil(d / step_m)))
        for j in range(1, m + 1):
            a = j / m
            poses.append(make_T(_slerp_R(T_prev[:3, :3], T[:3, :3], a), T_prev[:3, 3] + a * (T[:3, 3] - T_prev[:3, 3])))
        T_prev = T
    return poses


def _sweep_refusal(scene: _WaitingScene, poses: list[Array], T_world_tcp_present: Array, gap_m: float) -> str:
    """Whether the gripper at the TCP ``poses`` (4, 4) comes within ``gap_m`` [m] of the
    waiting hand: the reason, or ""."""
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
        far = float(np.linalg.norm(T[:3, 3] - scene.c_hand)) - (scene.R_gripper + scene.R_hand)
        if far > gap_m:
            budget = far - gap_m
            continue
        gap = _hand_gaps_at(scene, T, T_world_tcp_present, gap_m)
        g = float(gap.min())
        budget = g - gap_m
        if g < gap_m:
            j = int(np.argmin(gap.min(axis=0)))
            return (f"the gripper would sweep through the receiver's waiting hand on the way ({g * 1000:.0f} mm from "
                    f"{scene.names[j]} at {T[:3, 3].round(3).tolist()}, {i + 1}/{len(poses)}; least gap "
                    f"{gap_m * 1000:.0f} mm)")
    return ""


def _hand_gaps_at(scene: _WaitingScene, T_world_tcp: Array, T_world_tcp_present: Array, refine_below_m: float) -> Array:
    """Gaps (N, M) [m] between the waiting hand's spheres and the gripper's geoms with the
    TCP at ``T_world_tcp`` (4, 4), refined by the geoms' shapes below ``refine_below_m`` [m]."""
    # The gripper at T sees the world hand as the gripper at the presentation sees the
    # hand moved by T_present T^-1.
    M = T_world_tcp_present @ np.linalg.inv(T_world_tcp)
    Pm = scene.P @ M[:3, :3].T + M[:3, 3]
    gap = _box_gaps(Pm, scene.r, scene.Cg, scene.Rg, scene.aabb_half)
    _refine_by_shape(gap, Pm, scene.r, scene.Pg, scene.Rg, scene.types, scene.sizes, scene.planes, refine_below_m)
    return gap


def _waiting_hand_prep(ik: DampedLeastSquaresIK, width_m: float, q_present: Array, T_world_tcp_present: Array,
                       T_world_tool_present: Array, handle: HandleGeometry, p_world_palm_from: Array,
                       p_world_body: Array, cfg: PresentationConfig) -> _WaitingScene | None:
    """``_waiting_hand_on_way``'s hand spheres and gripper geoms (None without gripper geoms)."""
    P, r = _waiting_hand_spheres(ik, width_m, q_present, T_world_tool_present, handle, p_world_palm_from,
                                 p_world_body, cfg)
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
    return _WaitingScene(P, r, Pg, Rg, ah, Cg, kept, planes, types, sizes, c_h, R_g, R_h)


def _waiting_hand_spheres(ik: DampedLeastSquaresIK, width_m: float, q_present: Array, T_world_tool_present: Array,
                          handle: HandleGeometry, p_world_palm_from: Array, p_world_body: Array,
                          cfg: PresentationConfig) -> tuple[Array, Array]:
    """The open hand (fingers flat) at its grasp place on the presented handle, short of the
    gripper as it is at ``q_present``, and over the last ``hand_approach_m`` of its reach from
    ``p_world_palm_from`` (3,): sphere centres (N, 3) [m, world] and radii (N,) [m]."""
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
    return P, r

"""How the person's hand travels to the handle: pose blends, and a reach that goes round
what it sees in the way (the tool, the giver's hand) instead of through it.

People reaching to grasp an object curve their hand's path round an obstacle beside the
straight line and keep a clearance from it that grows with the hand's speed (Sabes & Jordan
1997, J. Neurosci. 17: 7119-7128; Tresilian 1998, Exp. Brain Res. 120: 352-368). The person
here checks the straight path of its hand (a few points of the palm and the fingers' roots)
from where it is to its pre-grasp pose against the tool's shape and the giver's points as it
sees them when it starts the reach; where that path comes closer than
:data:`REACH_CLEARANCE_M`, it bends the path (a quadratic Bézier) through the nearest via
point, beside the straight line's middle, from which the whole path keeps the clearance.
A straight path that keeps it is left as it is.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree
from scipy.spatial.transform import Rotation, Slerp

from robot_handover.geometry import clip_scalar, make_T, min_jerk

Array = NDArray[np.float64]

#: The clearance the reaching hand keeps from the tool and the giver's points [m].
REACH_CLEARANCE_M = 0.04
#: Points of the open hand (the person's palm frame at unit scale, ``hand_model``: origin
#: on the palm's skin near its distal end, x toward the fingers, z out of the palm) [m]: a
#: grid over the palm (its box reaches 8 cm back toward the wrist), the straight fingers and
#: the thumb's tip on either side (a left hand is mirrored), 1 cm inside the palm's skin.
HAND_POINTS_PALM = np.array([[x, y, -0.01] for x in (-0.08, -0.04, 0.0, 0.04, 0.08) for y in (-0.045, 0.0, 0.045)]
                            + [[0.01, -0.075, -0.01], [0.01, 0.075, -0.01]])
#: Offsets of the via point from the straight line's middle, tried nearest first [m], in
#: :data:`VIA_DIRECTIONS` directions square to the line.
VIA_OFFSETS_M = (0.04, 0.07, 0.10, 0.14, 0.18)
VIA_DIRECTIONS = 12
#: Phases of the reach at which the path is checked [-].
CHECK_PHASES = np.linspace(0.0, 1.0, 21)


def blend(T0: Array, T1: Array, s: float, s_rot: float | None = None) -> Array:
    """Pose between T0 and T1 (4, 4): position linear at s in [0, 1], rotation slerp at
    ``s_rot`` (default s)."""
    s = float(clip_scalar(s, 0.0, 1.0))
    u = s if s_rot is None else float(clip_scalar(s_rot, 0.0, 1.0))
    R = _slerp_at(np.ascontiguousarray(T0[:3, :3]).tobytes(), np.ascontiguousarray(T1[:3, :3]).tobytes(), u)
    return make_T(R, (1 - s) * T0[:3, 3] + s * T1[:3, 3])


@functools.lru_cache(maxsize=64)
def _slerp_at(R0: bytes, R1: bytes, u: float) -> Array:
    """The rotation (3, 3) (read-only) at ``u`` in [0, 1] of :func:`_slerp`, kept: a blend
    that has arrived (``u`` = 1) or waits asks for the same one tick after tick. scipy's
    ``Slerp([0, 1], ...)([u])`` without its argument handling (its fraction is (u - 0) / 1
    = u): the same operations, identical on 15000 random pairs and fractions, half the time."""
    rot0, rotvec0 = _slerp(R0, R1)
    R = (rot0 * Rotation.from_rotvec(rotvec0 * np.array([[u]]))).as_matrix()[0]
    R.flags.writeable = False
    return R


@functools.lru_cache(maxsize=16)
def _slerp(R0: bytes, R1: bytes) -> tuple[Rotation, Array]:
    """The slerp between two rotations (the bytes of their (3, 3) float64 matrices): its first
    rotation (a stack of one) and the rotation vector (1, 3) to the second as scipy's Slerp
    computes them, kept: a motion blends between the same two poses over many ticks."""
    rots = Rotation.from_matrix(np.stack([np.frombuffer(R0).reshape(3, 3), np.frombuffer(R1).reshape(3, 3)]))
    slerp = Slerp([0.0, 1.0], rots)
    return slerp.rotations[[0]], slerp.rotvecs[:1]


@dataclass(frozen=True)
class ReachPath:
    """The path of one reach: straight (``c_tool`` None) or bent through the Bézier control
    point ``c_tool`` (3,) [m], held in the tool frame (it goes with the tool as the giver
    moves it); ``clearance_m`` is the least clearance of the hand's points along it as
    planned [m]."""

    c_tool: Array | None = None
    clearance_m: float = np.inf

    def pose(self, T0: Array, T1: Array, T_world_tool: Array, s: float, s_rot: float) -> Array:
        """The palm's pose (4, 4) at path phase ``s`` and rotation phase ``s_rot`` in [0, 1]
        from T0 to T1, the tool where it is now."""
        T = blend(T0, T1, s, s_rot)
        if self.c_tool is not None:
            s = float(clip_scalar(s, 0.0, 1.0))
            c = T_world_tool[:3, :3] @ self.c_tool + T_world_tool[:3, 3]
            T = T.copy()
            T[:3, 3] = (1 - s) ** 2 * T0[:3, 3] + 2 * s * (1 - s) * c + s ** 2 * T1[:3, 3]
        return T


def _hand_frames(T0: Array, T1: Array, scale: float, rot_lead: float,
                 phases: Array = CHECK_PHASES) -> tuple[Array, Array]:
    """The path phases s (P,) at the time ``phases`` (P,) of a reach from T0 to T1 and the
    hand's points about the palm there (P, H, 3) [m], the rotation leading by ``rot_lead``
    as the reach turns the hand: the same whatever path the palm takes, so computed once
    for all the paths tried (one slerp for all phases, not one cached slerp per phase)."""
    s, u = min_jerk(phases), min_jerk(np.asarray(phases) / rot_lead)
    rot0, rotvec0 = _slerp.__wrapped__(np.ascontiguousarray(T0[:3, :3]).tobytes(),
                                       np.ascontiguousarray(T1[:3, :3]).tobytes())
    R = (rot0 * Rotation.from_rotvec(rotvec0 * np.asarray(u)[:, None])).as_matrix()
    local = HAND_POINTS_PALM * scale
    return np.asarray(s, float), np.array([local @ Rk.T for Rk in R])


def _hand_points(T0: Array, T1: Array, c: Array | None, frames: tuple[Array, Array]) -> Array:
    """The hand's points (P, H, 3) [m] along the reach from T0 to T1 (through the control
    point ``c`` (3,) when given) at the phases of ``frames`` (:func:`_hand_frames`)."""
    s, offsets = frames
    p0, p1 = T0[:3, 3], T1[:3, 3]
    if c is None:
        P = (1 - s)[:, None] * p0 + s[:, None] * p1
    else:
        P = ((1 - s) ** 2)[:, None] * p0 + (2 * s * (1 - s))[:, None] * c + (s ** 2)[:, None] * p1
    return P[:, None, :] + offsets


def _clearance(tree: cKDTree, P: Array) -> float:
    """The least distance [m] of the points P (..., 3) to the obstacle points of ``tree``."""
    return float(np.min(tree.query(P.reshape(-1, 3))[0]))


def plan_reach(T_world_palm: Array, T_world_pregrasp: Array, T_world_tool: Array, P_world_obstacles: Array,
               scale: float, rot_lead: float = 0.4) -> ReachPath:
    """The reach from the palm pose ``T_world_palm`` (4, 4) to the pre-grasp pose (4, 4):
    straight where its hand points keep :data:`REACH_CLEARANCE_M` from the obstacle points
    (N, 3) [m] (world, as the person sees them), else bent through the nearest via point from
    which they do; where none does, the straightest path of the largest clearance if it keeps
    more than the straight one, else the straight one."""
    P = np.asarray(P_world_obstacles, float).reshape(-1, 3)
    if len(P) == 0:
        return ReachPath()
    tree = cKDTree(P)
    frames = _hand_frames(T_world_palm, T_world_pregrasp, scale, rot_lead)
    H = _hand_points(T_world_palm, T_world_pregrasp, None, frames)
    straight = _clearance(tree, H)
    # A hand that starts or ends nearer than the clearance (the pre-grasp pose beside the
    # giver's fingers) is asked for a little less than it has there.
    need = min(REACH_CLEARANCE_M, 0.8 * _clearance(tree, H[0]), 0.8 * _clearance(tree, H[-1]))
    if straight >= need:
        return ReachPath(None, straight)
    p0, p1 = T_world_palm[:3, 3], T_world_pregrasp[:3, 3]
    best = ReachPath(None, straight)
    for _, w in _via_points(p0, p1):
        c = 2.0 * w - 0.5 * (p0 + p1)
        clear = _clearance(tree, _hand_points(T_world_palm, T_world_pregrasp, c, frames))
        if clear > best.clearance_m + 1e-9:
            R, p = T_world_tool[:3, :3], T_world_tool[:3, 3]
            best = ReachPath(R.T @ (c - p), clear)
            if clear >= need:
                break
    return best


def remaining_clearance(path: ReachPath, T0: Array, T1: Array, T_world_tool: Array, P_world_obstacles: Array,
                        scale: float, tau_now: float, rot_lead: float = 0.4) -> tuple[float, float]:
    """The least clearance [m] of the hand's points over the rest of a reach on ``path``
    (from time phase ``tau_now`` in [0, 1]) and at its end, the tool and the obstacles
    (N, 3) where they are now: what the person checks as the giver moves the tool while it
    reaches. (inf, inf) without obstacles or with the reach done."""
    P = np.asarray(P_world_obstacles, float).reshape(-1, 3)
    if len(P) == 0 or tau_now >= 1.0:
        return np.inf, np.inf
    c = None if path.c_tool is None else T_world_tool[:3, :3] @ path.c_tool + T_world_tool[:3, 3]
    H = _hand_points(T0, T1, c, _hand_frames(T0, T1, scale, rot_lead, CHECK_PHASES[CHECK_PHASES > tau_now]))
    tree = cKDTree(P)
    return _clearance(tree, H), _clearance(tree, H[-1])


def recoil_direction(p_world_palm: Array, P_world_obstacles: Array) -> Array:
    """The unit direction (3,) from the obstacle point nearest the palm to the palm: where
    a hand that touched something it did not mean to draws back to."""
    P = np.asarray(P_world_obstacles, float).reshape(-1, 3)
    d = np.asarray(p_world_palm, float) - P[int(np.argmin(np.linalg.norm(P - p_world_palm, axis=1)))]
    n = float(np.linalg.norm(d))
    return d / n if n > 1e-9 else np.array([0.0, 0.0, 1.0])


def _via_points(p0: Array, p1: Array):
    """(offset [m], via point (3,)) beside the middle of the line p0-p1, nearest first, in
    :data:`VIA_DIRECTIONS` directions square to the line starting from straight up."""
    d = p1 - p0
    d = d / max(float(np.linalg.norm(d)), 1e-9)
    up = np.array([0.0, 0.0, 1.0])
    e1 = up - np.dot(up, d) * d
    if np.linalg.norm(e1) < 1e-6:
        e1 = np.array([1.0, 0.0, 0.0]) - d[0] * d
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(d, e1)
    m = 0.5 * (p0 + p1)
    for r in VIA_OFFSETS_M:
        for k in range(VIA_DIRECTIONS):
            phi = 2.0 * np.pi * k / VIA_DIRECTIONS
            yield r, m + r * (np.cos(phi) * e1 + np.sin(phi) * e2)

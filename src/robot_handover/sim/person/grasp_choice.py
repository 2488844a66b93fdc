"""Where the person takes the offered handle and how it turns its palm (the person's
rules **Where** and **Palm** in :mod:`robot_handover.sim.person.behaviour`); none of them
the robot planner's."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from robot_handover.geometry import make_T
from robot_handover.sim.person.hand_model import HAND_EXTENT_LITTLE_SIDE_M, HAND_EXTENT_THUMB_SIDE_M
from robot_handover.sim.person.handle import SeenHandle
from robot_handover.sim.person.population import PersonProfile

Array = NDArray[np.float64]

#: Gap the person keeps between its hand and the giver's hand on the handle [m] (the giver's
#: fingers swing open by some 2 cm when they let go).
CLEARANCE_M = 0.02
#: Gap between the palm and the handle's surface at the grasp pose [m].
PALM_GAP_M = 0.012


@dataclass
class GraspChoice:
    """Where the person decided to hold: the palm pose in the tool frame (4, 4), its
    coordinate along the handle axis [m] and whether it lies on the handle."""

    T_tool_palm: Array
    t_along_m: float
    on_handle: bool = True
    free_hi_m: float | None = None


def choose_grasp(T_world_tool: Array, handle: SeenHandle, profile: PersonProfile, scale: float,
                 p_world_body: Array, P_world_giver: Array | None,
                 p_world_palm: Array | None = None) -> GraspChoice:
    """The person's grasp on the presented tool (see the module's rules); ``p_world_palm``
    (3,) [m] is where its hand is as it chooses."""
    o, a = handle.world(T_world_tool)
    front, back = HAND_EXTENT_THUMB_SIDE_M * scale, HAND_EXTENT_LITTLE_SIDE_M * scale
    free_hi, lo_min = handle.t_hi_m, -np.inf
    if P_world_giver is not None and len(P_world_giver):
        d = np.asarray(P_world_giver, float) - o
        t = d @ a
        radial = np.linalg.norm(d - np.outer(t, a), axis=1)
        near = radial < handle.radius_m + 0.06
        # The giver's points about the axis from the butt on bound the free part's
        # functional side; those beyond the butt, within the hand's overhang there, keep
        # the hand's little-finger side off them (a vertical handle with the robot's wrist
        # 5 cm above its butt had been read as a giver holding the whole handle, and the
        # grasp was placed 18 cm off the handle, in the air); farther ones bound nothing (a
        # tool still on its way had the arm behind the butt: a grasp 28 cm off the handle).
        along = near & (t >= handle.t_lo_m)
        behind = near & (t < handle.t_lo_m) & (t > handle.t_lo_m - back - CLEARANCE_M)
        if np.any(along):
            free_hi = min(free_hi, float(np.min(t[along])) - CLEARANCE_M)
        if np.any(behind):
            lo_min = float(np.max(t[behind])) + CLEARANCE_M + back
    if profile.behaviour == "wrong-end":
        t_c, on_handle = 0.5 * (max(handle.t_hi_m, handle.t_far_lo_m) + handle.t_far_hi_m), False
    else:
        lo, hi = max(handle.t_lo_m + 0.6 * back, lo_min), free_hi - front
        t_c = hi if hi < lo else lo + profile.grasp_fraction * (hi - lo)
        on_handle = True
    R = palm_orientation(a, o + a * t_c, p_world_body, profile, p_world_palm)
    p = o + a * t_c - R[:, 2] * (handle.radius_m + PALM_GAP_M)
    T_tool_palm = np.linalg.inv(T_world_tool) @ make_T(R, p)
    return GraspChoice(T_tool_palm, float(t_c), on_handle, float(free_hi))


def palm_orientation(a_world: Array, p_world_grip: Array, p_world_body: Array, profile: PersonProfile,
                     p_world_palm: Array | None = None) -> Array:
    """R_world_palm (3, 3): the handle axis ``a_world`` along the palm's y (thumb toward the
    functional end: -y for a right hand, +y for a left), the palm normal z across the axis,
    turned about the axis by ``profile.palm_roll_rad``.

    The normal is horizontal, facing the handle from the taking hand's side, unless the
    handle lies across the person's front (within :data:`ACROSS_DEG` of square to the
    line from the body): there "the taking hand's side" is along the handle and picks no
    side, and the person takes the handle as a hand comes to it (:func:`_across_normal`).
    ``p_world_palm`` (3,) [m] is where the hand is as it chooses (None: not known)."""
    a = np.asarray(a_world, float) / np.linalg.norm(a_world)
    up = np.array([0.0, 0.0, 1.0])
    fwd = np.asarray(p_world_grip, float) - np.asarray(p_world_body, float)
    fwd[2] = 0.0
    fwd = fwd / max(np.linalg.norm(fwd), 1e-9)
    right = np.cross(fwd, up)
    y = -a if profile.side == "right" else a
    if abs(a[2]) < 0.8:
        h = np.cross(up, a)
        h /= np.linalg.norm(h)
        side = 1.0 if profile.side == "right" else -1.0
        if abs(np.dot(h, right)) < np.sin(np.radians(ACROSS_DEG)):
            z = _across_normal(a, y, h, fwd, p_world_grip, p_world_palm)
        else:
            z = -h if side * np.dot(h, right) > 0 else h
    else:
        z = fwd - np.dot(fwd, a) * a
        z /= np.linalg.norm(z)
    z = Rotation.from_rotvec(a * profile.palm_roll_rad).apply(z)
    return np.column_stack([np.cross(y, z), y, z])


#: The handle lies across the person's front when its horizontal normal is within this
#: angle of the line from the body to the grip [deg].
ACROSS_DEG = 30.0


def _across_normal(a: Array, y: Array, h: Array, fwd: Array, p_world_grip: Array,
                   p_world_palm: Array | None) -> Array:
    """The palm normal (3,) for a handle across the person's front: of the four normals
    square to the axis (the two horizontal ones, from above, from below), the one whose
    fingers point forward or down (a hand does not take a handle with its fingers pointing
    up or back at the body), whose approach comes from the body's side, and, of those, from
    where the hand is (people take a thing from the side their hand is on). Otherwise the
    hand's approach, from 10 cm beyond the handle on the giver's side, crossed the tool:
    the reach knocked a screwdriver presented across the person out of the robot's pads."""
    up = np.array([0.0, 0.0, 1.0])
    v = np.cross(a, h)
    v /= np.linalg.norm(v)
    u = np.zeros(3)
    if p_world_palm is not None:
        d = np.asarray(p_world_grip, float) - np.asarray(p_world_palm, float)
        u = d / max(float(np.linalg.norm(d)), 1e-9)
    best, z_best = -np.inf, h
    for z in (h, -h, v, -v):
        x = np.cross(y, z)
        score = float(x @ fwd - x @ up + z @ fwd + 0.5 * z @ u)
        if score > best + 1e-9:
            best, z_best = score, z
    return z_best

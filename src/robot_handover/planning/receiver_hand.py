"""The receiver's hand: its sizes, its keypoint chain and where it holds a presented handle.

The planners' model of the receiver's hand (``planning.presentation`` keeps the robot off
it): a prediction of where a receiver holds, not the receiver's rule. The simulator's proxy
hand is built from its own copy of this shape (``sim.person.proxy_hand``; the two agree,
``tests/test_person_proxy_hand.py``), and both simulated receivers decide for themselves
where and how they hold: the proxy by its own rule with a seeded per-receiver variation
(``sim.person.proxy_grasp``), the physical person by its own (``sim.person.behaviour``).
Neither reads this module; ``eval.grasp_prediction`` measures this module's prediction
against where the receiver's palm actually is when it grasps (the episode's
``receiver_grasp_prediction_error_*`` metrics).

Hand model: a palm box and four fingers and a thumb of three capsule segments each. Sizes
follow adult anthropometry (palm breadth ~85 mm, palm length ~100 mm, finger radius
~9 mm). Palm frame ``palm``: origin at the palm centre, z out of the palm (the palm
normal), x from the wrist toward the finger tips, y toward the thumb side.

Placement on a presented handle (the receiver's rule, ``palm_orientation`` and
``palm_grasp_target``): the palm faces the handle across its axis from the receiver's
side (z along the part of the direction from the receiver's upper body to the handle
centre that is perpendicular to the handle axis; straight down when that part is small),
the thumb side y toward the functional end, and the palm centre lies against the
handle's surface at the middle of the handle, but no closer than ``PALM_CLEAR_OF_END_M``
to the handle's functional-side end (so the thumb of a hand on a short handle stays off
the robot's fingers; the hand then overhangs the butt, as people do).

The free part of the handle (``palm_grasp_target``'s ``gripper_limit_m``): a person takes
a handle away from the hand that offers it. Where the robot's gripper reaches over the
handle's axis on the handle's side (``gripper_limit_along_handle``: the nearest point, along
the axis, of the robot's collision geometry within the hand's radius about the axis), the
palm centre moves toward the butt until the hand's reach along the handle toward the
functional end (``hand_reach_along_handle_m``, 42.5 mm) plus ``PALM_CLEAR_OF_GRIPPER_M``
stays short of that point, but never so far that the palm's half breadth (42 mm) leaves the
handle at the butt: then the default placement stays and the robot's clearance checks
refuse the presentation (``palm_centre_along_handle`` holds the rule in one dimension, for
the planners and the task grasp alike).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from robot_handover.kinematics.geom_points import (  # noqa: F401  (re-exported for the planners)
    _POINTS_CACHE,
    geom_ids_on_bodies,
    geom_points_local,
    posed_geom_points,
)
from robot_handover.tools.model import ToolModel

Array = NDArray[np.float64]

#: Hand proxy dimensions [m].
PALM_HALF_EXTENTS = (0.050, 0.042, 0.013)  # length/2 (x), breadth/2 (y), thickness/2 (z)
FINGER_RADIUS = 0.0085
FINGER_LENGTHS = (0.075, 0.080, 0.075, 0.062)  # index, middle, ring, pinky
THUMB_LENGTH = 0.060
#: Finger curl at "closed" [rad] (about the finger base's y axis).
CURL_CLOSED = 1.9
FINGERS = ("index", "middle", "ring", "pinky")
#: Share of a finger's length in its three segments (proximal, middle, distal).
SEGMENT_SHARES = (0.45, 0.30, 0.25)
#: Least distance from the palm centre to the handle's functional-side end [m].
PALM_CLEAR_OF_END_M = 0.045
#: Gap kept along the handle between the receiver's hand (its functional-side edge) and the
#: nearest point of the robot's gripper when the palm moves onto the free part of the
#: handle [m]: the presentation's least hand-to-robot gap (8 mm,
#: ``PresentationConfig.hand_gap_m``; a test checks they agree). The prediction is made
#: for the gripper as it stands when the hand reaches (the presentation's pose; the
#: episode's metrics apply it to the pose at the grasp), so the tool's settling in the pads
#: needs no margin of its own here.
PALM_CLEAR_OF_GRIPPER_M = 0.008
#: Bodies whose collision geoms the receiver's hand must stay clear of (the arm's links
#: beyond the elbow and the gripper: the only ones that come near a handle at arm's length).
ROBOT_HAND_CLEAR_ROOTS = ("forearm_link", "wrist_1_link", "wrist_2_link", "wrist_3_link", "gripper/")
#: Height of the receiver's upper body (the point the palm faces the handle from) above
#: the table [m] (seated adult's chest).
RECEIVER_BODY_ABOVE_TABLE_M = 0.45
#: Gap between the palm and the handle's surface when the hand holds it [m].
PALM_SURFACE_GAP_M = 0.002


def segment_lengths() -> dict[str, float]:
    """Length [m] of each finger segment body: ``thumb1..3``, ``index1..3``, ... ``pinky1..3``."""
    out = {f"thumb{k + 1}": THUMB_LENGTH * SEGMENT_SHARES[k] for k in range(3)}
    for f, L in zip(FINGERS, FINGER_LENGTHS):
        out.update({f"{f}{k + 1}": L * SEGMENT_SHARES[k] for k in range(3)})
    return out


def _Ry(a: float) -> Array:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def _Rz(a: float) -> Array:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


_LOCAL_CACHE: dict[float, tuple[Array, dict[str, Array]]] = {}


def hand_chain_local(curl: float) -> tuple[Array, dict[str, Array]]:
    """Keypoints and segment frames of the hand proxy in the palm frame for a curl.

    Cached per curl value (the curl moves in fixed steps).

    Args:
        curl: finger flexion [rad], 0 = flat, ``CURL_CLOSED`` = closed; each of the
            three joints of a finger flexes by ``curl / 3`` toward the palm normal (+z).

    Returns:
        keypoints (21, 3) [m] in the palm frame, MediaPipe order (0 wrist; thumb 1-4 CMC,
        MCP, IP, tip; index 5-8, middle 9-12, ring 13-16, pinky 17-20: MCP, PIP, DIP, tip),
        and the pose (4, 4) of every finger segment body (origin at its proximal joint, x
        along it) in the palm frame.
    """
    if curl in _LOCAL_CACHE:
        return _LOCAL_CACHE[curl]
    hx, hy, _ = PALM_HALF_EXTENTS
    lengths = segment_lengths()
    kp = np.zeros((21, 3))
    frames: dict[str, Array] = {}
    kp[0] = [-hx, 0.0, 0.0]
    # Flexion toward +z is a rotation about -y.
    bend = _Ry(-curl / 3.0)
    ys = np.linspace(0.75 * hy, -0.75 * hy, 4)
    for f, (name, y) in enumerate(zip(FINGERS, ys)):
        p = np.array([hx, y, 0.0])
        R = np.eye(3)
        kp[5 + 4 * f] = p
        for k in range(3):
            R = R @ bend
            T = np.eye(4)
            T[:3, :3], T[:3, 3] = R, p
            frames[f"{name}{k + 1}"] = T
            p = p + R[:, 0] * lengths[f"{name}{k + 1}"]
            kp[6 + 4 * f + k] = p
    # Thumb: from the palm's thumb-side edge, pointing forward-out, opposing the fingers.
    p = np.array([-0.35 * hx, 0.65 * hy, 0.0])
    R = _Rz(0.12) @ _Ry(-0.35)
    kp[1] = p
    for k in range(3):
        R = R @ _Ry(-curl / 4.0)
        T = np.eye(4)
        T[:3, :3], T[:3, 3] = R, p
        frames[f"thumb{k + 1}"] = T
        p = p + R[:, 0] * lengths[f"thumb{k + 1}"]
        kp[2 + k] = p
    if len(_LOCAL_CACHE) > 4096:
        _LOCAL_CACHE.clear()
    _LOCAL_CACHE[curl] = (kp, frames)
    return kp, frames


@functools.lru_cache(maxsize=64)
def hand_spheres_local(curl: float, spacing_m: float = FINGER_RADIUS) -> tuple[Array, Array]:
    """The hand's volume as spheres in the palm frame: centres (N, 3) [m] and radii (N,) [m].

    Each finger segment (a capsule of ``FINGER_RADIUS`` along its x, as in the cell's
    scene) is covered by spheres of that radius from its proximal joint to its tip at most
    ``spacing_m`` apart (between two spheres the capsule's surface is under-covered by at
    most r (1 - cos(asin(spacing / 2r))), 1.1 mm at the default); the palm box by two
    layers of spheres of a quarter of its thickness in radius, at most ``spacing_m`` apart,
    inset by that radius (its edges are under-covered by at most 0.41 radii, 2.7 mm).
    Cached per argument: the arrays returned are shared and must not be modified.
    """
    _, frames = hand_chain_local(float(curl))
    lengths = segment_lengths()
    C, r = [], []
    for name, T in frames.items():
        n = int(np.ceil(lengths[name] / spacing_m)) + 1
        for s in np.linspace(0.0, 1.0, n):
            C.append(T[:3, 3] + s * lengths[name] * T[:3, 0])
            r.append(FINGER_RADIUS)
    hx, hy, hz = PALM_HALF_EXTENTS
    rp = 0.5 * hz
    nx = int(np.ceil((2 * (hx - rp)) / spacing_m)) + 1
    ny = int(np.ceil((2 * (hy - rp)) / spacing_m)) + 1
    for z in (-rp, rp):
        for x in np.linspace(-hx + rp, hx - rp, nx):
            for y in np.linspace(-hy + rp, hy - rp, ny):
                C.append(np.array([x, y, z]))
                r.append(rp)
    C_a, r_a = np.asarray(C, float), np.asarray(r, float)
    C_a.setflags(write=False)
    r_a.setflags(write=False)
    return C_a, r_a


@dataclass(frozen=True)
class HandleGeometry:
    """The tool's handle in the tool frame: centre (3,), unit axis (3,) pointing toward
    the functional end, and the handle's vertices (N, 3) [m]."""

    center: Array
    axis: Array
    vertices: Array

    @staticmethod
    def of(tool: ToolModel) -> "HandleGeometry":
        """The handle of ``tool`` (its parts with role "handle"): centre at the middle of
        the handle's extent along its principal axis. Raises ValueError without a handle."""
        handles = tool.parts_with_role("handle")
        if not handles:
            raise ValueError(f"tool {tool.name!r} has no part with role 'handle'; parts: {[p.name for p in tool.parts]}")
        V = np.concatenate([np.asarray(p.mesh.convex_hull.vertices) for p in handles])
        c = V.mean(axis=0)
        _, _, Vt = np.linalg.svd(V - c, full_matrices=False)
        a = Vt[0]
        others = [p for p in tool.parts if p.role != "handle"]
        if others:
            rest = np.concatenate([np.asarray(p.mesh.vertices) for p in others]).mean(axis=0)
            if np.dot(rest - c, a) < 0:
                a = -a
        # Centre along the axis: middle of the handle's extent.
        t = (V - c) @ a
        c = c + a * 0.5 * (t.max() + t.min())
        return HandleGeometry(c, a, V)


def palm_orientation(T_world_tool: Array, handle: HandleGeometry, p_world_body: Array) -> Array:
    """Palm orientation R_world_palm (3, 3) on the presented handle: z toward the handle
    across its axis from the receiver's upper body ``p_world_body`` (3,) [m] (straight down
    when the body lies nearly along the axis), y (thumb side) toward the functional end,
    x = y × z toward the finger tips."""
    a = T_world_tool[:3, :3] @ handle.axis
    c = T_world_tool[:3, :3] @ handle.center + T_world_tool[:3, 3]
    v = c - np.asarray(p_world_body, float)
    v_perp = v - np.dot(v, a) * a
    if np.linalg.norm(v_perp) < 0.3 * np.linalg.norm(v):
        down = np.array([0.0, 0.0, -1.0])
        v_perp = down - np.dot(down, a) * a
    z = v_perp / np.linalg.norm(v_perp)
    x = np.cross(a, z)
    return np.column_stack([x, a, z])


@functools.lru_cache(maxsize=1)
def hand_reach_along_handle_m() -> float:
    """How far the hand reaches from the palm centre along the handle toward the functional
    end [m] (palm y, the thumb side), over the curl range: the largest ``y + r`` of the hand's
    spheres (``hand_spheres_local``) at 9 curls from flat to ``CURL_CLOSED`` (42.5 mm: the
    flat thumb's tip 34.0 mm plus the finger radius; the palm's half breadth is 42 mm)."""
    best = 0.0
    for curl in np.linspace(0.0, CURL_CLOSED, 9):
        C, r = hand_spheres_local(float(curl))
        best = max(best, float(np.max(C[:, 1] + r)))
    # The keypoint chain's tips lie on the capsules' axes: their end caps reach r beyond.
    kp, _ = hand_chain_local(0.0)
    return max(best, float(np.max(kp[:, 1])) + FINGER_RADIUS)


def palm_centre_along_handle(t_start_m: float, t_end_m: float, gripper_limit_m: float | None = None,
                             clear_of_end_m: float = PALM_CLEAR_OF_END_M, reach_m: float | None = None,
                             gap_m: float = PALM_CLEAR_OF_GRIPPER_M,
                             half_breadth_m: float = PALM_HALF_EXTENTS[1]) -> float:
    """The palm centre's coordinate along the handle axis [m] for a handle spanning
    ``t_start_m`` (butt) to ``t_end_m`` (functional side) on that axis (any origin; the axis
    points toward the functional end).

    Default: the handle's middle, but at least ``clear_of_end_m`` short of ``t_end_m``.
    With ``gripper_limit_m`` (the robot's nearest point on the handle's side, same axis): the
    palm centre moves toward the butt to ``gripper_limit_m - reach_m - gap_m`` when the
    default would bring the hand's edge (centre + ``reach_m``, default
    ``hand_reach_along_handle_m()``) closer than ``gap_m`` to it, but only while the palm's
    half breadth still lies on the handle (centre >= ``t_start_m + half_breadth_m``); else
    the default stays (and the robot's clearance checks refuse the hand there)."""
    reach = hand_reach_along_handle_m() if reach_m is None else float(reach_m)
    t = min(0.5 * (t_start_m + t_end_m), t_end_m - clear_of_end_m)
    if gripper_limit_m is None or not np.isfinite(gripper_limit_m):
        return float(t)
    t_free = float(gripper_limit_m) - reach - gap_m
    if t_free < t and t_free >= t_start_m + half_breadth_m:
        return t_free
    return float(t)


def palm_grasp_target(T_world_tool: Array, handle: HandleGeometry, R_world_palm: Array,
                      gripper_limit_m: float | None = None) -> Array:
    """Where the palm centre goes to hold the handle (3,) [m]: against the handle's surface
    on the side the palm (``R_world_palm``, its z toward the handle) faces, along the handle
    at ``palm_centre_along_handle``: the middle of the handle but at least
    ``PALM_CLEAR_OF_END_M`` from its functional-side end, moved toward the butt onto the
    handle's free part when ``gripper_limit_m`` (axis coordinate [m] from ``handle.center``
    along ``handle.axis``, tool frame: ``gripper_limit_along_handle``) says where the robot's
    gripper begins."""
    z = R_world_palm[:, 2]
    t = (handle.vertices - handle.center) @ handle.axis
    c_tool = handle.center + handle.axis * palm_centre_along_handle(float(t.min()), float(t.max()), gripper_limit_m)
    c = T_world_tool[:3, :3] @ c_tool + T_world_tool[:3, 3]
    Vw = handle.vertices @ T_world_tool[:3, :3].T + T_world_tool[:3, 3]
    reach = float(np.max((Vw - c) @ (-z)))
    return c - z * (reach + PALM_HALF_EXTENTS[2] + PALM_SURFACE_GAP_M)


#: Radial bin of the hand's front profile about the handle axis [m].
HAND_PROFILE_BIN_M = 0.002


def hand_front_profile(T_world_tool: Array, handle: HandleGeometry, R_world_palm: Array) -> Array:
    """The hand's reach along the handle toward the functional end by distance from the
    handle's axis: (B,) [m] from the palm centre, bin k covering distances
    [k, k + 1) * ``HAND_PROFILE_BIN_M`` [m]; -inf where the hand has no volume at that
    distance. The hand holds the handle (the default placement; moving it along the axis
    leaves the profile unchanged) and is swept about the axis (conservative: a robot part
    on the far side of the handle counts as if it lay on the hand's side); its spheres
    (``hand_spheres_local``) at 9 curls from flat to ``CURL_CLOSED``. The largest entry is
    ``hand_reach_along_handle_m()`` up to the bins' rounding."""
    p = palm_grasp_target(T_world_tool, handle, R_world_palm)
    a = T_world_tool[:3, :3] @ handle.axis
    t_list, rad_list, r_list = [], [], []
    for curl in np.linspace(0.0, CURL_CLOSED, 9):
        C, r = hand_spheres_local(float(curl))
        d = C @ R_world_palm.T   # from the palm centre
        t = d @ a
        p_rel = d + p - (T_world_tool[:3, :3] @ handle.center + T_world_tool[:3, 3])
        rad = np.linalg.norm(p_rel - np.outer(p_rel @ a, a), axis=1)
        t_list.append(t), rad_list.append(rad), r_list.append(r)
    t, rad, r = np.concatenate(t_list), np.concatenate(rad_list), np.concatenate(r_list)
    b = HAND_PROFILE_BIN_M
    nb = int(np.ceil(float(np.max(rad + r)) / b)) + 1
    # Each sphere reaches only the bins its radial interval [rad - r, rad + r] meets: the
    # window of bins from floor((rad - r) / b) - 1 to floor((rad + r) / b) + 1 holds all of
    # them (the others get -inf below in any case), so the profile is evaluated on those
    # (sphere, bin) pairs only.
    k0 = np.floor((rad - r) / b).astype(int) - 1
    width = int(np.max(np.floor((rad + r) / b).astype(int) + 1 - k0)) + 1
    k = k0[:, None] + np.arange(width)[None, :]
    valid = (k >= 0) & (k < nb)
    lo = k * b
    hi = lo + b
    # Nearest distance of each sphere's centre radius to each bin's interval.
    dr = np.maximum(0.0, np.maximum(lo - rad[:, None], rad[:, None] - hi))
    inside = valid & (dr < r[:, None])
    vals = t[:, None] + np.sqrt(np.clip(r[:, None] ** 2 - dr ** 2, 0.0, None))
    front = np.full(nb, -np.inf)
    np.maximum.at(front, k[inside], vals[inside])
    return front


def gripper_limit_along_handle(T_world_tool: Array, handle: HandleGeometry, R_world_palm: Array,
                               P_world_robot: Array) -> float | None:
    """Where the robot begins along the handle's axis, from the handle's side, as the hand
    meets it [m] (axis coordinate from ``handle.center`` along ``handle.axis``, tool frame),
    for ``palm_grasp_target``'s ``gripper_limit_m``: over the robot's points ``P_world_robot``
    (N, 3) [m, world] (its collision geoms' hull vertices, ``geom_points_local``) that lie
    within the hand's reach about the axis, the least ``t_p - front(d_p) + reach`` (t_p the
    point's axis coordinate, d_p its distance from the axis, ``front`` the hand's reach at
    that distance, ``hand_front_profile``, ``reach = hand_reach_along_handle_m()``). A palm
    centre at ``limit - reach - gap`` then keeps every such point at least ``gap`` ahead of
    the hand's volume at the point's distance from the axis (a point where only the fingers
    reach, behind the palm's edge, counts as far as the fingers lie behind it). None when no
    point lies within the hand's reach about the axis."""
    P = np.asarray(P_world_robot, float).reshape(-1, 3)
    if P.size == 0:
        return None
    front = hand_front_profile(T_world_tool, handle, R_world_palm)
    a = T_world_tool[:3, :3] @ handle.axis
    c = T_world_tool[:3, :3] @ handle.center + T_world_tool[:3, 3]
    d = P - c
    t = d @ a
    k = (np.linalg.norm(d - np.outer(t, a), axis=1) / HAND_PROFILE_BIN_M).astype(int)
    ok = k < len(front)
    if not np.any(ok):
        return None
    f = front[k[ok]]
    hit = np.isfinite(f)
    if not np.any(hit):
        return None
    return float(np.min(t[ok][hit] - f[hit])) + hand_reach_along_handle_m()


def hand_clear_geom_ids(model: object) -> Array:
    """Ids (M,) of ``model``'s collision geoms (contype or conaffinity set) on the bodies of
    ``ROBOT_HAND_CLEAR_ROOTS`` (a name ending in "/" is a prefix)."""
    return geom_ids_on_bodies(model, ROBOT_HAND_CLEAR_ROOTS)


#: Horizontal distance of the receiver's upper body behind the resting palm, along the
#: robot base → palm direction, assumed when the body is not observed [m] (the cell's
#: default receiver: palm at rest (0.50, 0.72), body at (0.50, 0.95)).
RECEIVER_BODY_BEHIND_PALM_M = 0.23


def default_receiver_body(p_world_palm: Array, p_world_base: Array, table_height_m: float) -> Array:
    """The receiver's upper body (3,) [m] when it is not observed: ``RECEIVER_BODY_BEHIND_PALM_M``
    beyond the palm ``p_world_palm`` (3,) on the horizontal line from the robot base
    ``p_world_base`` (3,), ``RECEIVER_BODY_ABOVE_TABLE_M`` above the table."""
    palm = np.asarray(p_world_palm, float)
    u = palm[:2] - np.asarray(p_world_base, float)[:2]
    n = float(np.linalg.norm(u))
    u = np.array([0.0, 1.0]) if n < 1e-9 else u / n
    xy = palm[:2] + RECEIVER_BODY_BEHIND_PALM_M * u
    return np.array([xy[0], xy[1], table_height_m + RECEIVER_BODY_ABOVE_TABLE_M])

"""The receiver's hand: its sizes, its keypoint chain and where it holds a presented handle.

One source for the hand geometry used by the simulated receiver (``sim.receiver``,
``sim.cell``, which re-export these names) and by the planners that keep the robot off
the receiver's hand (``planning.presentation``): the planner assumes exactly the palm
placement and the finger volumes the cell produces.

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
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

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


def palm_grasp_target(T_world_tool: Array, handle: HandleGeometry, R_world_palm: Array) -> Array:
    """Where the palm centre goes to hold the handle (3,) [m]: against the handle's surface
    on the side the palm (``R_world_palm``, its z toward the handle) faces, at the middle of
    the handle but at least ``PALM_CLEAR_OF_END_M`` from its functional-side end."""
    z = R_world_palm[:, 2]
    c_tool = handle.center.copy()
    t_end = float(np.max((handle.vertices - handle.center) @ handle.axis))
    c_tool -= handle.axis * max(0.0, PALM_CLEAR_OF_END_M - t_end)
    c = T_world_tool[:3, :3] @ c_tool + T_world_tool[:3, 3]
    Vw = handle.vertices @ T_world_tool[:3, :3].T + T_world_tool[:3, 3]
    reach = float(np.max((Vw - c) @ (-z)))
    return c - z * (reach + PALM_HALF_EXTENTS[2] + PALM_SURFACE_GAP_M)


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

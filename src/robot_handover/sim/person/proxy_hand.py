"""The proxy receiver hand's shape, as the simulator builds it: a palm box and four fingers
and a thumb of three capsule segments each, and its keypoint chain.

The simulator's own definition (``sim.receiver``, ``sim.scene`` and ``sim.cell`` build and
drive the proxy from it). The robot's planner keeps its own model of the receiver's hand in
``planning.receiver_hand``; the two agree today (``tests/test_person_proxy_hand.py``) but
neither reads the other, so a planner that assumes a hand the cell does not build shows up
as an error in the cell, not as an agreement by construction.

Sizes follow adult anthropometry (palm breadth ~85 mm, palm length ~100 mm, finger radius
~9 mm). Palm frame ``palm``: origin at the palm centre, z out of the palm (the palm normal),
x from the wrist toward the finger tips, y toward the thumb side.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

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

"""A parametric 21-keypoint hand, for simulated receivers and tests.

The hand frame ``hand``: origin at the wrist, y from the wrist toward the middle
finger, z out of the palm, x = y × z (toward the thumb for a right hand).
Finger joints flex about the hand's x axis, toward the palm side (+z). Segment
lengths are those of an average adult hand (hand length ≈ 0.19 m).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from robot_handover.geometry.transforms import transform_points

Array = NDArray[np.float64]

#: MCP joint positions in the hand frame [m] (index, middle, ring, pinky).
_MCP = {"index": (0.024, 0.085, 0.0), "middle": (0.004, 0.089, 0.0), "ring": (-0.015, 0.084, 0.0), "pinky": (-0.032, 0.075, 0.0)}
#: Phalanx lengths (proximal, middle, distal) [m].
_PHALANX = {"index": (0.040, 0.024, 0.020), "middle": (0.045, 0.028, 0.021), "ring": (0.042, 0.026, 0.020), "pinky": (0.032, 0.019, 0.018)}
_ORDER = ("index", "middle", "ring", "pinky")

#: Joint flexions (MCP, PIP, DIP) [deg] per pose of a finger.
EXTENDED = (5.0, 5.0, 3.0)
CURLED = (85.0, 100.0, 60.0)


def finger_chain(mcp: Array, lengths: tuple[float, float, float], flex_deg: tuple[float, float, float]) -> Array:
    """(4, 3) MCP, PIP, DIP, tip of a finger flexing about the hand's x axis toward +z."""
    pts = [np.asarray(mcp, float)]
    ang = 0.0
    for L, f in zip(lengths, flex_deg):
        ang += np.deg2rad(f)
        pts.append(pts[-1] + L * np.array([0.0, np.cos(ang), np.sin(ang)]))
    return np.array(pts)


def hand_keypoints(
    finger_flex: dict[str, tuple[float, float, float]] | None = None,
    thumb_out: bool = True,
    T_world_hand: Array | None = None,
    scale: float = 1.0,
) -> Array:
    """21 keypoints (21, 3) [m] in the world (MediaPipe order) of a right hand.

    Args:
        finger_flex: (MCP, PIP, DIP) flexion [deg] per finger name; missing fingers extended.
        thumb_out: thumb abducted away from the palm (True) or folded across it (False).
        T_world_hand: pose of the hand frame (identity when None).
        scale: size factor (1 = average adult).
    """
    flex = {f: EXTENDED for f in _ORDER}
    flex.update(finger_flex or {})
    k = np.zeros((21, 3))
    # Thumb: CMC near the wrist on the thumb side; out = along (x, y) diagonal, folded = across the palm.
    cmc = np.array([0.022, 0.028, 0.0])
    d = np.array([0.75, 0.66, 0.0]) if thumb_out else np.array([-0.55, 0.55, 0.63])
    d /= np.linalg.norm(d)
    k[1] = cmc
    k[2] = cmc + 0.040 * d
    k[3] = k[2] + 0.032 * d
    k[4] = k[3] + 0.028 * d
    for i, f in enumerate(_ORDER):
        k[5 + 4 * i : 9 + 4 * i] = finger_chain(np.array(_MCP[f]), _PHALANX[f], flex[f])
    k *= scale
    return k if T_world_hand is None else transform_points(T_world_hand, k)


def gesture_keypoints(gesture: str, T_world_hand: Array | None = None, scale: float = 1.0) -> Array:
    """Keypoints (21, 3) of "open_palm", "fist" or "pointing"."""
    if gesture == "open_palm":
        return hand_keypoints({}, True, T_world_hand, scale)
    if gesture == "fist":
        return hand_keypoints({f: CURLED for f in _ORDER}, False, T_world_hand, scale)
    if gesture == "pointing":
        return hand_keypoints({f: CURLED for f in _ORDER[1:]}, False, T_world_hand, scale)
    raise ValueError(f"unknown gesture {gesture!r}; expected 'open_palm', 'fist' or 'pointing'")

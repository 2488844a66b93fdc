"""The receiver's hand state from 21 keypoints (001 §V-A).

Keypoints are in the MediaPipe order: 0 wrist; thumb 1 CMC, 2 MCP, 3 IP, 4 tip;
index 5 MCP, 6 PIP, 7 DIP, 8 tip; middle 9–12; ring 13–16; pinky 17–20.

* palm centre: the geometric centre of the six palm keypoints H_p = {0, 1, 5, 9, 13, 17};
* hand sphere: centred there, radius of an adult hand;
* palm normal: from the plane of the wrist→index-base and wrist→pinky-base vectors,
  n = (h5 − h0) × (h17 − h0) / ‖·‖; for a right hand this points out of the palm (for a
  left hand, out of the back, so it is negated);
* the palm faces the camera when n points toward the camera centre;
* gesture by a rule-based classifier on the finger joints: the paper uses MediaPipe's
  gesture classifier (8 classes); the three the handover needs are recognised here from
  geometry alone so that any keypoint source (simulated, MediaPipe, another tracker) works.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from robot_handover.perception.results import REASON_HAND_LOST, REASON_HAND_STALE, HandState
from robot_handover.refusal import Refusal
from robot_handover.signals import HandObservation

Array = NDArray[np.float64]

#: The six palm keypoints (wrist, thumb CMC, and the four finger MCPs) of 001 §V-A.
PALM_KEYPOINTS = (0, 1, 5, 9, 13, 17)
#: (MCP, PIP, DIP, tip) of index, middle, ring and pinky.
FINGERS = {"index": (5, 6, 7, 8), "middle": (9, 10, 11, 12), "ring": (13, 14, 15, 16), "pinky": (17, 18, 19, 20)}
THUMB = (1, 2, 3, 4)

OPEN_PALM = "open_palm"
FIST = "fist"
POINTING = "pointing"
UNKNOWN = "unknown"


@dataclass(frozen=True)
class HandConfig:
    """Parameters of :func:`hand_state`.

    Attributes:
        sphere_radius_m: radius of the hand sphere [m]: half an adult hand's length
            (≈ 0.19 m, wrist crease to middle fingertip; 001 sets it "to approximate the size of
            an adult human hand").
        handedness: "right" or "left" (the sign of the palm normal).
        max_age_s: an observation older than this (its stamp vs. ``t_now``) is stale [s].
        extended_ratio: a finger is extended when ‖tip − wrist‖ > this × ‖PIP − wrist‖.
        straight_cos: … and the PIP→tip direction is within acos(this) of the MCP→PIP direction.
        thumb_out_ratio: the thumb is out when its tip lies beyond the index MCP, away from the
            pinky, by more than this × the palm width (‖index MCP − pinky MCP‖).
    """

    sphere_radius_m: float = 0.095
    handedness: str = "right"
    max_age_s: float = 0.25
    extended_ratio: float = 1.12
    straight_cos: float = 0.6
    thumb_out_ratio: float = 0.3

    def __post_init__(self) -> None:
        if self.handedness not in ("right", "left"):
            raise ValueError(f"handedness must be 'right' or 'left', got {self.handedness!r}")
        if self.sphere_radius_m <= 0:
            raise ValueError(f"sphere_radius_m must be > 0, got {self.sphere_radius_m}")


def palm_centre(keypoints_world: Array) -> Array:
    """Mean (3,) [m] of the six palm keypoints (001 §V-A); NaN if any is missing."""
    return np.asarray(keypoints_world, float)[list(PALM_KEYPOINTS)].mean(axis=0)


def palm_normal(keypoints_world: Array, handedness: str = "right") -> Array:
    """Unit normal (3,) of the plane (wrist→index MCP) × (wrist→pinky MCP), out of the palm."""
    k = np.asarray(keypoints_world, float)
    n = np.cross(k[5] - k[0], k[17] - k[0])
    norm = np.linalg.norm(n)
    if not np.isfinite(norm) or norm < 1e-9:
        return np.full(3, np.nan)
    n = n / norm
    return n if handedness == "right" else -n


def finger_extended(keypoints_world: Array, finger: str, config: HandConfig = HandConfig()) -> bool:
    """Whether a finger ("index", "middle", "ring", "pinky") is straight and pointing away."""
    k = np.asarray(keypoints_world, float)
    mcp, pip, _, tip = (k[i] for i in FINGERS[finger])
    w = k[0]
    far = np.linalg.norm(tip - w) > config.extended_ratio * np.linalg.norm(pip - w)
    a, b = pip - mcp, tip - pip
    straight = a @ b > config.straight_cos * np.linalg.norm(a) * np.linalg.norm(b)
    return bool(far and straight)


def thumb_out(keypoints_world: Array, config: HandConfig = HandConfig()) -> bool:
    """Whether the thumb tip is away from the palm (open hand) rather than folded over it.

    Measured along the palm's lateral axis (pinky MCP → index MCP), so that the test does not
    depend on the hand's pose or size.
    """
    k = np.asarray(keypoints_world, float)
    lateral = k[5] - k[17]
    width = np.linalg.norm(lateral)
    return bool((k[4] - k[5]) @ (lateral / width) > config.thumb_out_ratio * width)


def classify_gesture(keypoints_world: Array, config: HandConfig = HandConfig()) -> str:
    """Rule-based gesture label: "open_palm" (four fingers extended and the thumb out),
    "fist" (no finger extended), "pointing" (only the index extended), else "unknown"."""
    k = np.asarray(keypoints_world, float)
    if k.shape != (21, 3) or not np.all(np.isfinite(k)):
        return UNKNOWN
    ext = {f: finger_extended(k, f, config) for f in FINGERS}
    n_ext = sum(ext.values())
    if n_ext == 4 and thumb_out(k, config):
        return OPEN_PALM
    if n_ext == 0:
        return FIST
    if ext["index"] and n_ext == 1:
        return POINTING
    return UNKNOWN


def hand_state(
    obs: HandObservation,
    config: HandConfig = HandConfig(),
    t_now: float | None = None,
    p_world_camera: Array | None = None,
) -> HandState:
    """The hand state of one observation (never raises for a lost hand).

    Args:
        obs: 21 keypoints in the world with their time stamp.
        config: sphere radius, handedness, staleness and gesture thresholds.
        t_now: the current time [s]; when given, an observation older than ``max_age_s`` is
            reported as stale (not ok).
        p_world_camera: (3,) camera centre [m] for the palm-facing test (False when None).
    Returns:
        A :class:`HandState`; not ok with ``hand_lost`` when the hand is not tracked or a palm
        keypoint is missing, ``hand_stale`` when the observation is too old.
    """
    k = np.asarray(obs.keypoints_world, dtype=float)
    if k.shape != (21, 3):
        raise ValueError(f"keypoints_world must be (21, 3), got {k.shape}")
    if not obs.valid or not np.all(np.isfinite(k[list(PALM_KEYPOINTS)])):
        return HandState(False, t=obs.t, refusal=Refusal(REASON_HAND_LOST))
    if t_now is not None and t_now - obs.t > config.max_age_s:
        return HandState(False, t=obs.t, refusal=Refusal(REASON_HAND_STALE, f"{t_now - obs.t:.3f} s old",
                                                      {"age_s": t_now - obs.t}))
    p = palm_centre(k)
    n = palm_normal(k, config.handedness)
    facing = bool(p_world_camera is not None and np.all(np.isfinite(n)) and n @ (np.asarray(p_world_camera) - p) > 0)
    return HandState(
        ok=True, reason="", t=obs.t, keypoints_world=k.copy(), p_world_palm=p, radius_m=config.sphere_radius_m,
        n_world_palm=n, palm_faces_camera=facing, gesture=classify_gesture(k, config),
    )

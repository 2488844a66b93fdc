"""Hand-tracking backends behind one interface (001 §V-A).

* :class:`SimHandTracker` — the cell's ground-truth keypoints with configurable
  Gaussian noise, latency and dropouts (seeded).
* :class:`MediaPipeHandTracker` — the legacy MediaPipe Hands solution on the RGB
  frame (its wheel ships the models and runs offline), each 2D landmark lifted to
  3D with the depth image (001 §V-A via §IV-D, eqs 4–6). Optional extra ``hands``:
  ``pip install robot-handover[hands]`` (``mediapipe==0.10.14``); imported lazily.

Both return a :class:`HandObservation` (21 world keypoints, stamp, valid); the
hand state follows from :func:`robot_handover.perception.hand.hand_state`.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from robot_handover.perception.cloud import pixel_to_world, project
from robot_handover.perception.hand import PALM_KEYPOINTS
from robot_handover.signals import CameraIntrinsics, HandObservation, RGBDFrame

Array = NDArray[np.float64]


class HandTracker(Protocol):
    """A source of hand observations."""

    def track(self, t: float, frame: RGBDFrame | None, truth: HandObservation | None) -> HandObservation:
        """The observation available at time ``t`` [s] (the frame, the truth, or both may be used)."""


def lost(t: float) -> HandObservation:
    """An observation of no hand at time ``t``."""
    return HandObservation(t=t, keypoints_world=np.full((21, 3), np.nan), valid=False)


@dataclass(frozen=True)
class SimHandConfig:
    """The simulated tracker's imperfections.

    Attributes:
        noise_m: standard deviation of the Gaussian noise on every keypoint coordinate [m]
            (MediaPipe + depth lifting: ~5–10 mm at 1 m).
        latency_s: the tracker reports the truth of ``latency_s`` ago (MediaPipe on a CPU:
            ~30–60 ms, camera included).
        dropout: probability that a frame has no detection.
        seed: seed of the noise and dropouts.
        blackout_s: (start, end) [s]: no detection at all in this window (the hand leaves
            the camera's view, or is occluded), for fault tests; None: none.
    """

    noise_m: float = 0.0
    latency_s: float = 0.0
    dropout: float = 0.0
    seed: int = 0
    blackout_s: tuple[float, float] | None = None

    def __post_init__(self) -> None:
        if self.noise_m < 0 or self.latency_s < 0:
            raise ValueError(f"noise_m and latency_s must be >= 0, got {self.noise_m}, {self.latency_s}")
        if not 0.0 <= self.dropout <= 1.0:
            raise ValueError(f"dropout must be in [0, 1], got {self.dropout}")


class SimHandTracker:
    """Ground truth with noise, latency and dropouts; optionally limited to a camera's view.

    With ``camera`` = (intrinsics, T_world_camera), a hand whose palm centre projects outside
    the image (or lies behind the camera) is not seen: the hand left the frame.
    """

    def __init__(
        self, config: SimHandConfig = SimHandConfig(), camera: tuple[CameraIntrinsics, Array] | None = None
    ) -> None:
        self.config = config
        self.camera = camera
        self._rng = np.random.default_rng(config.seed)
        self._history: deque[HandObservation] = deque()

    def in_view(self, keypoints_world: Array) -> bool:
        """Whether the palm centre is inside the camera's image (always True without a camera)."""
        if self.camera is None:
            return True
        intr, T_world_camera = self.camera
        p = np.asarray(keypoints_world, float)[list(PALM_KEYPOINTS)].mean(axis=0)
        R, t = np.asarray(T_world_camera)[:3, :3], np.asarray(T_world_camera)[:3, 3]
        p_cam = R.T @ (p - t)
        if not np.all(np.isfinite(p_cam)) or p_cam[2] <= 0:
            return False
        u, v = project(p_cam[None], intr)[0]
        return bool(0 <= u < intr.width and 0 <= v < intr.height)

    def track(self, t: float, frame: RGBDFrame | None, truth: HandObservation | None) -> HandObservation:
        """The truth of ``latency_s`` ago (or the oldest one kept), noised; invalid on a dropout."""
        if truth is not None:
            self._history.append(truth)
        t_seen = t - self.config.latency_s
        while len(self._history) > 1 and self._history[1].t <= t_seen + 1e-12:
            self._history.popleft()
        if not self._history or self._history[0].t > t_seen + 1e-12:
            return lost(t_seen)
        obs = self._history[0]
        b = self.config.blackout_s
        if b is not None and b[0] <= t < b[1]:
            return lost(obs.t)
        if not obs.valid or not self.in_view(obs.keypoints_world) or self._rng.random() < self.config.dropout:
            return lost(obs.t)
        k = np.asarray(obs.keypoints_world, float)
        if self.config.noise_m > 0:
            k = k + self._rng.normal(scale=self.config.noise_m, size=k.shape)
        return HandObservation(t=obs.t, keypoints_world=k, valid=True)


EXTRA_MESSAGE = (
    "the mediapipe hand tracker needs the optional extra 'hands': pip install robot-handover[hands] "
    "(mediapipe==0.10.14)"
)


def _import_mediapipe() -> Any:
    try:
        import mediapipe as mp  # noqa: PLC0415 (optional, heavy)
    except ImportError as exc:
        raise ImportError(EXTRA_MESSAGE) from exc
    return mp


@dataclass(frozen=True)
class MediaPipeConfig:
    """Settings of the MediaPipe Hands solution.

    Attributes:
        static_image_mode: detect on every frame (True) or track between frames (False).
        model_complexity: 0 (lite) or 1 (full).
        min_detection_confidence, min_tracking_confidence: MediaPipe's thresholds (defaults 0.5).
        depth_window_px: half size of the patch whose median depth lifts a landmark.
    """

    static_image_mode: bool = False
    model_complexity: int = 1
    min_detection_confidence: float = 0.5
    min_tracking_confidence: float = 0.5
    depth_window_px: int = 2


class MediaPipeHandTracker:
    """MediaPipe Hands (legacy solution) on the RGB frame, lifted to 3D with the depth."""

    def __init__(self, config: MediaPipeConfig = MediaPipeConfig()) -> None:
        mp = _import_mediapipe()
        self.config = config
        self._hands = mp.solutions.hands.Hands(
            static_image_mode=config.static_image_mode, max_num_hands=1, model_complexity=config.model_complexity,
            min_detection_confidence=config.min_detection_confidence,
            min_tracking_confidence=config.min_tracking_confidence,
        )
        #: 21 (u, v) pixels of the last detection, NaN when none.
        self.last_pixels: Array = np.full((21, 2), np.nan)

    def track(self, t: float, frame: RGBDFrame | None, truth: HandObservation | None = None) -> HandObservation:
        """Landmarks on ``frame.rgb`` lifted with ``frame.depth``; invalid when no hand is found."""
        if frame is None:
            return lost(t)
        rgb = np.ascontiguousarray(frame.rgb, dtype=np.uint8)
        res = self._hands.process(rgb)
        if not res.multi_hand_landmarks:
            self.last_pixels = np.full((21, 2), np.nan)
            return lost(frame.t)
        h, w = rgb.shape[:2]
        lm = res.multi_hand_landmarks[0].landmark
        uv = np.array([[p.x * w, p.y * h] for p in lm], dtype=float)
        self.last_pixels = uv
        depth = np.asarray(frame.depth, float)
        k = np.array([pixel_to_world(u, v, depth, frame, self.config.depth_window_px) for u, v in uv])
        return HandObservation(t=frame.t, keypoints_world=k, valid=bool(np.any(np.isfinite(k[:, 0]))))

    def close(self) -> None:
        """Release MediaPipe's graph."""
        self._hands.close()


def make_hand_tracker(name: str, camera: tuple[CameraIntrinsics, Array] | None = None, **kwargs: Any) -> HandTracker:
    """A tracker by name: "sim" (kwargs: SimHandConfig fields; ``camera`` limits it to the view)
    or "mediapipe" (MediaPipeConfig fields)."""
    if name == "sim":
        return SimHandTracker(SimHandConfig(**kwargs), camera)
    if name == "mediapipe":
        return MediaPipeHandTracker(MediaPipeConfig(**kwargs))
    raise ValueError(f"unknown hand tracker {name!r}; expected 'sim' or 'mediapipe'")

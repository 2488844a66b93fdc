"""Danger / handle / grasp keypoints of an object, its box model, grasp angle α and aperture β (001 §IV).

The paper predicts the three affordance keypoints with a learned detector (YOLOv8
Pose) and defines each keypoint as the mean pixel of the part with that label
(eqs 1–3). Any detector implements :class:`KeypointDetector`; the one here,
:class:`GeometricKeypointDetector`, needs no training: it labels the object's
cluster from its shape alone and then applies the paper's definition (the keypoint
is the mean of the part's pixels, and of its 3D points).

Shape rule (documented deviation — the paper learns the labels): along the
object's principal axis in the table plane the cross-section is profiled — width
w in the plane, vertical thickness t (extent of the seen points' heights) and top
height h above the table — the two ends (outer ``end_fraction`` of the length
each) are compared, and the handle end is chosen as:

1. the other end when one end's cross-section is thinner than any graspable
   handle (max(w, t) below ``shaft_max_size_m``: a screwdriver's shaft, an awl's tip)
   and the other end's cross-section is handle-like, neither a plate lying flat nor
   a plate or rod standing up: its width and top height are similar,
   min(w, h) / max(w, h) at least ``handle_min_aspect`` (the top height, not the seen
   thickness t: only the upper part of a round handle lifts off the table by more than
   the depth noise, so t reads a third to a half of its diameter). A thin end opposite
   a flat or tall end is no shaft but a thin handle (a spoon on its side with the bowl
   up, an Allen key with the bent arm up or lying across: rule 2 decides);
2. the smaller end when one end's cross-section max(w, t) is much bigger
   (ratio above ``head_size_ratio``): the working end is a head, bowl or wide blade
   (hammer, mallet, spoon, ladle, spatula, wrench); max(w, t) rather than w keeps the
   rule when a tool lies on its side;
3. of ends of a similar size, the rounder one when one cross-section is round
   (aspect ≥ ``round_min_aspect``) and the other flat (aspect ≤ ``flat_max_aspect``):
   a handle fills the hand, a blade is a plate whichever way it lies (a knife on its
   back, blade up);
4. otherwise the end whose top is higher: a handle is bulkier than a blade lying
   flat or the jaws of pliers (knife, chisel, pliers, small screwdrivers); the
   narrower end when the tops are level.

The handle/danger boundary is the change point of the (log width, log height)
profile (least-squares two-segment fit). The *grasp* part (001: "the part best
suited for robot grasping") is the band of ``grasp_band_m`` at the boundary, on the
handle side: the gripper holds the neck, leaving the handle free for the person
and staying away from the working end.

Box model (001 §IV-D): x along the major axis from the handle to the danger end,
z the table normal, dimensions from the cluster's extents. Grasp angle α: the
angle between the projection of δ = danger − grasp on the world X–Y plane and the
world Y axis (positive about +Z). Aperture β: the paper sets it to "the maximum
width of any graspable object": ``aperture_m`` (the gripper's widest opening).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from robot_handover.perception.results import (
    REASON_CLUSTER_TOO_SMALL,
    AffordanceResult,
    BoxModel,
    ObjectCandidate,
)
from robot_handover.refusal import Refusal
from robot_handover.signals import RGBDFrame

Array = NDArray[np.float64]


class KeypointDetector(Protocol):
    """Anything that finds the affordance keypoints of one object in one frame."""

    def detect(self, candidate: ObjectCandidate, plane_world: Array, frame: RGBDFrame | None = None) -> AffordanceResult:
        """Keypoints of ``candidate`` (its cluster) lying on the table ``plane_world`` (4,)."""


@dataclass(frozen=True)
class KeypointConfig:
    """Parameters of :class:`GeometricKeypointDetector`.

    Attributes:
        end_fraction: each end is this fraction of the object's length.
        shaft_max_size_m: an end whose cross-section max(w, t) is below this is a shaft or tip,
            never a handle [m] (handles are ≥ ~10 mm across; screwdriver shafts 3–8 mm).
        head_size_ratio: an end this many times bigger (max(w, t)) than the other is the head.
        handle_min_aspect: rule 1 needs the other end's min(w, h) / max(w, h) at least this. Seen
            in the rendered scenes: screwdriver handles 0.65–0.86; a spoon's bowl on its side
            0.27, an Allen key's bent arm standing up 0.17 or lying across 0.3.
        round_min_aspect: rule 3: an end at least this round (aspect min(w, t) / max(w, t)) ...
        flat_max_aspect: ... against an end at most this flat is the handle (a blade is ≤ 0.2
            as thick as wide; seen through the depth noise its aspect stays ≤ 0.55).
        level_ratio: tops within this ratio are level (rule 4 then takes the narrower end).
        lifted_min_height_m: points higher than this above the table are seen by depth (the
            segmentation's ``min_height_m``); the thickness uses them when an end has enough [m].
        grasp_band_m: length of the grasp part at the handle/danger boundary [m] (about the
            width of a 2F-85 finger pad pair with margin).
        min_points: fewer cluster points → not ok.
        min_length_m: a shorter object has no parts to tell apart [m].
        bin_m: profile bin length along the axis [m].
        aperture_m: gripper aperture β [m] (001: "the maximum width of any graspable object";
            the Robotiq 2F-85 opens 85 mm).
    """

    end_fraction: float = 0.3
    shaft_max_size_m: float = 0.010
    head_size_ratio: float = 1.6
    handle_min_aspect: float = 0.4
    round_min_aspect: float = 0.7
    flat_max_aspect: float = 0.55
    level_ratio: float = 1.1
    lifted_min_height_m: float = 0.004
    grasp_band_m: float = 0.03
    min_points: int = 40
    min_length_m: float = 0.03
    bin_m: float = 0.01
    aperture_m: float = 0.085


def _end_profile(y: Array, h: Array, cfg: KeypointConfig) -> EndProfile:
    """Width, top and thickness of one end from its points' across-axis offsets ``y`` and
    heights ``h`` above the table (N,) [m]. The thickness comes from the points the depth
    lifts off the table: colour-only points along a silhouette carry the table's depth and
    would make a thin shaft look thick."""
    p95 = np.percentile(h, 95)
    lifted = h[h > cfg.lifted_min_height_m]
    p5 = np.percentile(lifted if len(lifted) >= 10 else h, 5)
    return EndProfile(float(np.percentile(y, 95) - np.percentile(y, 5)), float(p95), float(p95 - p5))


def grasp_angle(grasp_world: Array, danger_world: Array) -> float:
    """α [rad] in (−π, π]: the rotation about world +Z taking the Y axis onto the X–Y projection of
    δ = danger − grasp (001 §IV-D); NaN when δ is vertical."""
    d = np.asarray(danger_world, float) - np.asarray(grasp_world, float)
    if np.hypot(d[0], d[1]) < 1e-9:
        return float("nan")
    return float(np.arctan2(-d[0], d[1]))


def _change_point(s: Array, feat: Array, lo: float, hi: float, bin_m: float) -> float:
    """Boundary s* in [lo, hi] of the best two-segment constant fit of per-bin features."""
    edges = np.arange(s.min(), s.max() + bin_m, bin_m)
    idx = np.clip(np.digitize(s, edges) - 1, 0, len(edges) - 2)
    nb = len(edges) - 1
    centres = 0.5 * (edges[:-1] + edges[1:])
    F = np.full((nb, feat.shape[1]), np.nan)
    for b in range(nb):
        m = idx == b
        if m.sum() >= 3:
            F[b] = np.median(feat[m], axis=0)
    good = np.all(np.isfinite(F), axis=1)
    c, F = centres[good], F[good]
    best, best_cost = 0.5 * (lo + hi), np.inf
    for k in range(1, len(c)):
        split = 0.5 * (c[k - 1] + c[k])
        if not lo <= split <= hi:
            continue
        a, b = F[:k], F[k:]
        cost = ((a - a.mean(0)) ** 2).sum() + ((b - b.mean(0)) ** 2).sum()
        if cost < best_cost:
            best, best_cost = split, cost
    return float(best)


@dataclass(frozen=True)
class EndProfile:
    """Cross-section of one end [m]: width in the table plane, top height above the table and
    vertical thickness of the seen points (their heights' 5–95 % range)."""

    width_m: float
    height_m: float
    thickness_m: float = float("nan")

    @property
    def aspect(self) -> float:
        """min(width, thickness) / max(width, thickness) in [0, 1]; NaN when the thickness is unknown."""
        if not np.isfinite(self.thickness_m):
            return float("nan")
        a, b = max(self.width_m, 0.0), max(self.thickness_m, 0.0)
        return min(a, b) / max(a, b, 1e-6)

    @property
    def section_aspect(self) -> float:
        """min(width, top height) / max(width, top height) in [0, 1]."""
        a, b = max(self.width_m, 0.0), max(self.height_m, 0.0)
        return min(a, b) / max(a, b, 1e-6)

    @property
    def size_m(self) -> float:
        """max(width, thickness) (width alone when the thickness is unknown)."""
        return self.width_m if not np.isfinite(self.thickness_m) else max(self.width_m, self.thickness_m)


def choose_handle_end(a: EndProfile, b: EndProfile, config: KeypointConfig) -> int:
    """0 when end ``a`` is the handle, 1 when end ``b`` is (rules 1–4 of the module docstring)."""
    # Rule 1: a shaft or tip opposite a handle-like cross-section is never the handle.
    a_shaft, b_shaft = a.size_m < config.shaft_max_size_m, b.size_m < config.shaft_max_size_m
    if a_shaft != b_shaft:
        other = b if a_shaft else a
        if other.section_aspect >= config.handle_min_aspect:
            return 1 if a_shaft else 0
    # Rule 2: a much bigger end is the head; the handle is the other.
    ra = a.size_m / max(b.size_m, 1e-6)
    if ra >= config.head_size_ratio:
        return 1
    if ra <= 1.0 / config.head_size_ratio:
        return 0
    # Rule 3: of two ends of a similar size, a round one against a flat one is the handle.
    if np.isfinite(a.aspect) and np.isfinite(b.aspect):
        if a.aspect >= config.round_min_aspect and b.aspect <= config.flat_max_aspect:
            return 0
        if b.aspect >= config.round_min_aspect and a.aspect <= config.flat_max_aspect:
            return 1
    # Rule 4: otherwise the one with the higher top is the handle.
    rh = a.height_m / max(b.height_m, 1e-6)
    if rh >= config.level_ratio:
        return 0
    if rh <= 1.0 / config.level_ratio:
        return 1
    return 0 if a.width_m <= b.width_m else 1


class GeometricKeypointDetector:
    """Keypoints from the cluster's shape alone (see the module docstring)."""

    source = "geometric"

    def __init__(self, config: KeypointConfig = KeypointConfig()) -> None:
        self.config = config

    def detect(self, candidate: ObjectCandidate, plane_world: Array, frame: RGBDFrame | None = None) -> AffordanceResult:
        cfg = self.config
        P = candidate.cloud.points_world
        plane = np.asarray(plane_world, float)
        if len(P) < cfg.min_points or not np.all(np.isfinite(plane)):
            return AffordanceResult(False, source=self.source,
                                    refusal=Refusal(REASON_CLUSTER_TOO_SMALL, f"{len(P)} points", {"points": len(P)}))
        n = plane[:3] / np.linalg.norm(plane[:3])
        h = P @ n + plane[3]
        c = P.mean(axis=0)
        Q = (P - c) - np.outer((P - c) @ n, n)  # in-plane offsets
        _, _, vt = np.linalg.svd(Q, full_matrices=False)
        a1 = vt[0] - (vt[0] @ n) * n
        a1 /= np.linalg.norm(a1)
        a2 = np.cross(n, a1)
        s, y = Q @ a1, Q @ a2
        s_lo, s_hi = np.percentile(s, [1, 99])
        L = s_hi - s_lo
        if L < cfg.min_length_m:
            return AffordanceResult(False, source=self.source, refusal=Refusal(
                REASON_CLUSTER_TOO_SMALL, f"{L * 1e3:.0f} mm long", {"length_m": float(L)}))

        end_a = s < s_lo + cfg.end_fraction * L
        end_b = s > s_hi - cfg.end_fraction * L
        handle_end = choose_handle_end(_end_profile(y[end_a], h[end_a], cfg), _end_profile(y[end_b], h[end_b], cfg), cfg)
        sign = 1.0 if handle_end == 0 else -1.0  # x_box from the handle toward the danger end
        x_box = sign * a1
        t = sign * s  # coordinate increasing toward the danger end
        t_lo, t_hi = (s_lo, s_hi) if sign > 0 else (-s_hi, -s_lo)
        feat = np.column_stack([np.log(np.maximum(np.abs(y), 1e-4)), np.log(np.maximum(h, 1e-4))])
        # The boundary is searched in the middle 60 % (each part at least 20 % of the length).
        split = _change_point(t, feat, t_lo + 0.2 * L, t_hi - 0.2 * L, cfg.bin_m)
        band = min(cfg.grasp_band_m, 0.5 * (split - t_lo))  # short tools: half the handle side at most
        handle = t < split - band
        grasp = (t >= split - band) & (t < split)
        danger = t >= split
        for m in (handle, grasp, danger):
            if m.sum() < 3:
                return AffordanceResult(False, source=self.source,
                                        refusal=Refusal(REASON_CLUSTER_TOO_SMALL, "a part has no points"))
        px = candidate.cloud.pixels.astype(float)
        kp = {name: (P[m].mean(axis=0), px[m].mean(axis=0)) for name, m in (("danger", danger), ("handle", handle), ("grasp", grasp))}
        z_box = n
        y_box = np.cross(z_box, x_box)
        centre_in = np.array([0.5 * (t_lo + t_hi) * sign, 0.5 * (y.max() + y.min())])
        center = c - ((c @ n) + plane[3]) * n + centre_in[0] * a1 + centre_in[1] * a2 + 0.5 * float(h.max()) * n
        box = BoxModel(center_world=center, R_world_box=np.column_stack([x_box, y_box, z_box]),
                       size_m=np.array([L, float(np.ptp(y)), float(max(h.max(), 0.0))]))
        return AffordanceResult(
            ok=True, reason="", danger_world=kp["danger"][0], handle_world=kp["handle"][0], grasp_world=kp["grasp"][0],
            danger_px=kp["danger"][1], handle_px=kp["handle"][1], grasp_px=kp["grasp"][1], box=box,
            alpha_rad=grasp_angle(kp["grasp"][0], kp["danger"][0]), beta_m=cfg.aperture_m, source=self.source,
        )


def detect_affordances(
    candidate: ObjectCandidate, plane_world: Array, frame: RGBDFrame | None = None,
    detector: KeypointDetector | None = None,
) -> AffordanceResult:
    """Keypoints of one object with ``detector`` (the geometric one by default)."""
    return (detector or GeometricKeypointDetector()).detect(candidate, plane_world, frame)

"""Typed results of the perception stages.

Every stage returns a frozen result with ``ok``, ``reason`` and ``refusal``: ``ok`` is
False and ``refusal`` (a :class:`~robot_handover.refusal.Refusal`) says what went wrong
when the stage could not produce a value that may be used; its code is one of the
``REASON_*`` constants below (the :class:`~robot_handover.refusal.RefusalCode` members,
equal to their tags) and ``reason`` is its text, the tag optionally followed by
``": detail"``, derived from it. Code reads ``refusal.code``, never the text. The episode
loop inspects ``ok`` and never has to catch an exception for a bad frame.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Mapping

import numpy as np
from numpy.typing import NDArray

from robot_handover.refusal import Refusal, RefusalCode, reason_of

Array = NDArray[np.float64]

#: The depth image holds no finite, positive value.
REASON_EMPTY_DEPTH = RefusalCode.EMPTY_DEPTH
#: No valid point fell inside the workspace box.
REASON_EMPTY_WORKSPACE = RefusalCode.EMPTY_WORKSPACE
#: RANSAC found no plane with enough inliers (no table in view).
REASON_NO_TABLE = RefusalCode.NO_TABLE
#: Nothing remained above the table after background subtraction (object not in view).
REASON_NO_OBJECT = RefusalCode.NO_OBJECT
#: The best candidate is larger than the tool: it touches another object.
REASON_TOUCHING = RefusalCode.TOUCHING
#: Registration finished but failed the fitness / RMSE / free-space gates.
REASON_POSE_UNRELIABLE = RefusalCode.POSE_UNRELIABLE
#: Registration found poses of a near-symmetric tool (flipped over, turned end for end) that
#: the view cannot tell apart: no pose is used.
REASON_POSE_AMBIGUOUS = RefusalCode.POSE_AMBIGUOUS
#: The object's cluster is too small or too short for a part profile.
REASON_CLUSTER_TOO_SMALL = RefusalCode.CLUSTER_TOO_SMALL
#: The hand is not tracked (left the frame, occluded, or dropped by the tracker).
REASON_HAND_LOST = RefusalCode.HAND_LOST
#: The hand observation is older than the allowed latency.
REASON_HAND_STALE = RefusalCode.HAND_STALE


def _frozen_mapping(d: Mapping[str, float] | None) -> Mapping[str, float]:
    return MappingProxyType(dict(d or {}))


@dataclass(frozen=True, eq=False)
class PointCloud:
    """Points of one RGB-D frame that survived the workspace crop.

    Attributes:
        points_world: (N, 3) [m] in the world frame.
        pixels: (N, 2) int, the (u, v) pixel each point came from (u right, v down).
        colors: (N, 3) uint8 RGB of those pixels.
    """

    points_world: Array
    pixels: NDArray[np.int64]
    colors: NDArray[np.uint8]

    def __len__(self) -> int:
        return int(self.points_world.shape[0])

    def subset(self, mask: NDArray[np.bool_] | NDArray[np.int64]) -> "PointCloud":
        """The points selected by a boolean mask or an index array."""
        return PointCloud(self.points_world[mask], self.pixels[mask], self.colors[mask])


@dataclass(frozen=True, eq=False)
class CloudResult:
    """Depth image to workspace point cloud.

    Attributes:
        ok, reason, refusal: see the module docstring.
        cloud: the cropped cloud (None when not ok).
        n_valid_pixels: pixels with a finite, in-range depth before the crop.
    """

    ok: bool
    reason: str = ""
    cloud: PointCloud | None = None
    n_valid_pixels: int = 0
    refusal: Refusal | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "reason", reason_of(self.refusal, self.reason))


@dataclass(frozen=True, eq=False)
class ObjectCandidate:
    """One cluster of points above the table: a candidate object.

    Attributes:
        cloud: the cluster's points, pixels and colours.
        centroid_world: (3,) [m] mean of the points.
        axes_world: (3, 3) principal axes as columns, largest spread first (right-handed).
        extent_m: (3,) [m] extent of the points along those axes (max - min).
    """

    cloud: PointCloud
    centroid_world: Array
    axes_world: Array
    extent_m: Array


@dataclass(frozen=True, eq=False)
class SegmentationResult:
    """Table removal, background subtraction and clustering of one frame.

    Attributes:
        ok, reason, refusal: see the module docstring.
        candidates: object candidates, largest first.
        plane_world: (4,) table plane (a, b, c, d) with a x + b y + c z + d = 0, unit normal
            (a, b, c) pointing up (toward the camera side); NaN when no plane was found.
        n_object_points: points left for clustering after table removal and subtraction.
    """

    ok: bool
    reason: str = ""
    candidates: tuple[ObjectCandidate, ...] = ()
    plane_world: Array = field(default_factory=lambda: np.full(4, np.nan))
    n_object_points: int = 0
    refusal: Refusal | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "reason", reason_of(self.refusal, self.reason))


@dataclass(frozen=True, eq=False)
class ToolPoseResult:
    """Pose of a known tool from one frame.

    Attributes:
        ok: True when the pose passed every quality gate and may be used.
        reason: empty when ok; else why not (the pose, if any, is still reported for logging),
            the text of ``refusal``.
        T_world_tool: (4, 4) estimated pose; NaN when no registration ran.
        fitness: fraction of the cluster's points within the inlier distance of the model surface.
        rmse_m: RMS distance of those inliers to the model surface [m].
        free_space_violation: fraction of the model's camera-facing points that lie in front of
            the observed surface (space the camera saw as empty) by more than the tolerance.
        timings_s: seconds per stage ("cloud", "segmentation", "registration", "total", ...).
        candidate: the cluster that was registered (None when segmentation failed).
        n_hypotheses: initial alignments tried.
        flip_margin: pose cost of the best distinct near-symmetric alternative minus the chosen
            pose's (see :mod:`robot_handover.perception.registration`); inf when the tool has
            no near symmetry, NaN when no registration ran.
        colour_ratio: the chosen pose's colour ratio (within-part / total colour variance of the
            observed points); NaN when the model has fewer than two part colours.
        refusal: why the pose may not be used (None when ok).
    """

    ok: bool
    reason: str = ""
    T_world_tool: Array = field(default_factory=lambda: np.full((4, 4), np.nan))
    fitness: float = 0.0
    rmse_m: float = float("nan")
    free_space_violation: float = float("nan")
    timings_s: Mapping[str, float] = field(default_factory=lambda: _frozen_mapping(None))
    candidate: ObjectCandidate | None = None
    n_hypotheses: int = 0
    flip_margin: float = float("nan")
    colour_ratio: float = float("nan")
    refusal: Refusal | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "timings_s", _frozen_mapping(self.timings_s))
        object.__setattr__(self, "reason", reason_of(self.refusal, self.reason))


@dataclass(frozen=True, eq=False)
class BoxModel:
    """The object modelled as a box (001 §IV-D).

    Attributes:
        center_world: (3,) [m] box centre.
        R_world_box: (3, 3) columns: x the major axis pointing from the handle toward the
            danger end, y the in-plane width axis, z = x × y (up for an object on a table).
        size_m: (3,) [m] edge lengths along x, y, z.
    """

    center_world: Array
    R_world_box: Array
    size_m: Array


@dataclass(frozen=True, eq=False)
class AffordanceResult:
    """Danger / handle / grasp keypoints of one object (001 §IV-A, §IV-D).

    Attributes:
        ok, reason, refusal: see the module docstring.
        danger_world, handle_world, grasp_world: (3,) [m] keypoints in the world frame.
        danger_px, handle_px, grasp_px: (2,) [px] (u, v) keypoints in the image (mean pixel of
            the part, eq 3).
        box: the box model.
        alpha_rad: grasp angle α: angle between the projection of δ (grasp → danger keypoint)
            on the world X-Y plane and the world Y axis, in (-π, π], positive toward -X (a
            rotation about +Z taking Y onto δ).
        beta_m: gripper aperture β [m].
        source: which detector produced it ("geometric", "model", ...).
    """

    ok: bool
    reason: str = ""
    danger_world: Array = field(default_factory=lambda: np.full(3, np.nan))
    handle_world: Array = field(default_factory=lambda: np.full(3, np.nan))
    grasp_world: Array = field(default_factory=lambda: np.full(3, np.nan))
    danger_px: Array = field(default_factory=lambda: np.full(2, np.nan))
    handle_px: Array = field(default_factory=lambda: np.full(2, np.nan))
    grasp_px: Array = field(default_factory=lambda: np.full(2, np.nan))
    box: BoxModel | None = None
    alpha_rad: float = float("nan")
    beta_m: float = float("nan")
    source: str = ""
    refusal: Refusal | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "reason", reason_of(self.refusal, self.reason))


@dataclass(frozen=True, eq=False)
class HandState:
    """The receiver's hand (001 §V-A).

    Attributes:
        ok: True when the hand is tracked and the values below are finite.
        reason: why not, when not ok (the text of ``refusal``).
        t: time stamp of the observation the state was computed from [s].
        keypoints_world: (21, 3) [m] MediaPipe order; NaN where unseen.
        p_world_palm: (3,) [m] palm centre: mean of the six palm keypoints (0, 1, 5, 9, 13, 17).
        radius_m: radius of the hand sphere [m].
        n_world_palm: (3,) unit palm normal (wrist→index-base × wrist→pinky-base, right hand
            convention: out of the palm for a right hand).
        palm_faces_camera: True when the normal points toward the camera.
        gesture: "open_palm", "fist", "pointing", or "unknown".
        refusal: why the hand is not tracked (None when ok).
    """

    ok: bool
    reason: str = ""
    t: float = float("nan")
    keypoints_world: Array = field(default_factory=lambda: np.full((21, 3), np.nan))
    p_world_palm: Array = field(default_factory=lambda: np.full(3, np.nan))
    radius_m: float = float("nan")
    n_world_palm: Array = field(default_factory=lambda: np.full(3, np.nan))
    palm_faces_camera: bool = False
    gesture: str = "unknown"
    refusal: Refusal | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "reason", reason_of(self.refusal, self.reason))

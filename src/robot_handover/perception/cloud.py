"""Depth image to point cloud with the pinhole model (001 eqs 4–6) and a workspace crop.

Camera convention (OpenCV): x right, y down, z forward (the optical axis); pixel
(u, v) has u along the image rows to the right and v down, integer values at
pixel centres.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from robot_handover.geometry.transforms import check_transform
from robot_handover.perception.results import (
    REASON_EMPTY_DEPTH,
    REASON_EMPTY_WORKSPACE,
    CloudResult,
    PointCloud,
)
from robot_handover.refusal import Refusal
from robot_handover.signals import CameraIntrinsics, RGBDFrame

Array = NDArray[np.float64]


@dataclass(frozen=True)
class CloudConfig:
    """How a frame becomes a workspace cloud.

    Attributes:
        workspace_lo_world: (3,) [m] lower corner of the axis-aligned workspace box in the world.
            The default box covers a 0.8 x 0.8 m table top at z = 0 and 0.3 m above it
            (000 §II-B: "processed to leave only the workspace").
        workspace_hi_world: (3,) [m] upper corner.
        min_depth_m: depths below this are invalid [m] (RealSense D435 minimum range ~0.2 m).
        max_depth_m: depths above this are invalid [m].
        pixel_stride: keep every n-th pixel in u and v (1 = full resolution).
    """

    workspace_lo_world: tuple[float, float, float] = (-0.4, -0.4, -0.05)
    workspace_hi_world: tuple[float, float, float] = (0.4, 0.4, 0.30)
    min_depth_m: float = 0.15
    max_depth_m: float = 3.0
    pixel_stride: int = 1

    def __post_init__(self) -> None:
        lo, hi = np.asarray(self.workspace_lo_world, float), np.asarray(self.workspace_hi_world, float)
        if lo.shape != (3,) or hi.shape != (3,) or not np.all(hi > lo):
            raise ValueError(
                f"workspace box must be two 3-vectors with hi > lo, got lo={self.workspace_lo_world}, "
                f"hi={self.workspace_hi_world}"
            )
        if not 0 < self.min_depth_m < self.max_depth_m:
            raise ValueError(f"need 0 < min_depth_m < max_depth_m, got {self.min_depth_m}, {self.max_depth_m}")
        if int(self.pixel_stride) < 1:
            raise ValueError(f"pixel_stride must be >= 1, got {self.pixel_stride}")


def backproject(u: Array, v: Array, z: Array, intrinsics: CameraIntrinsics) -> Array:
    """Pixels and depths to camera-frame points (001 eqs 4–6).

    Args:
        u, v: (N,) pixel coordinates [px]; z: (N,) depth along the optical axis [m].
    Returns:
        (N, 3) points in the camera frame [m]: X = (u - cx) Z / fx, Y = (v - cy) Z / fy, Z = D(u, v).
    """
    z = np.asarray(z, dtype=float)
    x = (np.asarray(u, dtype=float) - intrinsics.cx) * z / intrinsics.fx
    y = (np.asarray(v, dtype=float) - intrinsics.cy) * z / intrinsics.fy
    return np.stack([x, y, z], axis=-1)


def project(p_camera: Array, intrinsics: CameraIntrinsics) -> Array:
    """Camera-frame points (N, 3) [m] to pixels (N, 2) [px] (the inverse of :func:`backproject`)."""
    p = np.asarray(p_camera, dtype=float)
    z = p[..., 2]
    return np.stack([intrinsics.fx * p[..., 0] / z + intrinsics.cx, intrinsics.fy * p[..., 1] / z + intrinsics.cy], -1)


def pixel_to_world(u: float, v: float, depth: Array, frame: RGBDFrame, window: int = 2) -> Array:
    """A pixel (u, v) [px] lifted to the world with the depth (001 §IV-D).

    The depth is the median of the valid depths in a (2 window + 1)² patch around the pixel
    (a keypoint may fall on a missing pixel); NaN (3,) when the patch has none.
    """
    h, w = depth.shape
    ui, vi = int(round(u)), int(round(v))
    if not (0 <= ui < w and 0 <= vi < h):
        return np.full(3, np.nan)
    patch = depth[max(vi - window, 0) : vi + window + 1, max(ui - window, 0) : ui + window + 1]
    patch = patch[np.isfinite(patch) & (patch > 0)]
    if patch.size == 0:
        return np.full(3, np.nan)
    p_cam = backproject(np.array([u]), np.array([v]), np.array([float(np.median(patch))]), frame.intrinsics)[0]
    return frame.T_world_camera[:3, :3] @ p_cam + frame.T_world_camera[:3, 3]


def validate_frame(frame: RGBDFrame) -> None:
    """Raise ValueError when the frame's arrays do not match its intrinsics."""
    intr = frame.intrinsics
    depth = np.asarray(frame.depth)
    if depth.shape != (intr.height, intr.width):
        raise ValueError(f"depth shape {depth.shape} does not match intrinsics {intr.height}x{intr.width}")
    if frame.rgb.shape != (intr.height, intr.width, 3):
        raise ValueError(f"rgb shape {frame.rgb.shape} does not match intrinsics {intr.height}x{intr.width}x3")
    check_transform(frame.T_world_camera, "frame.T_world_camera")


def valid_depth_mask(depth: Array, config: CloudConfig) -> NDArray[np.bool_]:
    """Pixels whose depth is finite and inside [min_depth_m, max_depth_m]."""
    with np.errstate(invalid="ignore"):
        return np.isfinite(depth) & (depth >= config.min_depth_m) & (depth <= config.max_depth_m)


@functools.lru_cache(maxsize=8)
def pixel_rays(intrinsics: CameraIntrinsics) -> Array:
    """(H, W, 3) camera-frame rays ((u − cx)/fx, (v − cy)/fy, 1): a point is ray · depth (eqs 4–6)."""
    vv, uu = np.indices((intrinsics.height, intrinsics.width), dtype=float)
    rays = np.stack([(uu - intrinsics.cx) / intrinsics.fx, (vv - intrinsics.cy) / intrinsics.fy, np.ones_like(uu)], -1)
    rays.setflags(write=False)
    return rays


def pixels_to_cloud(frame: RGBDFrame, v: NDArray[np.int64], u: NDArray[np.int64], z: Array | None = None) -> PointCloud:
    """The world points of the given pixels (their depths must be valid); ``z`` (N,) [m]
    replaces the frame's depths of those pixels (e.g. filtered ones)."""
    z = np.asarray(frame.depth, dtype=float)[v, u] if z is None else np.asarray(z, dtype=float)
    p_cam = pixel_rays(frame.intrinsics)[v, u] * z[:, None]
    T = np.asarray(frame.T_world_camera, dtype=float)
    p_world = p_cam @ T[:3, :3].T + T[:3, 3]
    return PointCloud(p_world, np.stack([u, v], axis=1).astype(np.int64), np.asarray(frame.rgb)[v, u])


def in_workspace(points_world: Array, config: CloudConfig) -> NDArray[np.bool_]:
    """Which points (N, 3) lie inside the workspace box."""
    lo, hi = np.asarray(config.workspace_lo_world), np.asarray(config.workspace_hi_world)
    return np.all((points_world >= lo) & (points_world <= hi), axis=1)


def frame_to_cloud(frame: RGBDFrame, config: CloudConfig = CloudConfig()) -> CloudResult:
    """The frame's valid pixels (every ``pixel_stride``-th) as a world cloud cropped to the workspace.

    Returns a not-ok result (never raises) for an empty / all-NaN depth image or an empty
    workspace; raises ValueError only when the frame's arrays are inconsistent.
    """
    validate_frame(frame)
    depth = np.asarray(frame.depth, dtype=float)
    s = int(config.pixel_stride)
    valid = np.zeros(depth.shape, dtype=bool)
    valid[::s, ::s] = valid_depth_mask(depth[::s, ::s], config)
    v, u = np.nonzero(valid)
    if len(v) == 0:
        return CloudResult(False, refusal=Refusal(REASON_EMPTY_DEPTH))
    cloud = pixels_to_cloud(frame, v, u)
    inside = in_workspace(cloud.points_world, config)
    if not inside.any():
        return CloudResult(False, n_valid_pixels=len(v), refusal=Refusal(REASON_EMPTY_WORKSPACE))
    return CloudResult(True, "", cloud.subset(inside), n_valid_pixels=len(v))

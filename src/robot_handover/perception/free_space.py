"""Free-space tests of a pose against a depth frame: model points where the camera saw
empty space, and depth below the table plane (the registration's gates and pose cost,
:mod:`robot_handover.perception.registration`)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy import ndimage

from robot_handover.geometry.transforms import T_inv
from robot_handover.perception.cloud import project
from robot_handover.perception.model_surface import _ModelCache
from robot_handover.signals import RGBDFrame

Array = NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class NearestDepth:
    """The nearest valid depth [m] of the (2 window + 1)² pixels around each pixel of an image
    region (+inf where none), computed once per frame for the free-space tests.

    Attributes:
        u0, v0: the region's top-left pixel.
        near: (h, w) float32 nearest depths of the region's pixels.
        window_px: the neighbourhood half-size it was computed with.
    """

    u0: int
    v0: int
    near: NDArray[np.float32]
    window_px: int

    @staticmethod
    def around(frame: RGBDFrame, pixels: NDArray[np.int64], margin_px: int = 40, window_px: int = 2) -> "NearestDepth":
        """The region of ``pixels`` (N, 2) (u, v) grown by ``margin_px``, clipped to the image."""
        h, w = frame.depth.shape
        u0 = max(int(pixels[:, 0].min()) - margin_px, 0)
        v0 = max(int(pixels[:, 1].min()) - margin_px, 0)
        u1 = min(int(pixels[:, 0].max()) + margin_px + 1, w)
        v1 = min(int(pixels[:, 1].max()) + margin_px + 1, h)
        # The filter reads window_px pixels beyond the region where the image has them.
        a0, b0 = max(u0 - window_px, 0), max(v0 - window_px, 0)
        a1, b1 = min(u1 + window_px, w), min(v1 + window_px, h)
        d = np.asarray(frame.depth, np.float32)[b0:b1, a0:a1]
        with np.errstate(invalid="ignore"):
            d = np.where(np.isfinite(d) & (d > 0), d, np.float32(np.inf))
        near = ndimage.minimum_filter(d, size=2 * window_px + 1, mode="nearest")
        return NearestDepth(u0, v0, near[v0 - b0:v1 - b0, u0 - a0:u1 - a0], window_px)


def free_space_violation(
    T_world_tool: Array, model: _ModelCache, frame: RGBDFrame, tolerance_m: float, window_px: int = 2,
    nearest: NearestDepth | None = None,
) -> float:
    """Fraction of camera-facing model points in front of the measured surface by > tolerance_m.

    A model point violates free space when even the nearest valid depth measured in the
    (2 window + 1)² pixels around its projection lies behind it by more than the tolerance:
    the neighbourhood makes the test immune to the sensor's lateral noise and missing pixels
    along the silhouette, where a thin part's projection may land on the table behind it.
    Points projecting outside the image or onto pixels with no valid depth are not counted.
    ``nearest`` (computed with the same ``window_px``) answers for the points in its region.
    """
    T_cam_tool = T_inv(frame.T_world_camera) @ T_world_tool
    p = model.points @ T_cam_tool[:3, :3].T + T_cam_tool[:3, 3]
    n = model.normals @ T_cam_tool[:3, :3].T
    facing = np.sum(n * p, axis=1) < 0
    p = p[facing & (p[:, 2] > 1e-3)]
    if len(p) == 0:
        return 1.0
    uv = np.rint(project(p, frame.intrinsics)).astype(int)
    h, w = frame.depth.shape
    inside = (uv[:, 0] >= 0) & (uv[:, 0] < w) & (uv[:, 1] >= 0) & (uv[:, 1] < h)
    uv, p = uv[inside], p[inside]
    if len(p) == 0:
        return 1.0
    d_near = np.full(len(p), np.inf)
    rest = np.ones(len(p), dtype=bool)
    if nearest is not None and nearest.window_px == window_px:
        ru, rv = uv[:, 0] - nearest.u0, uv[:, 1] - nearest.v0
        hr, wr = nearest.near.shape
        inr = (ru >= 0) & (ru < wr) & (rv >= 0) & (rv < hr)
        d_near[inr] = nearest.near[rv[inr], ru[inr]]
        rest = ~inr
    if rest.any():
        depth = np.asarray(frame.depth, float)
        offs = np.arange(-window_px, window_px + 1)
        du, dv = np.meshgrid(offs, offs)
        uu = np.clip(uv[rest, 0:1] + du.ravel()[None], 0, w - 1)
        vv = np.clip(uv[rest, 1:2] + dv.ravel()[None], 0, h - 1)
        d = depth[vv, uu]
        d = np.where(np.isfinite(d) & (d > 0), d, np.inf)
        d_near[rest] = d.min(axis=1)
    valid = np.isfinite(d_near)
    if not valid.any():
        return 0.0
    return float(np.mean(p[valid, 2] < d_near[valid] - tolerance_m))


@dataclass(frozen=True, eq=False)
class FreeSpaceCheck:
    """A batched, cheap free-space test of many poses for the prescore.

    Attributes:
        frame: the RGB-D frame.
        nearest: its nearest depths around the cluster; only model points projecting into
            this region are counted.
        tolerance_m: a model point this far in front of the measured surface violates free
            space [m].
        n_points: the first this many model samples are tested.
    """

    frame: RGBDFrame
    nearest: NearestDepth
    tolerance_m: float
    n_points: int

    def violations(self, T_world_tool: Array, model: _ModelCache) -> Array:
        """(H,) fraction of camera-facing model samples in front of the measured surface for
        the poses (H, 4, 4) (as :func:`free_space_violation`, inside the ``nearest`` region)."""
        T = np.einsum("ij,hjk->hik", T_inv(self.frame.T_world_camera), T_world_tool)
        pts, nrm = model.points[: self.n_points], model.normals[: self.n_points]
        p = np.einsum("nj,hij->hni", pts, T[:, :3, :3]) + T[:, None, :3, 3]
        n = np.einsum("nj,hij->hni", nrm, T[:, :3, :3])
        facing = (np.sum(n * p, axis=2) < 0) & (p[..., 2] > 1e-3)
        intr = self.frame.intrinsics
        z = np.where(facing, p[..., 2], 1.0)
        u = np.rint(intr.fx * p[..., 0] / z + intr.cx).astype(np.int64) - self.nearest.u0
        v = np.rint(intr.fy * p[..., 1] / z + intr.cy).astype(np.int64) - self.nearest.v0
        hr, wr = self.nearest.near.shape
        inr = facing & (u >= 0) & (u < wr) & (v >= 0) & (v < hr)
        d = np.full(p.shape[:2], np.inf)
        d[inr] = self.nearest.near[v[inr], u[inr]]
        counted = inr & np.isfinite(d)
        bad = counted & (p[..., 2] < d - self.tolerance_m)
        return bad.sum(axis=1) / np.maximum(counted.sum(axis=1), 1)


def table_penetration(T_world_tool: Array, model: _ModelCache, plane_world: Array | None) -> float:
    """Depth [m] (≥ 0) of the model's lowest surface point below the table plane; 0 without a plane."""
    if plane_world is None or not np.all(np.isfinite(plane_world)):
        return 0.0
    p = model.points @ T_world_tool[:3, :3].T + T_world_tool[:3, 3]
    return float(max(0.0, -np.min(p @ plane_world[:3] + plane_world[3])))

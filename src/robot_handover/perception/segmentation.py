"""Table removal, background subtraction and clustering (000 §II-B, 004 §III-C).

Pipeline for one frame (the camera's cloud already cropped to the workspace):

1. **Table plane by RANSAC** (004 §III-C: "the table top was the dominant plane in
   the point cloud"): Open3D's ``segment_plane`` on a seeded random subset of the
   cloud, refined by a least-squares fit to all points within the threshold; the
   normal is oriented toward the camera.
2. **Background subtraction** (000 §II-B): a point of the foreground that is also
   in the background is removed. When both frames come from the same camera pose
   (the usual static camera) the two clouds share their pixels and the subtraction
   is evaluated per pixel: a point stays when its depth moved toward the camera by
   more than ``background_depth_m`` or its chromaticity changed by more than
   ``background_chroma`` — the colour test keeps parts thinner than the depth noise
   (a 2 mm knife blade) that no depth threshold can separate from the table. When
   the camera moved, the processed background cloud is subtracted geometrically
   (points within ``background_depth_m`` of a background point are removed).
3. **Depth median filter** of the object pixels: each takes the median of the valid
   depths in its (2 ``depth_median_px`` + 1)² neighbourhood, and a pixel that the filter
   brings down to the table is dropped. Along a silhouette the sensor mixes the depths of
   the tool and the table behind it (the lateral noise of Nguyen et al. 2012: a pixel reads
   a displaced pixel's depth), which leaves points floating 4–12 mm off the tool's surface:
   5–9 % of a thin tool's points, so that even the true pose of a 16 mm screwdriver
   scored a fitness of 0.91. A 3 × 3 median (missing pixels ignored; it keeps an edge
   where the majority of the window lies) raises the true poses' fitness to 0.99–1.0 and
   halves the inlier RMSE (1.7 → 1.0 mm) in the rendered scenes.
4. **What is left** above the table (height above ``min_height_m``, or kept by the
   colour test and near the table) is clustered into object candidates (004: "by
   clustering these points, and assuming no object occlusion, we readily obtained
   candidate object regions"): the points are merged into small voxels and the voxel
   centres grouped by Euclidean clustering (connected components of the
   ``cluster_eps_m`` neighbourhood graph, PCL's Euclidean cluster extraction; SciPy),
   or by Open3D's DBSCAN (``cluster_method="dbscan"``). On the voxel centres the two
   agree (a voxel centre has no noise points to reject); the Euclidean variant is the
   default because Open3D's DBSCAN costs ~10 ms per frame on two busy cores against
   ~1 ms.
5. **Self-occlusion**: clusters that touch in the image are merged (one object whose
   joint it hides itself; :func:`merge_occluded`).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
import open3d as o3d
from numpy.typing import NDArray
from scipy import ndimage
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from robot_handover.perception.cloud import (
    CloudConfig,
    frame_to_cloud,
    in_workspace,
    pixels_to_cloud,
    valid_depth_mask,
    validate_frame,
)
from robot_handover.perception.results import (
    REASON_EMPTY_DEPTH,
    REASON_EMPTY_WORKSPACE,
    REASON_NO_OBJECT,
    REASON_NO_TABLE,
    ObjectCandidate,
    PointCloud,
    SegmentationResult,
)
from robot_handover.refusal import Refusal
from robot_handover.signals import RGBDFrame

Array = NDArray[np.float64]


@dataclass(frozen=True)
class SegmentationConfig:
    """Parameters of :func:`segment_objects`.

    Attributes:
        plane_distance_m: RANSAC inlier distance to the table plane [m] (≈ 3σ of the axial
            noise at 0.7 m, Nguyen et al. 2012).
        plane_iterations: RANSAC iterations.
        plane_pixel_stride: the plane is fitted to every n-th pixel in u and v (speed; the plane
            is then applied to every pixel).
        plane_sample_points: the RANSAC runs on this many randomly chosen points (speed).
        plane_min_inlier_fraction: a plane supported by fewer of the cloud's points is no table.
        plane_max_tilt_rad: the table normal must be within this angle of the world's +z.
        min_height_m: points higher than this above the plane belong to objects [m].
        max_height_m: points higher than this are ignored (an arm over the table) [m].
        background_depth_m: depth change that marks a pixel as foreground [m].
        background_chroma: chromaticity change (L1 of r, g, b / (r + g + b)) that marks a
            pixel as foreground; 0 disables the colour test. Measured in the rendered scenes:
            a change of light and the tool's shadow move the table's chromaticity by < 0.025
            (95 %), a tool's pixels by > 0.18 (95 %).
        background_rgb_change: the colour test looks only at pixels whose summed |ΔR|+|ΔG|+|ΔB|
            exceeds this (sensor noise of 8-bit colour is a few counts per channel).
        colour_grid_px: the colour test runs coarse to fine on this pixel grid (speed).
        colour_max_height_m: colour-only foreground points must lie within this height of the
            table (thin parts lying on it) [m].
        depth_median_px: half-size of the median filter of the object pixels' depths [px]
            (1: 3 x 3); 0 disables it.
        cluster_voxel_m: points are merged into voxels of this size before DBSCAN (speed);
            every point takes its voxel's label [m].
        cluster_method: "euclidean" (SciPy connected components) or "dbscan" (Open3D).
        cluster_eps_m: neighbourhood radius of both methods [m].
        cluster_min_points: DBSCAN core-point neighbour count.
        min_cluster_points: clusters with fewer points are dropped.
        merge_occluded_px: clusters whose image regions come within this many pixels are one
            object whose joint the object itself occludes (:func:`merge_occluded`); 0 disables
            [px] (4 px ≈ 4.5 mm at 0.7 m, well below the 12 mm of ``cluster_eps_m``: two
            objects that far apart on the table are one cluster already).
        seed: seed of the RANSAC and subsampling.
    """

    plane_distance_m: float = 0.004
    plane_iterations: int = 200
    plane_pixel_stride: int = 4
    plane_sample_points: int = 4000
    plane_min_inlier_fraction: float = 0.2
    plane_max_tilt_rad: float = np.deg2rad(30.0)
    min_height_m: float = 0.004
    max_height_m: float = 0.25
    background_depth_m: float = 0.006
    background_chroma: float = 0.06
    background_rgb_change: int = 24
    colour_grid_px: int = 4
    colour_max_height_m: float = 0.006
    depth_median_px: int = 1
    cluster_voxel_m: float = 0.004
    cluster_method: str = "euclidean"
    cluster_eps_m: float = 0.012
    cluster_min_points: int = 4
    min_cluster_points: int = 60
    merge_occluded_px: int = 4
    seed: int = 0


@dataclass(frozen=True, eq=False)
class BackgroundModel:
    """A processed background frame (captured once without the object).

    Attributes:
        frame: the background frame itself (for the per-pixel subtraction).
        cloud_above_table: (M, 3) [m] its workspace points above the table (for the
            geometric subtraction when the camera moved).
        plane_world: (4,) its table plane.
        chroma: (H, W, 3) float32 chromaticity of its pixels.
        depth_or_inf: (H, W) float32 its depth [m], +inf where missing (a missing background
            pixel never hides a foreground point).
        rgb16: (H, W, 3) int16 its colours (for the cheap colour-change test).
    """

    frame: RGBDFrame
    cloud_above_table: Array
    plane_world: Array
    chroma: NDArray[np.float32]
    depth_or_inf: NDArray[np.float32] = field(default_factory=lambda: np.zeros((0, 0), np.float32))
    rgb16: NDArray[np.int16] = field(default_factory=lambda: np.zeros((0, 0, 3), np.int16))

    def __post_init__(self) -> None:
        d = np.asarray(self.frame.depth, dtype=np.float32)
        with np.errstate(invalid="ignore"):
            object.__setattr__(self, "depth_or_inf", np.where(np.isfinite(d) & (d > 0), d, np.float32(np.inf)))
        object.__setattr__(self, "rgb16", np.asarray(self.frame.rgb).astype(np.int16))


def fit_table_plane(points_world: Array, camera_position_world: Array, config: SegmentationConfig) -> Array | None:
    """The dominant plane (a, b, c, d), unit normal toward the camera; None when there is none."""
    n = len(points_world)
    if n < 3:
        return None
    rng = np.random.default_rng(config.seed)
    idx = rng.choice(n, size=min(n, config.plane_sample_points), replace=False)
    pc = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(points_world[idx]))
    o3d.utility.random.seed(int(config.seed))
    model, inl = pc.segment_plane(
        distance_threshold=config.plane_distance_m, ransac_n=3, num_iterations=config.plane_iterations
    )
    if len(inl) < config.plane_min_inlier_fraction * len(idx):
        return None
    plane = np.asarray(model, dtype=float)
    plane /= np.linalg.norm(plane[:3])
    # Least-squares refinement on every inlier of the (strided) cloud.
    dist = points_world @ plane[:3] + plane[3]
    P = points_world[np.abs(dist) < config.plane_distance_m]
    if len(P) >= 3:
        c = P.mean(axis=0)
        _, _, vt = np.linalg.svd(P - c, full_matrices=False)
        nrm = vt[2]
        plane = np.array([*nrm, -nrm @ c])
    if plane[:3] @ camera_position_world + plane[3] < 0:
        plane = -plane
    tilt = np.arccos(np.clip(plane[2], -1.0, 1.0))
    if tilt > config.plane_max_tilt_rad:
        return None
    return plane


def chromaticity(rgb: NDArray[np.uint8]) -> NDArray[np.float32]:
    """(…, 3) r, g, b / (r + g + b), robust to shading and shadows of white light."""
    c = np.asarray(rgb, dtype=np.float32)
    return c / np.maximum(c.sum(axis=-1, keepdims=True), 1.0)


def _same_camera(a: RGBDFrame, b: RGBDFrame) -> bool:
    return a.intrinsics == b.intrinsics and np.allclose(a.T_world_camera, b.T_world_camera, atol=1e-6)


def prepare_background(
    frame: RGBDFrame, cloud_config: CloudConfig = CloudConfig(), config: SegmentationConfig = SegmentationConfig()
) -> BackgroundModel:
    """Process a background frame once: crop, table plane, the points above the table."""
    chroma = chromaticity(frame.rgb)
    res = frame_to_cloud(frame, cloud_config)
    if not res.ok or res.cloud is None:
        return BackgroundModel(frame, np.zeros((0, 3)), np.full(4, np.nan), chroma)
    pts = res.cloud.points_world
    plane = fit_table_plane(pts, frame.T_world_camera[:3, 3], config)
    if plane is None:
        return BackgroundModel(frame, pts, np.full(4, np.nan), chroma)
    h = pts @ plane[:3] + plane[3]
    return BackgroundModel(frame, pts[h > config.min_height_m], plane, chroma)


def principal_axes(points: Array) -> tuple[Array, Array, Array]:
    """Centroid (3,), right-handed principal axes as columns (3, 3) largest spread first, extents (3,)."""
    c = points.mean(axis=0)
    X = points - c
    _, _, vt = np.linalg.svd(X, full_matrices=False)
    A = vt.T.copy()
    if np.linalg.det(A) < 0:
        A[:, 2] *= -1
    proj = X @ A
    return c, A, proj.max(axis=0) - proj.min(axis=0)


def make_candidate(cloud: PointCloud) -> ObjectCandidate:
    """An :class:`ObjectCandidate` with its centroid, principal axes and extents."""
    c, A, ext = principal_axes(cloud.points_world)
    return ObjectCandidate(cloud=cloud, centroid_world=c, axes_world=A, extent_m=ext)


def _object_pixels(
    frame: RGBDFrame, valid: NDArray[np.bool_], height: Array, background: BackgroundModel | None,
    config: SegmentationConfig,
) -> tuple[NDArray[np.bool_], NDArray[np.bool_] | None]:
    """(H, W) masks of the pixels that belong to objects (height above the table, background):
    all of them, and those kept by the colour test alone near the table (None without it)."""
    with np.errstate(invalid="ignore"):
        above = valid & (height > config.min_height_m) & (height < config.max_height_m)
    if background is None or not _same_camera(frame, background.frame):
        return above, None
    depth = np.asarray(frame.depth, np.float32)
    colour = None
    with np.errstate(invalid="ignore"):
        keep = above & (background.depth_or_inf - depth > config.background_depth_m)
        if config.background_chroma > 0:
            near_table = valid & (height > -config.plane_distance_m) & (height <= config.colour_max_height_m)
            colour = _colour_changed(frame, background, near_table, config)
            keep |= colour
    return keep, colour


def median_depth(depth: NDArray[np.float32], v: NDArray[np.int64], u: NDArray[np.int64], half_px: int) -> Array:
    """(N,) median [m] of the valid (finite, > 0) depths in the (2 half_px + 1)² window around
    each pixel (v, u); a pixel's own depth must be valid, so every window has one."""
    h, w = depth.shape
    offs = np.arange(-half_px, half_px + 1)
    dv, du = np.meshgrid(offs, offs, indexing="ij")
    vv = np.clip(v[:, None] + dv.ravel()[None], 0, h - 1)
    uu = np.clip(u[:, None] + du.ravel()[None], 0, w - 1)
    nb = depth[vv, uu].astype(float)
    with np.errstate(invalid="ignore"):
        nb = np.where(np.isfinite(nb) & (nb > 0), nb, np.inf)
    nb.sort(axis=1)  # missing (inf) last
    n = np.isfinite(nb).sum(axis=1)
    rows = np.arange(len(v))
    lo, hi = nb[rows, (n - 1) // 2], nb[rows, n // 2]
    return 0.5 * (lo + hi)


def _filtered_object_pixels(
    depth: NDArray[np.float32], mask: NDArray[np.bool_], colour: NDArray[np.bool_] | None, ray_n: NDArray[np.float32],
    plane_offset: float, config: SegmentationConfig,
) -> tuple[NDArray[np.int64], NDArray[np.int64], Array]:
    """Pixels (v, u) of ``mask`` and their median-filtered depths z [m] (module docstring, step 3):
    a pixel the filter puts at most ``min_height_m`` above the table (or above ``max_height_m``)
    is dropped, unless the colour test alone kept it (a thin part lying on the table)."""
    v, u = np.nonzero(mask)
    if config.depth_median_px <= 0 or len(v) == 0:
        return v, u, depth[v, u].astype(float)
    z = median_depth(depth, v, u, int(config.depth_median_px))
    h = z * ray_n[v, u] + plane_offset
    keep = (h > config.min_height_m) & (h < config.max_height_m)
    if colour is not None:
        keep |= colour[v, u]
    return v[keep], u[keep], z[keep]


def _chroma_change(rgb: NDArray[np.uint8], rgb_bg16: NDArray[np.int16], chroma_bg: NDArray[np.float32], config: SegmentationConfig) -> NDArray[np.bool_]:
    """Per pixel (…,): colour changed (cheap integer test) and chromaticity changed."""
    drgb = np.abs(rgb.astype(np.int16) - rgb_bg16).sum(axis=-1)
    out = drgb > config.background_rgb_change
    idx = np.nonzero(out)
    dc = np.abs(chromaticity(rgb[idx]) - chroma_bg[idx]).sum(axis=-1)
    out[idx] = dc > config.background_chroma
    return out


def _colour_changed(
    frame: RGBDFrame, background: BackgroundModel, near_table: NDArray[np.bool_], config: SegmentationConfig
) -> NDArray[np.bool_]:
    """(H, W) pixels near the table whose chromaticity changed against the background.

    Coarse to fine for speed (a change of light alters every pixel's colour a little): the
    test runs first on every ``colour_grid_px``-th pixel, and at full resolution only in the
    grid cells next to a hit (a part is kept when it is at least a grid cell wide).
    """
    s = int(config.colour_grid_px)
    rgb = np.asarray(frame.rgb)
    h, w = near_table.shape
    coarse = _chroma_change(rgb[::s, ::s], background.rgb16[::s, ::s], background.chroma[::s, ::s], config)
    coarse &= near_table[::s, ::s]
    if not coarse.any():
        return np.zeros((h, w), dtype=bool)
    cells = ndimage.binary_dilation(coarse, structure=np.ones((3, 3), bool))
    cand = np.repeat(np.repeat(cells, s, axis=0), s, axis=1)[:h, :w] & near_table
    out = np.zeros((h, w), dtype=bool)
    v, u = np.nonzero(cand)
    out[v, u] = _chroma_change(rgb[v, u], background.rgb16[v, u], background.chroma[v, u], config)
    return out


def _subtract_cloud(cloud: PointCloud, background: BackgroundModel, config: SegmentationConfig) -> PointCloud:
    """Geometric subtraction: drop points within ``background_depth_m`` of a background point."""
    if len(background.cloud_above_table) == 0 or len(cloud) == 0:
        return cloud
    d, _ = cKDTree(background.cloud_above_table).query(
        cloud.points_world, k=1, distance_upper_bound=config.background_depth_m
    )
    return cloud.subset(~np.isfinite(d))


def cluster_points(points: Array, config: SegmentationConfig) -> NDArray[np.int64]:
    """Cluster labels (N,) (−1 for DBSCAN noise) computed on voxel centres; each point takes
    its voxel's label."""
    if len(points) == 0:
        return np.zeros(0, dtype=np.int64)
    keys = np.floor(points / config.cluster_voxel_m).astype(np.int64)
    keys -= keys.min(axis=0)
    span = keys.max(axis=0) + 1
    flat = (keys[:, 0] * span[1] + keys[:, 1]) * span[2] + keys[:, 2]
    _, inverse, counts = np.unique(flat, return_inverse=True, return_counts=True)
    centres = np.zeros((len(counts), 3))
    np.add.at(centres, inverse, points)
    centres /= counts[:, None]
    if config.cluster_method == "dbscan":
        pc = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(centres))
        lab = np.asarray(pc.cluster_dbscan(eps=config.cluster_eps_m, min_points=config.cluster_min_points), dtype=np.int64)
    elif config.cluster_method == "euclidean":
        pairs = cKDTree(centres).query_pairs(config.cluster_eps_m, output_type="ndarray")
        g = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(len(centres), len(centres)))
        _, lab = connected_components(g, directed=False)
        lab = lab.astype(np.int64)
    else:
        raise ValueError(f"cluster_method must be 'euclidean' or 'dbscan', got {config.cluster_method!r}")
    return lab[inverse]


def segment_objects(
    frame: RGBDFrame,
    background: BackgroundModel | None = None,
    cloud_config: CloudConfig = CloudConfig(),
    config: SegmentationConfig = SegmentationConfig(),
    timings: dict[str, float] | None = None,
) -> SegmentationResult:
    """Object candidates of one frame (never raises for a bad frame; see the module docstring).

    The plane is fitted to a strided subset of the workspace cloud; the height above it is
    then evaluated on the whole image, and only the object pixels are lifted to 3D at full
    resolution.

    Args:
        frame: the RGB-D frame.
        background: the processed background (see :func:`prepare_background`), or None for
            table removal alone.
        timings: when given, receives the seconds of "cloud" and "segmentation".
    """
    t0 = time.perf_counter()
    validate_frame(frame)
    depth = np.asarray(frame.depth, dtype=np.float32)
    valid = valid_depth_mask(depth, cloud_config)
    if not valid.any():
        return SegmentationResult(False, refusal=Refusal(REASON_EMPTY_DEPTH))
    s = int(config.plane_pixel_stride)
    vs, us = np.nonzero(valid[::s, ::s])
    sample = pixels_to_cloud(frame, vs * s, us * s)
    sample = sample.subset(in_workspace(sample.points_world, cloud_config))
    t1 = time.perf_counter()
    if timings is not None:
        timings["cloud"] = t1 - t0
    if len(sample) == 0:
        return SegmentationResult(False, refusal=Refusal(REASON_EMPTY_WORKSPACE))
    T = np.asarray(frame.T_world_camera, float)
    plane = fit_table_plane(sample.points_world, T[:3, 3], config)
    if plane is None:
        return SegmentationResult(False, refusal=Refusal(REASON_NO_TABLE))
    # Height above the plane of every pixel: n · (R ray z + t) + d.
    n_cam = T[:3, :3].T @ plane[:3]
    # The rays are separable (x depends on u only, y on v only), so ray · n is a broadcast sum.
    intr = frame.intrinsics
    rx = ((np.arange(intr.width) - intr.cx) / intr.fx).astype(np.float32)
    ry = ((np.arange(intr.height) - intr.cy) / intr.fy).astype(np.float32)
    ray_n = np.float32(n_cam[0]) * rx[None, :] + (np.float32(n_cam[1]) * ry[:, None] + np.float32(n_cam[2]))
    height = depth * ray_n + np.float32(plane[:3] @ T[:3, 3] + plane[3])
    mask, colour = _object_pixels(frame, valid, height, background, config)
    v, u, z = _filtered_object_pixels(depth, mask, colour, ray_n, float(plane[:3] @ T[:3, 3] + plane[3]), config)
    obj = pixels_to_cloud(frame, v, u, z)
    obj = obj.subset(in_workspace(obj.points_world, cloud_config))
    if background is not None and not _same_camera(frame, background.frame):
        obj = _subtract_cloud(obj, background, config)
    result = _cluster(obj, plane, config)
    if timings is not None:
        timings["segmentation"] = time.perf_counter() - t1
    return result


def _cluster(obj: PointCloud, plane: Array, config: SegmentationConfig) -> SegmentationResult:
    if len(obj) < config.min_cluster_points:
        return SegmentationResult(False, plane_world=plane, n_object_points=len(obj), refusal=Refusal(REASON_NO_OBJECT))
    labels = cluster_points(obj.points_world, config)
    counts = np.bincount(labels[labels >= 0])
    big = np.flatnonzero(counts >= config.min_cluster_points)
    if len(big) > 1 and config.merge_occluded_px > 0:
        labels = merge_occluded(labels, big, obj.pixels, config.merge_occluded_px)
        counts = np.bincount(labels[labels >= 0])
        big = np.flatnonzero(counts >= config.min_cluster_points)
    cands = []
    for lab in big:
        sel = np.flatnonzero(labels == lab)
        cands.append(make_candidate(obj.subset(sel)))
    cands.sort(key=lambda c: -len(c.cloud))
    if not cands:
        return SegmentationResult(False, plane_world=plane, n_object_points=len(obj), refusal=Refusal(REASON_NO_OBJECT))
    return SegmentationResult(True, "", tuple(cands), plane, len(obj))


def merge_occluded(
    labels: NDArray[np.int64], big: NDArray[np.int64], pixels: NDArray[np.int64], radius_px: int
) -> NDArray[np.int64]:
    """Merge clusters whose image regions touch (within ``radius_px``) into one label.

    A part of one object hidden behind another of its parts (a mallet's neck behind its
    head lying on its side, a ladle's neck behind its bowl) cuts the object's points in
    two clusters that are far apart in 3D but adjacent in the image: the nearer part
    occludes the joint. Clusters of separate objects are this close in the image only
    when one occludes the other — the touching case, which the registration reports.

    Args:
        labels: (N,) cluster label per point (−1 noise).
        big: the labels to consider (large enough clusters).
        pixels: (N, 2) int (u, v) pixel of each point.
        radius_px: image distance [px] at which two clusters touch.
    Returns:
        (N,) labels with each merged group carrying its smallest member's label.
    """
    sel = np.isin(labels, big)
    uv = pixels[sel]
    lo = uv.min(axis=0) - radius_px
    hi = uv.max(axis=0) + radius_px + 1
    shape = (int(hi[1] - lo[1]), int(hi[0] - lo[0]))
    lab_img = np.full(shape, -1, dtype=np.int64)
    lab_img[uv[:, 1] - lo[1], uv[:, 0] - lo[0]] = labels[sel]
    structure = np.ones((2 * radius_px + 1, 2 * radius_px + 1), dtype=bool)
    parent = {int(k): int(k) for k in big}

    def find(k: int) -> int:
        while parent[k] != k:
            k = parent[k]
        return k

    for k in big:
        grown = ndimage.binary_dilation(lab_img == k, structure=structure)
        for other in np.unique(lab_img[grown]):
            if other >= 0 and other != k:
                a, b = find(int(k)), find(int(other))
                if a != b:
                    parent[max(a, b)] = min(a, b)
    out = labels.copy()
    for k in big:
        root = find(int(k))
        if root != k:
            out[labels == k] = root
    return out

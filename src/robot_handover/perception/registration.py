"""Pose of a known tool: global initial alignment, ICP refinement and quality gates (000 §II-B).

The observed cluster is a partial view (the camera sees one side), so it is the
*source* and the model's full surface the *target*: every observed point has a
counterpart on the model, and ICP (point-to-plane, Open3D) estimates
``T_tool_world``; the result is its inverse ``T_world_tool``.

Initial alignment by principal axes with the symmetric alternatives tried: the
cluster's principal axes are matched to the model's, and since the signs of the
axes and the order of the two minor axes are not observable from a partial view,
eight alternatives are tried (the primary axis flipped or not × rotations by 0,
90, 180, 270° about it). Each is first shifted by a few translation-only
nearest-neighbour steps (the visible side's centroid is off the model's) and
ranked by its inlier fraction; the best ``coarse_candidates`` are refined by a
short coarse ICP, and the best of those by fitness, less the free-space
violation, by a fine ICP.

Quality gates (the pose is reported, but ``ok`` is False, when any fails):

* fitness — the fraction of observed points within ``inlier_distance_m`` of the model;
* inlier RMSE — their RMS distance;
* free space — the fraction of the model's camera-facing surface points that would lie
  in front of what the camera actually measured (a pose that puts the model where the
  camera saw empty table is wrong, however well the observed points fit);
* support — when the table plane is known, how deep the model would reach below the
  table top (a flipped pose of a nearly symmetric tool often fits the visible side but
  pushes the other side into the table).

The free-space and support terms also rank the hypotheses.
"""

from __future__ import annotations

import time
import weakref
from dataclasses import dataclass

import numpy as np
import open3d as o3d
import trimesh
from numpy.typing import NDArray
from scipy.spatial import cKDTree

from robot_handover.geometry.transforms import R_from_axis_angle, T_inv, make_T
from robot_handover.perception.cloud import CloudConfig, project
from robot_handover.perception.results import (
    REASON_NO_OBJECT,
    REASON_POSE_UNRELIABLE,
    REASON_TOUCHING,
    ObjectCandidate,
    ToolPoseResult,
)
from robot_handover.perception.segmentation import (
    BackgroundModel,
    SegmentationConfig,
    prepare_background,
    principal_axes,
    segment_objects,
)
from robot_handover.signals import RGBDFrame
from robot_handover.tools.model import ToolModel

Array = NDArray[np.float64]
_reg = o3d.pipelines.registration


@dataclass(frozen=True)
class RegistrationConfig:
    """Parameters of :func:`register_tool` and its gates.

    Attributes:
        model_points: surface samples of the model used as the ICP target.
        coarse_voxel_m: voxel size of the observed cluster for the hypothesis ICP [m].
        coarse_distance_m: correspondence distance of the hypothesis ICP [m].
        coarse_iterations: ICP iterations per hypothesis.
        fine_voxel_m: voxel size of the cluster for the final ICP [m].
        fine_distances_m: correspondence distances of the final ICP stages [m] (coarse to fine).
        fine_iterations: ICP iterations per final stage.
        rotations_about_primary: alternatives about the primary axis (4: every 90°).
        coarse_candidates: how many of the ranked alternatives get the coarse ICP.
        max_coarse_points: at most this many (voxelised) cluster points in the ranking and the
            coarse ICP (a seeded subset; speed).
        max_fine_points: at most this many in the fine ICP.
        inlier_distance_m: a point within this distance of the model is an inlier [m]
            (≈ 2.5σ of the axial noise at 0.7 m, Nguyen et al. 2012).
        min_fitness: gate: minimum inlier fraction of the observed points.
        max_rmse_m: gate: maximum inlier RMSE [m].
        free_space_tolerance_m: a model point this far in front of the measured surface violates
            free space [m].
        max_free_space_violation: gate: maximum fraction of violating camera-facing model points.
        max_penetration_m: gate: deepest model point below the table plane [m] (sensor noise
            and the plane fit leave a few mm).
        touching_length_factor: a cluster longer than this × the model's length (+ 2 cm) is two
            objects touching.
        seed: seed of the model sampling.
    """

    model_points: int = 3000
    coarse_voxel_m: float = 0.005
    coarse_distance_m: float = 0.015
    coarse_iterations: int = 12
    fine_voxel_m: float = 0.003
    fine_distances_m: tuple[float, ...] = (0.008, 0.004)
    fine_iterations: int = 15
    rotations_about_primary: int = 4
    coarse_candidates: int = 2
    max_coarse_points: int = 300
    max_fine_points: int = 1500
    inlier_distance_m: float = 0.004
    min_fitness: float = 0.93
    max_rmse_m: float = 0.0025
    free_space_tolerance_m: float = 0.008
    max_free_space_violation: float = 0.08
    max_penetration_m: float = 0.005
    touching_length_factor: float = 1.25
    seed: int = 0


@dataclass(frozen=True, eq=False)
class _ModelCache:
    points: Array  # (N, 3) tool frame
    normals: Array  # (N, 3)
    target: o3d.geometry.PointCloud
    tree: cKDTree
    centroid: Array
    axes: Array
    extent: Array


_CACHE: "weakref.WeakKeyDictionary[ToolModel, dict[int, _ModelCache]]" = weakref.WeakKeyDictionary()


def model_surface(model: ToolModel, n: int = 3000, seed: int = 0) -> _ModelCache:
    """Surface samples with face normals of the model, principal axes; cached per model."""
    per = _CACHE.setdefault(model, {})
    key = (n, seed)
    if key in per:
        return per[key]
    mesh = model.mesh()
    rng = np.random.default_rng(seed)
    p, fi = trimesh.sample.sample_surface(mesh, n, seed=int(rng.integers(2**31)))
    pts = np.asarray(p, float)
    normals = np.asarray(mesh.face_normals[fi], float)
    target = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(pts))
    target.normals = o3d.utility.Vector3dVector(normals)
    c, A, ext = principal_axes(pts)
    cache = _ModelCache(pts, normals, target, cKDTree(pts), c, A, ext)
    per[key] = cache
    return cache


def _midrange(points: Array, axes: Array) -> Array:
    """Centre (3,) of the bounding box of ``points`` (N, 3) along the column ``axes`` (3, 3)."""
    proj = points @ axes
    return axes @ (0.5 * (proj.min(axis=0) + proj.max(axis=0)))


def initial_hypotheses(candidate: ObjectCandidate, model: _ModelCache, n_rot: int = 4) -> list[Array]:
    """Initial T_world_tool (4, 4) alternatives from matched principal axes (see module docstring).

    The translation matches the centres of the bounding boxes along the principal axes, not
    the centroids: a partial view's centroid is pulled toward the densely seen parts, while
    the view's extent along the primary axis is nearly the tool's whole length.
    """
    A, E = candidate.axes_world, model.axes
    a1 = A[:, 0]
    c_obs = _midrange(candidate.cloud.points_world, A)
    c_model = _midrange(model.points, E)
    out = []
    # A compact object (the two largest extents within 1.6x, e.g. a tape measure) has no
    # reliable primary axis: the alternatives with the two major axes swapped are added.
    ext = candidate.extent_m
    swaps = (False, True) if ext[1] > ext[0] / 1.6 or model.extent[1] > model.extent[0] / 1.6 else (False,)
    for swap in swaps:
        S = R_from_axis_angle(A[:, 2], np.pi / 2) if swap else np.eye(3)
        for flip in (False, True):
            F = np.eye(3) if not flip else R_from_axis_angle(A[:, 2], np.pi)
            for k in range(n_rot):
                R = S @ R_from_axis_angle(a1 if not flip else -a1, 2 * np.pi * k / n_rot) @ F @ A @ E.T
                out.append(make_T(R, c_obs - R @ c_model))
    return out


def prescore(
    hypotheses: list[Array], source_world: Array, model: _ModelCache, steps: int = 2
) -> list[tuple[Array, float]]:
    """Translation-only nearest-neighbour alignment of each hypothesis and its inlier fraction (5 mm).

    All hypotheses are processed together (one KD-tree query per step).
    """
    H = len(hypotheses)
    Ts = np.array(hypotheses)
    R, t = Ts[:, :3, :3], Ts[:, :3, 3]
    p_tool = np.einsum("nj,hjk->hnk", source_world, R) - np.einsum("hj,hjk->hk", t, R)[:, None, :]
    shift = np.zeros((H, 1, 3))
    n = source_world.shape[0]
    for _ in range(steps):
        q = (p_tool + shift).reshape(-1, 3)
        d, j = model.tree.query(q, k=1, distance_upper_bound=0.03)
        ok = np.isfinite(d).reshape(H, n)
        jj = np.where(np.isfinite(d), j, 0).reshape(H, n)
        diff = (model.points[jj] - (p_tool + shift)) * ok[..., None]
        cnt = np.maximum(ok.sum(axis=1), 1)[:, None]
        shift += (diff.sum(axis=1) / cnt)[:, None, :]
    d, _ = model.tree.query((p_tool + shift).reshape(-1, 3), k=1)
    score = (d.reshape(H, n) < 0.005).mean(axis=1)
    out = []
    for h in range(H):
        T = Ts[h].copy()
        T[:3, 3] -= R[h] @ shift[h, 0]
        out.append((T, float(score[h])))
    return out


def _capped(pc: o3d.geometry.PointCloud, n_max: int, rng: np.random.Generator) -> o3d.geometry.PointCloud:
    """``pc`` itself, or a random subset of ``n_max`` of its points."""
    n = len(pc.points)
    if n <= n_max:
        return pc
    return pc.select_by_index(np.sort(rng.choice(n, n_max, replace=False)).tolist())


def _icp(source: o3d.geometry.PointCloud, target: o3d.geometry.PointCloud, T_init: Array, dist: float, iters: int):
    return _reg.registration_icp(
        source, target, dist, T_init, _reg.TransformationEstimationPointToPlane(),
        _reg.ICPConvergenceCriteria(relative_fitness=1e-6, relative_rmse=1e-6, max_iteration=iters),
    )


def free_space_violation(
    T_world_tool: Array, model: _ModelCache, frame: RGBDFrame, tolerance_m: float, window_px: int = 2
) -> float:
    """Fraction of camera-facing model points in front of the measured surface by > tolerance_m.

    A model point violates free space when even the nearest valid depth measured in the
    (2 window + 1)² pixels around its projection lies behind it by more than the tolerance:
    the neighbourhood makes the test immune to the sensor's lateral noise and missing pixels
    along the silhouette, where a thin part's projection may land on the table behind it.
    Points projecting outside the image or onto pixels with no valid depth are not counted.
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
    depth = np.asarray(frame.depth, float)
    offs = np.arange(-window_px, window_px + 1)
    du, dv = np.meshgrid(offs, offs)
    uu = np.clip(uv[:, 0:1] + du.ravel()[None], 0, w - 1)
    vv = np.clip(uv[:, 1:2] + dv.ravel()[None], 0, h - 1)
    d = depth[vv, uu]
    d = np.where(np.isfinite(d) & (d > 0), d, np.inf)
    d_near = d.min(axis=1)
    valid = np.isfinite(d_near)
    if not valid.any():
        return 0.0
    return float(np.mean(p[valid, 2] < d_near[valid] - tolerance_m))


def table_penetration(T_world_tool: Array, model: _ModelCache, plane_world: Array | None) -> float:
    """Depth [m] (≥ 0) of the model's lowest surface point below the table plane; 0 without a plane."""
    if plane_world is None or not np.all(np.isfinite(plane_world)):
        return 0.0
    p = model.points @ T_world_tool[:3, :3].T + T_world_tool[:3, 3]
    return float(max(0.0, -np.min(p @ plane_world[:3] + plane_world[3])))


def fit_metrics(source_world: Array, T_world_tool: Array, model: _ModelCache, inlier_m: float) -> tuple[float, float]:
    """Fitness and inlier RMSE [m] of observed points against the model surface at a pose.

    The distance of a point to the surface is its point-to-plane distance to the nearest
    surface sample (the samples are a few mm apart, so the plain nearest-sample distance
    would overstate it); a point is an inlier when that distance is below ``inlier_m`` and
    the nearest sample is within ``inlier_m`` + 5 mm.
    """
    R, t = T_world_tool[:3, :3], T_world_tool[:3, 3]
    p = (source_world - t) @ R
    d_nn, j = model.tree.query(p, k=1, distance_upper_bound=inlier_m + 0.005)
    found = np.isfinite(d_nn)
    if not found.any():
        return 0.0, float("inf")
    jj = j[found]
    d_pp = np.abs(np.sum((p[found] - model.points[jj]) * model.normals[jj], axis=1))
    inl = d_pp < inlier_m
    fitness = float(inl.sum()) / len(p)
    rmse = float(np.sqrt(np.mean(d_pp[inl] ** 2))) if inl.any() else float("inf")
    return fitness, rmse


def register_tool(
    candidate: ObjectCandidate,
    model: ToolModel,
    frame: RGBDFrame,
    config: RegistrationConfig = RegistrationConfig(),
    plane_world: Array | None = None,
) -> ToolPoseResult:
    """Pose of ``model`` from the observed ``candidate`` cluster in ``frame`` (gated).

    ``plane_world`` (4,), the table plane, enables the support gate.
    """
    t0 = time.perf_counter()
    mc = model_surface(model, config.model_points, config.seed)
    pts = candidate.cloud.points_world
    full = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(pts))
    rng = np.random.default_rng(config.seed)
    coarse = _capped(full.voxel_down_sample(config.coarse_voxel_m), config.max_coarse_points, rng)
    fine = _capped(full.voxel_down_sample(config.fine_voxel_m), config.max_fine_points, rng)
    hyps = initial_hypotheses(candidate, mc, config.rotations_about_primary)
    src = np.asarray(coarse.points)
    ranked = sorted(prescore(hyps, src, mc), key=lambda x: -x[1])
    best, best_score = None, -np.inf
    for T0, _ in ranked[: config.coarse_candidates]:
        r = _icp(coarse, mc.target, T_inv(T0), config.coarse_distance_m, config.coarse_iterations)
        T = T_inv(np.asarray(r.transformation))
        fit, _ = fit_metrics(np.asarray(coarse.points), T, mc, config.inlier_distance_m * 1.5)
        viol = free_space_violation(T, mc, frame, config.free_space_tolerance_m)
        pen = table_penetration(T, mc, plane_world)
        score = fit - viol - pen / max(config.max_penetration_m, 1e-6)
        if score > best_score:
            best, best_score = T, score
    T = best
    for dist in config.fine_distances_m:
        r = _icp(fine, mc.target, T_inv(T), dist, config.fine_iterations)
        T = T_inv(np.asarray(r.transformation))
    fitness, rmse = fit_metrics(pts, T, mc, config.inlier_distance_m)
    viol = free_space_violation(T, mc, frame, config.free_space_tolerance_m)
    failed = []
    if fitness < config.min_fitness:
        failed.append(f"fitness {fitness:.2f} < {config.min_fitness}")
    if not rmse <= config.max_rmse_m:
        failed.append(f"rmse {rmse * 1e3:.1f} mm > {config.max_rmse_m * 1e3:.1f} mm")
    if viol > config.max_free_space_violation:
        failed.append(f"free-space violation {viol:.2f} > {config.max_free_space_violation}")
    pen = table_penetration(T, mc, plane_world)
    if pen > config.max_penetration_m:
        failed.append(f"{pen * 1e3:.0f} mm below the table")
    reason = f"{REASON_POSE_UNRELIABLE}: " + ", ".join(failed) if failed else ""
    return ToolPoseResult(
        ok=not failed, reason=reason, T_world_tool=T, fitness=fitness, rmse_m=rmse, free_space_violation=viol,
        timings_s={"registration": time.perf_counter() - t0}, candidate=candidate, n_hypotheses=len(hyps),
    )


@dataclass(frozen=True)
class PerceptionConfig:
    """Configuration of the whole tool perception (cloud, segmentation, registration)."""

    cloud: CloudConfig = CloudConfig()
    segmentation: SegmentationConfig = SegmentationConfig()
    registration: RegistrationConfig = RegistrationConfig()


def select_candidate(
    candidates: tuple[ObjectCandidate, ...], model: ToolModel, config: RegistrationConfig
) -> tuple[ObjectCandidate | None, str]:
    """The candidate whose length best matches the model's; a reason when it is too long."""
    if not candidates:
        return None, REASON_NO_OBJECT
    L = float(model_surface(model, config.model_points, config.seed).extent[0])
    best = min(candidates, key=lambda c: abs(np.log(max(c.extent_m[0], 1e-3) / L)))
    if best.extent_m[0] > config.touching_length_factor * L + 0.02:
        return best, (
            f"{REASON_TOUCHING}: cluster {best.extent_m[0] * 1e3:.0f} mm long, tool {L * 1e3:.0f} mm"
        )
    return best, ""


def perceive_tool(
    frame: RGBDFrame,
    model: ToolModel,
    background: RGBDFrame | BackgroundModel | None = None,
    config: PerceptionConfig = PerceptionConfig(),
) -> ToolPoseResult:
    """The pose of a known tool in one RGB-D frame: cloud → segmentation → registration.

    Args:
        frame: the RGB-D frame (OpenCV camera convention, depth in metres, 0/NaN missing).
        model: the tool's model (parts in the tool frame).
        background: a frame of the same workspace without the tool (processed here), an
            already processed :class:`BackgroundModel` (cheaper per frame), or None.
        config: the stages' parameters.
    Returns:
        A :class:`ToolPoseResult`; ``ok`` False with a reason for an empty depth image, an
        object out of view, touching objects or an unreliable pose. Never raises for those.
    """
    t_start = time.perf_counter()
    timings: dict[str, float] = {}
    if isinstance(background, RGBDFrame):
        t = time.perf_counter()
        background = prepare_background(background, config.cloud, config.segmentation)
        timings["background"] = time.perf_counter() - t
    seg = segment_objects(frame, background, config.cloud, config.segmentation, timings=timings)
    if not seg.ok:
        timings["total"] = time.perf_counter() - t_start
        return ToolPoseResult(False, seg.reason, timings_s=timings)
    cand, why = select_candidate(seg.candidates, model, config.registration)
    if cand is None or why:
        timings["total"] = time.perf_counter() - t_start
        return ToolPoseResult(False, why, timings_s=timings, candidate=cand)
    res = register_tool(cand, model, frame, config.registration, seg.plane_world)
    timings["registration"] = res.timings_s["registration"]
    timings["total"] = time.perf_counter() - t_start
    return ToolPoseResult(
        res.ok, res.reason, res.T_world_tool, res.fitness, res.rmse_m, res.free_space_violation, timings,
        res.candidate, res.n_hypotheses,
    )

"""Pose of a known tool: global initial alignment, ICP refinement and quality gates (000 §II-B).

The observed cluster is a partial view (the camera sees one side), so it is the
*source* and the model's full surface the *target*: every observed point has a
counterpart on the model, and ICP (point-to-plane, Open3D) estimates
``T_tool_world``; the result is its inverse ``T_world_tool``.

Initial alignment by principal axes with the symmetric alternatives tried: the
cluster's principal axes are matched to the model's, and since the signs of the
axes and the order of the two minor axes are not observable from a partial view,
eight alternatives are tried (the primary axis flipped or not × rotations by 0,
90, 180, 270° about it). When the view is shorter than the model (a thin part such
as a stubby screwdriver's 6 mm shaft leaves only a few pixels), each is also tried
with the view's ends aligned to the model's. Each is first shifted by a few
translation-only nearest-neighbour steps (the visible side's centroid is off the
model's) and ranked by its inlier fraction less its free-space violation (the cheap
prescore; the free-space term tells which way round a handle lies whose shaft the
camera does not see, by where that shaft would hide the table); at most ``coarse_candidates``
of the best are refined by a short coarse ICP — those within ``prescore_margin`` of
the best prescore, so only one when it leads — and the best of those by the pose cost
(below) by a fine ICP.

Near-symmetric tools (a spoon upside down, an adjustable wrench flipped over, a
tape measure turned by a quarter): the flipped pose fits the visible surface
almost as well, and whichever the coarse stage reached first used to win. So the
model's *near symmetries* — rotations about its bounding-box centre that move its
surface by more than the symmetry tolerance but less than ``near_symmetry_max_m``
(:func:`robot_handover.perception.symmetry.near_symmetries`) — are each applied to
the refined pose, refined by the fine ICP as well, and all are compared by the
**pose cost** (lower is better)::

    cost = mean(min(d, τ)) / τ            truncated point-to-plane residual, τ = inlier distance
         + free-space violation            (model points where the camera saw empty space)
         + max(0, penetration − p_max) / p_max   (model below the table top)
         + w_c · (colour ratio + chroma)   (only for models with ≥ 2 part colours)

The *colour ratio* uses what the flip does change: which observed point lands on
which part. Every part has a colour (``ToolModel.rgba``); the observed points are
grouped by the colour of the model part they fall on, and the ratio is the
within-group sum of squared RGB deviations over the total one (0: the groups
explain all colour differences, 1: they explain none — also when every point
lands on one colour group). It needs no model of the
lighting: shading spreads each group's colours equally for every hypothesis, while
a wrong assignment mixes the yellow tape with the grey case. *Chroma* adds the
mean chromaticity difference between each observed point and its part's colour
(truncated at ``chroma_scale`` and divided by it): the ratio alone cannot tell
which group is the yellow one.

Quality gates (the pose is reported, but ``ok`` is False, when any fails):

* fitness — the fraction of observed points within ``inlier_distance_m`` of the model;
* inlier RMSE — their RMS distance;
* free space — the fraction of the model's camera-facing surface points that would lie
  in front of what the camera actually measured (a pose that puts the model where the
  camera saw empty table is wrong, however well the observed points fit);
* support — when the table plane is known, how deep the model would reach below the
  table top (a flipped pose of a nearly symmetric tool often fits the visible side but
  pushes the other side into the table);
* ambiguity — the chosen pose's cost must beat every distinct near-symmetric
  alternative by ``min_flip_margin``; when the view cannot tell them apart the pose is
  reported as ambiguous rather than a coin toss passed on.
"""

from __future__ import annotations

import time
import weakref
from dataclasses import dataclass

import numpy as np
import open3d as o3d
import trimesh
from numpy.typing import NDArray
from scipy import ndimage
from scipy.spatial import cKDTree

from robot_handover.geometry.transforms import R_from_axis_angle, T_inv, make_T
from robot_handover.perception.cloud import CloudConfig, project
from robot_handover.perception.results import (
    REASON_NO_OBJECT,
    REASON_POSE_AMBIGUOUS,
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
from robot_handover.perception.symmetry import near_symmetries, tool_symmetries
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
        fine_iterations: ICP iterations per final stage (at most; Open3D stops earlier when
            the fitness and RMSE change by less than ``icp_relative_change``).
        icp_relative_change: ICP convergence: relative change of fitness and RMSE.
        rotations_about_primary: alternatives about the primary axis (4: every 90°).
        coarse_candidates: at most this many of the ranked alternatives get the coarse ICP
            (4: a stubby screwdriver seen without its shaft had its right alternative 4th
            among prescores within 0.05 of each other; each costs ~3 ms).
        prescore_margin: the alternatives whose prescore is within this of the best get the
            coarse ICP (so only the best when it leads the next by this much: early exit).
        max_prescore_points: at most this many (voxelised) cluster points in the prescore.
        prescore_free_space_points: model samples in the prescore's free-space term.
        min_length_gap_m: a view shorter than the model's length by more than this also gets
            the alternatives with its ends aligned to the model's (:func:`initial_hypotheses`) [m].
        max_coarse_points: at most this many in the coarse ICP (a seeded subset; speed).
        max_fine_points: at most this many in the fine ICP and the pose cost.
        max_gate_points: the fitness and RMSE gates are evaluated on at most this many of the
            cluster's points (a seeded subset; the fractions are unchanged in expectation).
        coarse_free_space_points: model points in the free-space term of the coarse ranking.
        inlier_distance_m: a point within this distance of the model is an inlier [m]
            (≈ 2.5σ of the axial noise at 0.7 m, Nguyen et al. 2012); also τ of the pose cost.
        min_fitness: gate: minimum inlier fraction of the observed points.
        max_rmse_m: gate: maximum inlier RMSE [m].
        free_space_tolerance_m: a model point this far in front of the measured surface violates
            free space [m].
        max_free_space_violation: gate: maximum fraction of violating camera-facing model points.
        max_penetration_m: gate: deepest model point below the table plane [m] (sensor noise
            and the plane fit leave a few mm).
        near_symmetry_max_m: a rotation about the model's centre that moves its surface by less
            than this (95th percentile) is a near symmetry whose pose is checked explicitly [m].
            Every flip the gates let through in the first study moved the surface by 4–6.4 mm
            (metal spoon 4.0, tape measure 4.6–5.3, vise-grip 5.3–6.4, adjustable wrench 6.1);
            at ≥ 12 mm (knife, screwdriver, hammer) the coarse ranking separates them.
        exact_symmetry_m: below this the rotation is a symmetry (both poses are right) [m]
            (the tolerance of :func:`~robot_handover.perception.symmetry.tool_symmetries`).
        colour_weight: weight w_c of the colour ratio in the pose cost. The ratio of a right
            pose of the two-coloured tape measure is 0.75–0.87 in the rendered scenes and 1.0
            for its flips, so w_c = 1 makes that difference outweigh a geometric cost
            difference of ~0.05 (a 0.2 mm mean residual).
        chroma_scale: the colour term adds the mean L1 chromaticity difference between each
            observed point and its part's colour, truncated at and divided by this (white light
            and shading keep chromaticity; a tool's pixels differ from the table's by > 0.18,
            see the segmentation's ``background_chroma``, and the yellow tape from the grey case
            by 0.28).
        min_flip_margin: gate: the chosen pose's cost must be lower than every distinct
            near-symmetric alternative's by this much. Measured on rendered scenes of the
            near-symmetric tools: right poses beat their flips by 0.03–0.2 (metal spoon,
            wrenches, vise-grip) and 0.1–0.25 with colour (tape measure); 0.015 keeps most of
            them and rejects the coin tosses.
        same_pose_m: an alternative that the ICP brought back so that it moves the model's
            surface by less than this (95th percentile) from the chosen pose is the same pose
            [m] (the surface samples are ~3 mm apart; an exact symmetry moves it by < 2.5 mm).
        touching_length_factor: a cluster longer than this × the model's length (+ 2 cm) is two
            objects touching.
        seed: seed of the model sampling and the subsets.
    """

    model_points: int = 3000
    coarse_voxel_m: float = 0.005
    coarse_distance_m: float = 0.015
    coarse_iterations: int = 12
    fine_voxel_m: float = 0.003
    fine_distances_m: tuple[float, ...] = (0.008, 0.004)
    fine_iterations: int = 10
    icp_relative_change: float = 1e-4
    rotations_about_primary: int = 4
    coarse_candidates: int = 4
    prescore_margin: float = 0.15
    max_prescore_points: int = 100
    prescore_free_space_points: int = 300
    min_length_gap_m: float = 0.010
    max_coarse_points: int = 200
    max_fine_points: int = 500
    max_gate_points: int = 2000
    coarse_free_space_points: int = 800
    inlier_distance_m: float = 0.004
    min_fitness: float = 0.93
    max_rmse_m: float = 0.0025
    free_space_tolerance_m: float = 0.008
    max_free_space_violation: float = 0.08
    max_penetration_m: float = 0.005
    near_symmetry_max_m: float = 0.008
    exact_symmetry_m: float = 0.0025
    colour_weight: float = 1.0
    chroma_scale: float = 0.15
    min_flip_margin: float = 0.015
    same_pose_m: float = 0.005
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
    colour_group: NDArray[np.int64]  # (N,) colour group of each sample's part, -1 when the part has no colour
    n_colour_groups: int
    group_chroma: Array  # (n_colour_groups, 3) chromaticity r, g, b / (r + g + b) of each group's colour
    near: tuple[Array, ...]  # (4, 4) near symmetries T_tool_tool'
    exact: tuple[Array, ...]  # (4, 4) exact symmetries


_CACHE: "weakref.WeakKeyDictionary[ToolModel, dict[tuple, _ModelCache]]" = weakref.WeakKeyDictionary()


def _colour_groups(model: ToolModel, part_index: NDArray[np.int64]) -> tuple[NDArray[np.int64], Array]:
    """Colour group per sample (parts of the same rgba share one; -1 without rgba) and each
    group's chromaticity (n_groups, 3)."""
    keys: dict[tuple, int] = {}
    per_part = []
    for p in model.parts:
        c = model.rgba.get(p.name)
        if c is None:
            per_part.append(-1)
            continue
        k = tuple(np.round(np.asarray(c[:3], float), 2))
        per_part.append(keys.setdefault(k, len(keys)))
    rgb = np.array(list(keys), float).reshape(-1, 3)
    chroma = rgb / np.maximum(rgb.sum(axis=1, keepdims=True), 1e-6)
    return np.asarray(per_part, np.int64)[part_index], chroma


def model_surface(
    model: ToolModel, n: int = 3000, seed: int = 0, near_symmetry_max_m: float = 0.015, exact_symmetry_m: float = 0.0025
) -> _ModelCache:
    """Surface samples with face normals, part colour groups, principal axes and (near)
    symmetries of the model; cached per model."""
    per = _CACHE.setdefault(model, {})
    key = (n, seed, near_symmetry_max_m, exact_symmetry_m)
    if key in per:
        return per[key]
    mesh = model.mesh()
    rng = np.random.default_rng(seed)
    p, fi = trimesh.sample.sample_surface(mesh, n, seed=int(rng.integers(2**31)))
    pts = np.asarray(p, float)
    normals = np.asarray(mesh.face_normals[fi], float)
    # model.mesh() concatenates the parts in order: a face index names its part.
    face_ends = np.cumsum([len(part.mesh.faces) for part in model.parts])
    part_index = np.searchsorted(face_ends, np.asarray(fi), side="right")
    groups, group_chroma = _colour_groups(model, part_index)
    target = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(pts))
    target.normals = o3d.utility.Vector3dVector(normals)
    c, A, ext = principal_axes(pts)
    compact = ext[1] > ext[0] / 1.6
    near = near_symmetries(model, A, near_symmetry_max_m, exact_symmetry_m, quarter_turns=compact)
    cache = _ModelCache(pts, normals, target, cKDTree(pts), c, A, ext, groups, len(group_chroma), group_chroma, near,
                        tool_symmetries(model))
    per[key] = cache
    return cache


def _model(model: ToolModel, config: "RegistrationConfig") -> _ModelCache:
    return model_surface(model, config.model_points, config.seed, config.near_symmetry_max_m, config.exact_symmetry_m)


def _midrange(points: Array, axes: Array) -> Array:
    """Centre (3,) of the bounding box of ``points`` (N, 3) along the column ``axes`` (3, 3)."""
    proj = points @ axes
    return axes @ (0.5 * (proj.min(axis=0) + proj.max(axis=0)))


def initial_hypotheses(candidate: ObjectCandidate, model: _ModelCache, n_rot: int = 4,
                       min_length_gap_m: float | None = None) -> list[Array]:
    """Initial T_world_tool (4, 4) alternatives from matched principal axes (see module docstring).

    The translation matches the centres of the bounding boxes along the principal axes, not
    the centroids: a partial view's centroid is pulled toward the densely seen parts, while
    the view's extent along the primary axis is nearly the tool's whole length. When it is
    not — the view is shorter than the model along the model's primary axis by more than
    ``min_length_gap_m`` [m], e.g. a 6 mm shaft that leaves 9 of 300 pixels beside its
    handle — the unseen length may lie at either end, so each alternative is also tried
    with the view's two ends aligned to the model's (:func:`_end_aligned`).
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
                T = make_T(R, c_obs - R @ c_model)
                out.append(T)
                if min_length_gap_m is not None:
                    out.extend(_end_aligned(T, candidate.cloud.points_world, model, min_length_gap_m))
    return out


def _end_aligned(T_world_tool: Array, points_world: Array, model: _ModelCache, min_gap_m: float) -> list[Array]:
    """``T_world_tool`` shifted along the model's primary axis so that one end of the view's
    extent along it meets the same end of the model's (two poses), or [] when the view is
    at most ``min_gap_m`` [m] shorter than the model's length."""
    d_world = T_world_tool[:3, :3] @ model.axes[:, 0]
    proj = points_world @ d_world
    gap = float(model.extent[0] - (proj.max() - proj.min()))
    if gap <= min_gap_m:
        return []
    out = []
    for sign in (-1.0, 1.0):
        T = T_world_tool.copy()
        T[:3, 3] += sign * 0.5 * gap * d_world
        out.append(T)
    return out


def prescore(
    hypotheses: list[Array], source_world: Array, model: _ModelCache, steps: int = 2,
    free_space: FreeSpaceCheck | None = None,
) -> list[tuple[Array, float]]:
    """Translation-only nearest-neighbour alignment of each hypothesis and its score: the
    inlier fraction (5 mm), less the free-space violation fraction when ``free_space`` is given.

    The free-space term tells apart alternatives that fit the seen points about equally (a
    hexagonal handle seen without its thin shaft fits either way round) by where the unseen
    rest of the model would be: over table the camera saw.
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
    d, _ = model.tree.query((p_tool + shift).reshape(-1, 3), k=1, distance_upper_bound=0.005)
    score = np.isfinite(d).reshape(H, n).mean(axis=1)
    aligned = Ts.copy()
    aligned[:, :3, 3] -= np.einsum("hij,hj->hi", R, shift[:, 0])
    if free_space is not None:
        score = score - free_space.violations(aligned, model)
    return [(aligned[h], float(score[h])) for h in range(H)]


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


def colour_ratio(colours: Array, groups: NDArray[np.int64]) -> float:
    """Within-group over total sum of squared colour deviations of observed points.

    Args:
        colours: (N, 3) observed RGB in [0, 1].
        groups: (N,) colour group of the model part each point lands on (-1: none; ignored).
    Returns:
        The ratio in [0, 1]; NaN when fewer than two groups are hit or the colours do not vary.
    """
    m = groups >= 0
    c, g = colours[m], groups[m]
    if len(c) < 10 or len(np.unique(g)) < 2:
        return float("nan")
    total = float(((c - c.mean(axis=0)) ** 2).sum())
    if total <= 1e-9:
        return float("nan")
    within = 0.0
    for k in np.unique(g):
        ck = c[g == k]
        within += float(((ck - ck.mean(axis=0)) ** 2).sum())
    return within / total


@dataclass(frozen=True)
class PoseCost:
    """Terms of the pose cost (module docstring) of one pose; ``total`` is their weighted sum."""

    residual: float
    free_space: float
    penetration: float
    colour: float
    total: float


def pose_cost(
    T_world_tool: Array, source_world: Array, source_rgb: Array | None, model: _ModelCache, frame: RGBDFrame,
    plane_world: Array | None, config: RegistrationConfig, free_space_points: int | None = None,
    nearest: NearestDepth | None = None,
) -> PoseCost:
    """The pose cost of ``T_world_tool`` (4, 4) for observed points (N, 3) [m] with colours (N, 3) in [0, 1]."""
    tau = config.inlier_distance_m
    R, t = T_world_tool[:3, :3], T_world_tool[:3, 3]
    p = (source_world - t) @ R
    d_nn, j = model.tree.query(p, k=1, distance_upper_bound=tau + 0.005)
    found = np.isfinite(d_nn)
    jj = np.where(found, j, 0)
    d_pp = np.abs(np.sum((p - model.points[jj]) * model.normals[jj], axis=1))
    residual = float(np.mean(np.where(found, np.minimum(d_pp, tau), tau))) / tau
    mc_fs = model
    if free_space_points is not None and free_space_points < len(model.points):
        mc_fs = _subset_model(model, free_space_points)
    fsv = free_space_violation(T_world_tool, mc_fs, frame, config.free_space_tolerance_m, nearest=nearest)
    pen = max(0.0, table_penetration(T_world_tool, model, plane_world) - config.max_penetration_m) / max(
        config.max_penetration_m, 1e-6)
    col = float("nan")
    if model.n_colour_groups >= 2 and source_rgb is not None:
        g = model.colour_group[jj[found]]
        col = colour_ratio(source_rgb[found], g)
        # Points on one colour group alone: the grouping explains no colour difference.
        col = 1.0 if not np.isfinite(col) else col
        # Chromaticity agreement with the part colours (white light keeps chromaticity).
        known = g >= 0
        if known.any():
            rgb = source_rgb[found][known]
            chroma = rgb / np.maximum(rgb.sum(axis=1, keepdims=True), 1e-6)
            dc = np.abs(chroma - model.group_chroma[g[known]]).sum(axis=1)
            col += float(np.mean(np.minimum(dc, config.chroma_scale))) / config.chroma_scale
    total = residual + fsv + pen + (config.colour_weight * col if np.isfinite(col) else 0.0)
    return PoseCost(residual, fsv, pen, col, total)


_SUBSETS: "weakref.WeakKeyDictionary[_ModelCache, dict[int, _ModelCache]]" = weakref.WeakKeyDictionary()


def _subset_model(model: _ModelCache, n: int) -> _ModelCache:
    """The first ``n`` samples of the model (the samples are in random order), cached."""
    per = _SUBSETS.setdefault(model, {})
    if n not in per:
        per[n] = _ModelCache(
            model.points[:n], model.normals[:n], model.target, model.tree, model.centroid, model.axes, model.extent,
            model.colour_group[:n], model.n_colour_groups, model.group_chroma, model.near, model.exact,
        )
    return per[n]


def same_surface(T_a: Array, T_b: Array, model: _ModelCache, tol_m: float, n: int = 300) -> bool:
    """True when poses ``T_a`` and ``T_b`` (4, 4) put the model's surface in the same place: the
    first ``n`` surface samples moved by T_b⁻¹ T_a stay within ``tol_m`` of the surface (95th
    percentile) — equal poses, or poses that differ by an exact shape symmetry."""
    D = T_inv(T_b) @ T_a
    q = model.points[:n] @ D[:3, :3].T + D[:3, 3]
    d, _ = model.tree.query(q, k=1)
    return bool(np.percentile(d, 95) < tol_m)


def _capped(pc: o3d.geometry.PointCloud, n_max: int, rng: np.random.Generator) -> o3d.geometry.PointCloud:
    """``pc`` itself, or a random subset of ``n_max`` of its points."""
    n = len(pc.points)
    if n <= n_max:
        return pc
    return pc.select_by_index(np.sort(rng.choice(n, n_max, replace=False)).tolist())


def _icp(source: o3d.geometry.PointCloud, target: o3d.geometry.PointCloud, T_init: Array, dist: float, iters: int,
         rel: float = 1e-6):
    return _reg.registration_icp(
        source, target, dist, T_init, _reg.TransformationEstimationPointToPlane(),
        _reg.ICPConvergenceCriteria(relative_fitness=rel, relative_rmse=rel, max_iteration=iters),
    )


def _fine(fine: o3d.geometry.PointCloud, mc: _ModelCache, T_world_tool: Array, config: RegistrationConfig) -> Array:
    """The fine ICP stages from ``T_world_tool``; the refined T_world_tool."""
    T = T_world_tool
    for dist in config.fine_distances_m:
        r = _icp(fine, mc.target, T_inv(T), dist, config.fine_iterations, config.icp_relative_change)
        T = T_inv(np.asarray(r.transformation))
    return T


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


def _n_coarse(scores: Array, config: RegistrationConfig) -> int:
    """How many of the prescores (descending, (H,)) get the coarse ICP: those within
    ``prescore_margin`` of the best, at least one and at most ``coarse_candidates``."""
    close = int(np.sum(scores >= scores[0] - config.prescore_margin))
    return int(np.clip(close, 1, config.coarse_candidates))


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
    mc = _model(model, config)
    pts = candidate.cloud.points_world
    full = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(pts))
    full.colors = o3d.utility.Vector3dVector(candidate.cloud.colors.astype(float) / 255.0)
    rng = np.random.default_rng(config.seed)
    coarse_all = full.voxel_down_sample(config.coarse_voxel_m)
    coarse = _capped(coarse_all, config.max_coarse_points, rng)
    fine = _capped(full.voxel_down_sample(config.fine_voxel_m), config.max_fine_points, rng)
    fine_pts, fine_rgb = np.asarray(fine.points), np.asarray(fine.colors)
    near = NearestDepth.around(frame, candidate.cloud.pixels)
    # 1. Prescore every principal-axes hypothesis on a small subset (cheap), early exit when one leads.
    hyps = initial_hypotheses(candidate, mc, config.rotations_about_primary, config.min_length_gap_m)
    pre = np.asarray(_capped(coarse, config.max_prescore_points, rng).points)
    fs_check = FreeSpaceCheck(frame, near, config.free_space_tolerance_m, config.prescore_free_space_points)
    ranked = sorted(prescore(hyps, pre, mc, free_space=fs_check), key=lambda x: -x[1])
    n_coarse = _n_coarse(np.array([sc for _, sc in ranked]), config)
    # 2. Coarse ICP of the survivors, ranked by the pose cost on the coarse cloud.
    coarse_pts, coarse_rgb = np.asarray(coarse.points), np.asarray(coarse.colors)
    best, best_cost = None, np.inf
    for T0, _ in ranked[:n_coarse]:
        r = _icp(coarse, mc.target, T_inv(T0), config.coarse_distance_m, config.coarse_iterations,
                 config.icp_relative_change)
        T = T_inv(np.asarray(r.transformation))
        c = pose_cost(T, coarse_pts, coarse_rgb, mc, frame, plane_world, config, config.coarse_free_space_points, near)
        if c.total < best_cost:
            best, best_cost = T, c.total
    # 3. Fine ICP of the best, and of each near-symmetric alternative of it.
    T = _fine(fine, mc, best, config)
    cost = pose_cost(T, fine_pts, fine_rgb, mc, frame, plane_world, config, nearest=near)
    alternatives = []
    for S in mc.near:
        Ta = _fine(fine, mc, T @ S, config)
        alternatives.append((Ta, pose_cost(Ta, fine_pts, fine_rgb, mc, frame, plane_world, config, nearest=near)))
    chosen, chosen_cost = T, cost
    for Ta, ca in alternatives:
        if ca.total < chosen_cost.total:
            chosen, chosen_cost = Ta, ca
    margin = float("inf")
    for Ta, ca in [(T, cost)] + alternatives:
        if not same_surface(Ta, chosen, mc, config.same_pose_m):
            margin = min(margin, ca.total - chosen_cost.total)
    T = chosen
    # 4. Gates.
    gate_pts = pts if len(pts) <= config.max_gate_points else pts[np.sort(rng.choice(len(pts), config.max_gate_points, replace=False))]
    fitness, rmse = fit_metrics(gate_pts, T, mc, config.inlier_distance_m)
    viol = free_space_violation(T, mc, frame, config.free_space_tolerance_m, nearest=near)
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
    if failed:
        reason = f"{REASON_POSE_UNRELIABLE}: " + ", ".join(failed)
    elif margin < config.min_flip_margin:
        reason = f"{REASON_POSE_AMBIGUOUS}: a near-symmetric pose costs only {margin:.3f} more (< {config.min_flip_margin})"
    else:
        reason = ""
    return ToolPoseResult(
        ok=not reason, reason=reason, T_world_tool=T, fitness=fitness, rmse_m=rmse, free_space_violation=viol,
        timings_s={"registration": time.perf_counter() - t0}, candidate=candidate, n_hypotheses=len(hyps),
        flip_margin=margin, colour_ratio=chosen_cost.colour,
    )


@dataclass(frozen=True)
class PerceptionConfig:
    """Configuration of the whole tool perception (cloud, segmentation, registration) and
    of what it reports with a pose.

    Attributes:
        axial_error_bound_m: how far a located pose may misplace the tool along its primary
            axis [m], reported with every pose (``ToolEstimate.error_bound_m``, the grasp
            planner's margin). Measured on the demo cell's first frames, the error along the
            tool's x modulo its shape symmetries: stubby screwdriver |e| <= 1.6 mm over 15
            seeds, screwdriver and hammer <= 2.0 mm over 10 seeds each (a shaft slides along
            its axis under ICP; only the ends and steps of the profile hold it).
        equivalent_min_angle_rad: the poses the frame cannot be told from (the located pose
            turned by the tool's exact shape symmetries, ``ToolEstimate.T_world_tool_equivalents``)
            are reported at least this far apart [rad]: a hexagonal handle's six, a round
            handle's continuous symmetry every 60 deg (a presentation search turns up to
            60 deg from each).
    """

    cloud: CloudConfig = CloudConfig()
    segmentation: SegmentationConfig = SegmentationConfig()
    registration: RegistrationConfig = RegistrationConfig()
    axial_error_bound_m: float = 0.002
    equivalent_min_angle_rad: float = float(np.deg2rad(60.0))


def select_candidate(
    candidates: tuple[ObjectCandidate, ...], model: ToolModel, config: RegistrationConfig
) -> tuple[ObjectCandidate | None, str]:
    """The candidate whose length best matches the model's; a reason when it is too long."""
    if not candidates:
        return None, REASON_NO_OBJECT
    L = float(_model(model, config).extent[0])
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
        res.candidate, res.n_hypotheses, res.flip_margin, res.colour_ratio,
    )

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

The model's cached view is in :mod:`~robot_handover.perception.model_surface`, the
hypotheses in :mod:`~robot_handover.perception.pose_hypotheses`, the free-space tests in
:mod:`~robot_handover.perception.free_space` and the pose cost in
:mod:`~robot_handover.perception.pose_cost`; their names are importable from here as well.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import open3d as o3d
from numpy.typing import NDArray

from robot_handover.geometry.transforms import T_inv
from robot_handover.perception.cloud import CloudConfig
# The registration's stages, importable from here as before they got their modules.
from robot_handover.perception.free_space import (  # noqa: F401
    FreeSpaceCheck, NearestDepth, free_space_violation, table_penetration,
)
from robot_handover.perception.model_surface import (  # noqa: F401
    _CACHE, _SUBSETS, _colour_groups, _model, _ModelCache, _subset_model, model_surface,
)
from robot_handover.perception.pose_cost import PoseCost, colour_ratio, fit_metrics, pose_cost, same_surface  # noqa: F401
from robot_handover.perception.pose_hypotheses import (  # noqa: F401
    _end_aligned, _midrange, _n_coarse, initial_hypotheses, prescore,
)
from robot_handover.perception.results import (
    REASON_NO_OBJECT,
    REASON_POSE_AMBIGUOUS,
    REASON_POSE_UNRELIABLE,
    REASON_TOUCHING,
    ObjectCandidate,
    ToolPoseResult,
)
from robot_handover.refusal import Refusal
from robot_handover.perception.segmentation import (
    BackgroundModel,
    SegmentationConfig,
    prepare_background,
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
class _Views:
    """The observed cluster as the registration's stages use it.

    Attributes:
        coarse: voxelised by ``coarse_voxel_m`` and capped: the coarse ICP's source.
        fine: voxelised by ``fine_voxel_m`` and capped: the fine ICP's source.
        fine_pts: its points (N, 3) [m] ...
        fine_rgb: ... and colours (N, 3) in [0, 1], for the pose cost.
    """

    coarse: o3d.geometry.PointCloud
    fine: o3d.geometry.PointCloud
    fine_pts: Array
    fine_rgb: Array


def _views(candidate: ObjectCandidate, config: RegistrationConfig, rng: np.random.Generator) -> _Views:
    """The coarse and the fine cloud of ``candidate`` (their subsets drawn from ``rng``, coarse first)."""
    full = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(candidate.cloud.points_world))
    full.colors = o3d.utility.Vector3dVector(candidate.cloud.colors.astype(float) / 255.0)
    coarse = _capped(full.voxel_down_sample(config.coarse_voxel_m), config.max_coarse_points, rng)
    fine = _capped(full.voxel_down_sample(config.fine_voxel_m), config.max_fine_points, rng)
    return _Views(coarse, fine, np.asarray(fine.points), np.asarray(fine.colors))


@dataclass(frozen=True, eq=False)
class _Scene:
    """What every pose of one registration is scored against: the model, the frame (with its
    nearest depths around the cluster), the table plane (4,) or None, and the settings."""

    mc: _ModelCache
    frame: RGBDFrame
    plane_world: Array | None
    config: RegistrationConfig
    near: NearestDepth

    def cost(self, T_world_tool: Array, pts: Array, rgb: Array, free_space_points: int | None = None) -> PoseCost:
        """:func:`pose_cost` of ``T_world_tool`` (4, 4) for the points (N, 3) with colours (N, 3)."""
        return pose_cost(T_world_tool, pts, rgb, self.mc, self.frame, self.plane_world, self.config,
                         free_space_points, self.near)


def _prescored(hyps: list[Array], coarse: o3d.geometry.PointCloud, scene: _Scene,
               rng: np.random.Generator) -> list[tuple[Array, float]]:
    """The hypotheses shifted and prescored on a subset of the coarse cloud (drawn from
    ``rng``), the best first."""
    config = scene.config
    pre = np.asarray(_capped(coarse, config.max_prescore_points, rng).points)
    fs_check = FreeSpaceCheck(scene.frame, scene.near, config.free_space_tolerance_m, config.prescore_free_space_points)
    return sorted(prescore(hyps, pre, scene.mc, free_space=fs_check), key=lambda x: -x[1])


def _coarse_refined(ranked: list[tuple[Array, float]], coarse: o3d.geometry.PointCloud, scene: _Scene) -> Array:
    """The coarse ICP of the leading prescored poses (:func:`_n_coarse` of them); the one of
    lowest pose cost on the coarse cloud."""
    config = scene.config
    n_coarse = _n_coarse(np.array([sc for _, sc in ranked]), config)
    coarse_pts, coarse_rgb = np.asarray(coarse.points), np.asarray(coarse.colors)
    best, best_cost = None, np.inf
    for T0, _ in ranked[:n_coarse]:
        r = _icp(coarse, scene.mc.target, T_inv(T0), config.coarse_distance_m, config.coarse_iterations,
                 config.icp_relative_change)
        T = T_inv(np.asarray(r.transformation))
        c = scene.cost(T, coarse_pts, coarse_rgb, config.coarse_free_space_points)
        if c.total < best_cost:
            best, best_cost = T, c.total
    return best


def _fine_among_near_symmetries(T_coarse: Array, views: _Views, scene: _Scene) -> tuple[Array, PoseCost, float]:
    """The fine ICP of ``T_coarse`` (4, 4) and of each of its near-symmetric alternatives: the
    pose of lowest cost, its cost, and by how much it beats the cheapest alternative that puts
    the surface elsewhere (the flip margin; inf when there is none)."""
    config, mc = scene.config, scene.mc
    T = _fine(views.fine, mc, T_coarse, config)
    poses = [(T, scene.cost(T, views.fine_pts, views.fine_rgb))]
    for S in mc.near:
        Ta = _fine(views.fine, mc, T @ S, config)
        poses.append((Ta, scene.cost(Ta, views.fine_pts, views.fine_rgb)))
    chosen, chosen_cost = poses[0]
    for Ta, ca in poses[1:]:
        if ca.total < chosen_cost.total:
            chosen, chosen_cost = Ta, ca
    margin = float("inf")
    for Ta, ca in poses:
        if not same_surface(Ta, chosen, mc, config.same_pose_m):
            margin = min(margin, ca.total - chosen_cost.total)
    return chosen, chosen_cost, margin


@dataclass(frozen=True)
class _GateValues:
    """What the quality gates test (module docstring): fitness, inlier RMSE [m], free-space
    violation and depth below the table [m]."""

    fitness: float
    rmse_m: float
    free_space_violation: float
    penetration_m: float


def _gate_values(points_world: Array, T_world_tool: Array, scene: _Scene, rng: np.random.Generator) -> _GateValues:
    """The gates' values of the pose, fitness and RMSE on at most ``max_gate_points`` of the
    cluster's points (N, 3) (a subset drawn from ``rng``)."""
    config, mc = scene.config, scene.mc
    pts = points_world
    if len(pts) > config.max_gate_points:
        pts = pts[np.sort(rng.choice(len(pts), config.max_gate_points, replace=False))]
    fitness, rmse = fit_metrics(pts, T_world_tool, mc, config.inlier_distance_m)
    viol = free_space_violation(T_world_tool, mc, scene.frame, config.free_space_tolerance_m, nearest=scene.near)
    return _GateValues(fitness, rmse, viol, table_penetration(T_world_tool, mc, scene.plane_world))


def _gate_refusal(g: _GateValues, margin: float, config: RegistrationConfig) -> Refusal | None:
    """Why the pose is not ``ok`` (the failed gates, or the ambiguity), or None when it is."""
    failed = []
    if g.fitness < config.min_fitness:
        failed.append(f"fitness {g.fitness:.2f} < {config.min_fitness}")
    if not g.rmse_m <= config.max_rmse_m:
        failed.append(f"rmse {g.rmse_m * 1e3:.1f} mm > {config.max_rmse_m * 1e3:.1f} mm")
    if g.free_space_violation > config.max_free_space_violation:
        failed.append(f"free-space violation {g.free_space_violation:.2f} > {config.max_free_space_violation}")
    if g.penetration_m > config.max_penetration_m:
        failed.append(f"{g.penetration_m * 1e3:.0f} mm below the table")
    if failed:
        return Refusal(REASON_POSE_UNRELIABLE, ", ".join(failed),
                       {"fitness": g.fitness, "rmse_m": g.rmse_m, "free_space_violation": g.free_space_violation,
                        "penetration_m": g.penetration_m})
    if margin < config.min_flip_margin:
        return Refusal(REASON_POSE_AMBIGUOUS, f"a near-symmetric pose costs only {margin:.3f} more "
                                              f"(< {config.min_flip_margin})", {"flip_margin": margin})
    return None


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
    rng = np.random.default_rng(config.seed)
    views = _views(candidate, config, rng)
    scene = _Scene(mc, frame, plane_world, config, NearestDepth.around(frame, candidate.cloud.pixels))
    # 1. Prescore every principal-axes hypothesis on a small subset (cheap), early exit when one leads.
    hyps = initial_hypotheses(candidate, mc, config.rotations_about_primary, config.min_length_gap_m)
    ranked = _prescored(hyps, views.coarse, scene, rng)
    # 2. Coarse ICP of the survivors, ranked by the pose cost on the coarse cloud.
    best = _coarse_refined(ranked, views.coarse, scene)
    # 3. Fine ICP of the best, and of each near-symmetric alternative of it.
    T, chosen_cost, margin = _fine_among_near_symmetries(best, views, scene)
    # 4. Gates.
    gates = _gate_values(candidate.cloud.points_world, T, scene, rng)
    refusal = _gate_refusal(gates, margin, config)
    return ToolPoseResult(
        ok=refusal is None, refusal=refusal, T_world_tool=T, fitness=gates.fitness, rmse_m=gates.rmse_m,
        free_space_violation=gates.free_space_violation, timings_s={"registration": time.perf_counter() - t0},
        candidate=candidate, n_hypotheses=len(hyps), flip_margin=margin, colour_ratio=chosen_cost.colour,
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
) -> tuple[ObjectCandidate | None, Refusal | None]:
    """The candidate whose length best matches the model's (None when there is none) and the
    refusal when there is none or it is too long (else None)."""
    if not candidates:
        return None, Refusal(REASON_NO_OBJECT)
    L = float(_model(model, config).extent[0])
    best = min(candidates, key=lambda c: abs(np.log(max(c.extent_m[0], 1e-3) / L)))
    if best.extent_m[0] > config.touching_length_factor * L + 0.02:
        return best, Refusal(REASON_TOUCHING, f"cluster {best.extent_m[0] * 1e3:.0f} mm long, tool {L * 1e3:.0f} mm",
                             {"cluster_length_m": float(best.extent_m[0]), "tool_length_m": L})
    return best, None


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
        return ToolPoseResult(False, seg.reason, timings_s=timings, refusal=seg.refusal)
    cand, why = select_candidate(seg.candidates, model, config.registration)
    if cand is None or why is not None:
        timings["total"] = time.perf_counter() - t_start
        return ToolPoseResult(False, timings_s=timings, candidate=cand, refusal=why)
    res = register_tool(cand, model, frame, config.registration, seg.plane_world)
    timings["registration"] = res.timings_s["registration"]
    timings["total"] = time.perf_counter() - t_start
    return ToolPoseResult(
        res.ok, res.reason, res.T_world_tool, res.fitness, res.rmse_m, res.free_space_violation, timings,
        res.candidate, res.n_hypotheses, res.flip_margin, res.colour_ratio, res.refusal,
    )

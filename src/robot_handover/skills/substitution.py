"""Tool substitution: map a learned skill onto a novel tool (paper 000 §II-C, TRI-STAR [37]) (layer 4).

Paper 000: "When aligning the objects for global features, the point cloud is
stretched or compressed disproportionately along different axes so that the
bounding boxes of the objects match. [...] When aligning the objects for local
features, the functional part of the object is stretched or compressed
proportionally so that the longest edges of the bounding boxes match. [...] The
system chooses the substitution with a better matching result from these two."

Implementation (Open3D registration, the library TRI-STAR itself uses):

1. Normalise each cloud: centre on the mean, rotate onto its principal axes
   (PCA, right-handed, longest first), centre the bounding box; *local* mode scales
   proportionally so the longest box edge is 1; *global* mode scales the novel cloud
   per axis so its box equals the source's (both with the source's longest edge 1).
2. Try the 24 proper rotations that map box axes onto box axes (6 axis permutations x
   4 sign patterns with determinant +1; TRI-STAR's "6 permutations x 4 flips"; the
   improper half would mirror the tool, which no rigid substitution can do), each
   refined by point-to-point ICP (optionally plus one RANSAC-on-FPFH registration refined
   by ICP, ``use_ransac``, off by default); voxel 0.02 on the normalised clouds (TRI-STAR's
   value).
3. Score = mean of the two directed fitness values (fraction of each cloud's points
   with a partner of the other within ``max_corr_factor`` x voxel) - symmetric, so a
   small part lying inside a big one does not score 1. *Global* mode scores the whole
   tools; *local* mode scores the functional parts, each sampled densely on its own
   (``n_functional_points``; the skill stores the source's), since in a whole-tool sample
   a small working end has too few points to register (a screwdriver's tip: 36 of 2,000).
4. Mode choice. Paper 000 keeps "the substitution with a better matching result", but
   the two raw scores are not on one scale: the global alignment stretches the novel
   cloud onto the source's box with three free scale factors, so at the 0.02 voxel any two
   elongated flat tools score 0.95-1.0 (a featureless ellipsoid in the knife's box scores
   0.98 against the knife), and the global fit cannot tell one end of a flat tool from the
   other (a knife's blade fits a spoon's handle at 0.993, its bowl at 0.94); the local
   alignment has one scale factor and scores 0.15-0.33 for unrelated working ends. So the
   comparison is made on the local score's own scale: the local alignment is taken when
   its functional parts match (score >= ``local_min_fitness``, a majority of points with a
   partner), otherwise the global one - which is what carries an improvised use to another
   part (a spatula's push onto a screwdriver's handle: tip-to-blade scores 0.15-0.2).
5. The source contact area is carried over by nearest points in the aligned,
   normalised space of the winning mode: every novel point within ``contact_radius`` of a
   source contact point, and for each source contact point its nearest novel point
   (TRI-STAR uses a Mahalanobis threshold of 1.0; a Euclidean radius in the normalised
   space is the same idea without a covariance estimate per point). In local mode only
   the novel tool's functional points are candidates: the local alignment registers the
   functional parts alone, so where the rest of the tool lands says nothing.
6. A substitution is returned with ``reliable=False`` (callers must not use it silently;
   ``skill_for`` raises) when its score is below its mode's threshold (``min_fitness``
   global, ``local_min_fitness`` local), when a global one's boxes' aspect ratios differ
   by more than ``max_aspect_log_ratio``, or when the transferred contact area falls apart
   into more connected patches (``contact_link``) than the source's: one working surface
   smeared over separate places of the novel tool is no usable contact.

The result relates the frames: ``p_source = L @ p_novel + b`` (an affine map; L has
the non-uniform scaling in global mode); its rotation part ``R_source_novel`` (polar
decomposition of L) turns the learned start orientation into the novel tool's:
``R_goal_novel = R_goal_source @ R_source_novel``.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np
import open3d as o3d
from numpy.typing import NDArray
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from robot_handover.geometry.transforms import make_T
from robot_handover.skills.clouds import MIN_TOOL_POINTS, functional_cloud, tool_cloud
from robot_handover.skills.types import TaskSkill
from robot_handover.tools.model import ToolModel

Array = NDArray[np.float64]

GLOBAL = "global"
LOCAL = "local"

# RANSAC on small normalised clouds warns about few mutual-filter correspondences on stdout
# (it then falls back to all correspondences, which is what we want): keep stdout for results.
o3d.utility.set_verbosity_level(o3d.utility.VerbosityLevel.Error)


@dataclass(frozen=True)
class SubstitutionConfig:
    """Parameters of the substitution.

    Attributes:
        voxel: voxel size on the normalised clouds (TRI-STAR: 0.02).
        max_corr_factor: ICP / fitness correspondence distance in voxels.
        icp_iterations: ICP iterations per candidate.
        use_ransac: add the RANSAC-on-FPFH candidate (TRI-STAR's global registration). Off by
            default: paper 000 defines both alignments by the bounding boxes (box edges matched
            per axis, or longest edges matched), which the 24 box-axis candidates cover; a free
            RANSAC rotation leaves that premise and lets unrelated working ends fit askew (a
            spatula's blade against a screwdriver's tip: local score 0.38-0.43 with it, 0.15-0.2
            without), and it doubles the transfer time.
        ransac_iterations: RANSAC iterations.
        contact_radius: contact transfer radius on the normalised clouds.
        min_fitness: below this score a *global* substitution is unreliable. Chosen from the
            bench: matching tools score 0.75-1.0, a tool of another shape (a hammer for a
            screwdriver's tip) about 0.5-0.65.
        local_min_fitness: the *local* (functional-part) score from which the local alignment
            is taken, and below which a local substitution is unreliable: at least half of
            the points of the two functional parts find a partner (a majority). Measured on
            the bench: working ends of one kind 0.54-0.97 (bowl/bowl 0.97, blade/saw blade
            0.82, knife blade/spoon bowl 0.57, tip/tip 0.54), unrelated ones 0.15-0.33 (a
            spatula's blade or a hammer's head against a screwdriver's tip, a spatula's blade
            against a wrench's jaws). Not tuned per tool: one value for every pair.
        max_aspect_log_ratio: a *global* alignment is also unreliable when the two boxes'
            middle-to-longest edge ratios differ by more than this factor (log; 4x): the
            non-uniform scaling then fits a squashed copy (a ball scaled into a screwdriver's
            box matches it well), which is no evidence of a similar tool. The thinnest edge
            is left out: flat tools differ most there (a 1 mm ruler, a 16 mm spatula).
        contact_link: two contact points belong to one connected patch when they are closer
            than this fraction of their tool's longest box edge (single linkage; 0.1 = five
            voxels of the normalised clouds: places farther apart are different places of the
            tool whatever its sampling density); see ``max_extra_contact_patches``.
        contact_patch_min_fraction: a patch counts when it holds at least this fraction of
            the contact points (a stray point or two does not make a patch).
        max_extra_contact_patches: a substitution is unreliable when the transferred contact
            area splits into more counted patches than the source's area plus this number: the
            alignment then smeared one working surface over separate places of the novel tool.
        local_tie_tolerance: in *local* mode, candidates scoring within this much of the best
            are ties (a symmetric working end - an oval bowl, a flat blade - fits the same way
            turned end for end, and a small detail such as a bevel decides by a few hundredths);
            among the ties the one that also maps the rest of the tool to the same side as the
            source's (the direction from the functional part's centroid to the whole tool's)
            wins, so a spoon's bowl is not substituted upside down with the handle in the pot.
        n_points: points sampled on a novel tool's surface.
        n_functional_points: points sampled on a novel tool's functional part(s) alone for the
            local alignment.
        min_functional_points: fewest functional points of either tool for a local alignment.
        seed: seed of sampling and RANSAC.
    """

    voxel: float = 0.02
    max_corr_factor: float = 2.0
    icp_iterations: int = 30
    use_ransac: bool = False
    ransac_iterations: int = 20000
    contact_radius: float = 0.02
    min_fitness: float = 0.6
    local_min_fitness: float = 0.5
    max_aspect_log_ratio: float = float(np.log(4.0))
    contact_link: float = 0.1
    contact_patch_min_fraction: float = 0.1
    max_extra_contact_patches: int = 0
    local_tie_tolerance: float = 0.05
    n_points: int = 2000
    n_functional_points: int = 1000
    min_functional_points: int = 30
    seed: int = 0


@dataclass(frozen=True, eq=False)
class Substitution:
    """A learned skill's source tool aligned with a novel tool.

    Attributes:
        tool_name: the novel tool.
        alignment: "global" or "local" (the winner).
        fitness: its score in [0, 1] (see module docstring).
        scores: best score of each mode that ran, e.g. {"global": 0.8, "local": 0.9}.
        reliable: passed every check (fitness >= the winning mode's threshold, box aspect,
            one contact patch per source patch); see ``reason``.
        L_source_novel: linear part (3, 3) of the map novel tool frame -> source tool frame.
        b_source_novel: its offset (3,) [m].
        R_source_novel: rotation part of L (3, 3).
        novel_points_tool: the novel cloud (N, 3) [m], novel tool frame.
        novel_part_index: part index of each novel point (N,), -1 where unknown.
        contact_indices: indices (M,) of the transferred contact area in the novel cloud.
        min_fitness: the fitness threshold of the winning mode.
        aspect_log_ratio: |log| of the ratio of the boxes' middle-to-longest edge ratios.
        reason: why the substitution is unreliable ("" when reliable).
        contact_patches: connected patches of the transferred contact area (see
            ``SubstitutionConfig.max_extra_contact_patches``).
    """

    tool_name: str
    alignment: str
    fitness: float
    scores: dict[str, float]
    reliable: bool
    L_source_novel: Array
    b_source_novel: Array
    R_source_novel: Array
    novel_points_tool: Array
    novel_part_index: NDArray[np.int64]
    contact_indices: NDArray[np.int64]
    min_fitness: float
    aspect_log_ratio: float = 0.0
    reason: str = ""
    contact_patches: int = 1

    @property
    def contact_points_tool(self) -> Array:
        """The transferred contact area (M, 3) [m] in the novel tool's frame."""
        return self.novel_points_tool[self.contact_indices]

    @property
    def contact_center_tool(self) -> Array:
        """Centre of the bounding box of the transferred contact area (3,) [m]."""
        p = self.contact_points_tool
        return 0.5 * (p.min(axis=0) + p.max(axis=0))


def _box_rotations() -> list[Array]:
    """The 24 proper rotations mapping coordinate axes onto coordinate axes."""
    out = []
    for perm in itertools.permutations(range(3)):
        for signs in itertools.product((1.0, -1.0), repeat=3):
            G = np.zeros((3, 3))
            for i, j in enumerate(perm):
                G[i, j] = signs[i]
            if np.linalg.det(G) > 0:
                out.append(G)
    return out


_ROTATIONS = _box_rotations()


def _pca_frame(P: Array) -> tuple[Array, Array, Array]:
    """(R (3, 3) principal axes as columns, right-handed, longest first; centre (3,) of the
    box in world; box extents (3,))."""
    m = P.mean(axis=0)
    w, V = np.linalg.eigh(np.cov((P - m).T))
    R = V[:, np.argsort(w)[::-1]]
    if np.linalg.det(R) < 0:
        R[:, 2] *= -1
    Q = (P - m) @ R
    lo, hi = Q.min(axis=0), Q.max(axis=0)
    c = m + R @ ((lo + hi) / 2)
    return R, c, hi - lo


def _normaliser(P: Array, scale: Array) -> Array:
    """4x4 affine: p -> diag(scale) R^T (p - c) with the PCA frame of P."""
    R, c, _ = _pca_frame(P)
    A = np.eye(4)
    A[:3, :3] = np.diag(scale) @ R.T
    A[:3, 3] = -A[:3, :3] @ c
    return A


def _apply(A: Array, P: Array) -> Array:
    return P @ A[:3, :3].T + A[:3, 3]


def _pcd(P: Array) -> o3d.geometry.PointCloud:
    pc = o3d.geometry.PointCloud()
    pc.points = o3d.utility.Vector3dVector(np.ascontiguousarray(P, dtype=float))
    return pc


def _fitness(A: Array, B: Array, d: float, tA: cKDTree | None = None, tB: cKDTree | None = None) -> float:
    tA = tA or cKDTree(A)
    tB = tB or cKDTree(B)
    fa = float(np.mean(np.isfinite(tB.query(A, distance_upper_bound=d)[0])))
    fb = float(np.mean(np.isfinite(tA.query(B, distance_upper_bound=d)[0])))
    return 0.5 * (fa + fb)


def _register(src_norm: Array, nov_norm: Array, nov_per_candidate: list[Array], cfg: SubstitutionConfig,
              tie_break=None, tie_tolerance: float = 0.0) -> tuple[Array, float]:
    """Best 4x4 map (on top of the candidate's pre-map) from normalised novel to normalised source.

    Args:
        src_norm: normalised source cloud (N, 3).
        nov_norm: normalised novel cloud (M, 3) (RANSAC candidate input).
        nov_per_candidate: for each pre-map candidate, the novel cloud after it.
        tie_break: ``(candidate index, refinement (4, 4)) -> float``; among the candidates
            scoring within ``tie_tolerance`` of the best, the one it rates highest wins.

    Returns:
        (index of the winning candidate (len(nov_per_candidate) for RANSAC), 4x4 refinement), score.
    """
    v = cfg.voxel
    d = cfg.max_corr_factor * v
    tgt = _pcd(src_norm).voxel_down_sample(v)
    tgt_np = np.asarray(tgt.points)
    t_tree = cKDTree(tgt_np)
    crit = o3d.pipelines.registration.ICPConvergenceCriteria(max_iteration=cfg.icp_iterations)
    est = o3d.pipelines.registration.TransformationEstimationPointToPoint()
    best = (-1.0, 0, np.eye(4))
    inputs = list(nov_per_candidate)
    ransac_T = None
    if cfg.use_ransac:
        src_d = _pcd(nov_norm).voxel_down_sample(v)
        for pc in (src_d, tgt):
            pc.estimate_normals(o3d.geometry.KDTreeSearchParamHybrid(radius=2 * v, max_nn=30))
        feat = [
            o3d.pipelines.registration.compute_fpfh_feature(pc, o3d.geometry.KDTreeSearchParamHybrid(radius=5 * v, max_nn=100))
            for pc in (src_d, tgt)
        ]
        o3d.utility.random.seed(cfg.seed)
        res = o3d.pipelines.registration.registration_ransac_based_on_feature_matching(
            src_d, tgt, feat[0], feat[1], True, 1.5 * v, est, 3,
            [o3d.pipelines.registration.CorrespondenceCheckerBasedOnDistance(1.5 * v)],
            o3d.pipelines.registration.RANSACConvergenceCriteria(cfg.ransac_iterations, 0.999),
        )
        ransac_T = np.asarray(res.transformation)
        inputs.append(_apply(ransac_T, nov_norm))
    results = []
    for k, P in enumerate(inputs):
        src = _pcd(P).voxel_down_sample(v)
        r = o3d.pipelines.registration.registration_icp(src, tgt, d, np.eye(4), est, crit)
        T = np.asarray(r.transformation)
        score = _fitness(_apply(T, np.asarray(src.points)), tgt_np, d, tB=t_tree)
        T_full = T @ (ransac_T if (ransac_T is not None and k == len(inputs) - 1) else np.eye(4))
        results.append((score, k, T_full))
        if score > best[0]:
            best = (score, k, T_full)
    if tie_break is not None:
        ties = [r for r in results if r[0] >= best[0] - tie_tolerance]
        best = max(ties, key=lambda r: (tie_break(r[1], r[2]), r[0]))
    return (best[1], best[2]), best[0]


def _align(
    src: Array, nov: Array, mode: str, cfg: SubstitutionConfig, rest_dirs: tuple[Array, Array] | None = None
) -> tuple[Array, float, Array, Array]:
    """Align ``nov`` onto ``src`` (both (·, 3) tool-frame clouds) in ``mode``.

    ``rest_dirs`` = (source, novel) unit directions (3,) in their tool frames from the
    aligned part's centroid toward the whole tool's: ties within ``local_tie_tolerance``
    go to the candidate that maps the novel direction closest onto the source's.

    Returns:
        M (4, 4) affine map novel tool frame -> source tool frame, score,
        N_s (4, 4) source normaliser, and the 4x4 map novel tool frame -> source normalised.
    """
    _, _, ext_s = _pca_frame(src)
    _, _, ext_n = _pca_frame(nov)
    s_s = 1.0 / ext_s.max()
    N_s = _normaliser(src, np.full(3, s_s))
    src_n = _apply(N_s, src)
    N_n = _normaliser(nov, np.full(3, 1.0 / ext_n.max()))
    nov_n = _apply(N_n, nov)
    pre = []
    for G in _ROTATIONS:
        A = np.eye(4)
        A[:3, :3] = G
        if mode == GLOBAL:
            e = np.abs(G) @ (ext_n / ext_n.max())  # novel box extents after G
            A[:3, :3] = np.diag((ext_s * s_s) / np.maximum(e, 1e-9)) @ G
        pre.append(A)
    tie_break = None
    if rest_dirs is not None:
        d_src, d_nov = rest_dirs

        def tie_break(k: int, T: Array) -> float:
            A = pre[k] if k < len(pre) else np.eye(4)
            L = (np.linalg.inv(N_s) @ T @ A @ N_n)[:3, :3]
            m = L @ d_nov
            return float(np.dot(m, d_src) / max(np.linalg.norm(m), 1e-12))

    (k, T), score = _register(src_n, nov_n, [_apply(A, nov_n) for A in pre], cfg, tie_break,
                              cfg.local_tie_tolerance)
    pre_k = pre[k] if k < len(pre) else np.eye(4)
    to_src_norm = T @ pre_k @ N_n
    M = np.linalg.inv(N_s) @ to_src_norm
    return M, score, N_s, to_src_norm


def _contact_patches(P: Array, cloud: Array, cfg: SubstitutionConfig) -> int:
    """Number of connected patches (single linkage at ``contact_link`` x the longest box edge
    of ``cloud`` (K, 3)) of the contact points ``P`` (M, 3) holding at least
    ``contact_patch_min_fraction`` of them."""
    if len(P) == 0:
        return 0
    link = cfg.contact_link * float(_pca_frame(cloud)[2].max())
    pairs = cKDTree(P).query_pairs(max(link, 1e-9), output_type="ndarray")
    G = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(len(P), len(P))) if len(pairs) else coo_matrix((len(P), len(P)))
    _, lab = connected_components(G, directed=False)
    sizes = np.bincount(lab)
    return int(np.sum(sizes >= cfg.contact_patch_min_fraction * len(P)))


def _transfer_contact(
    to_src_norm: Array, N_s: Array, P: Array, candidates: NDArray[np.bool_], skill: TaskSkill, cfg: SubstitutionConfig
) -> NDArray[np.int64]:
    """Indices into ``P`` of the transferred contact area: among the ``candidates`` points, every
    one within ``contact_radius`` of a source contact point in the aligned, normalised space,
    and each source contact point's nearest candidate."""
    cand = np.flatnonzero(candidates)
    nov_in = _apply(to_src_norm, P[cand])
    c_src = _apply(N_s, skill.contact_area.points_tool)
    tree = cKDTree(nov_in)
    near = tree.query_ball_point(c_src, r=cfg.contact_radius)
    idx = set(int(i) for lst in near for i in lst)
    idx.update(int(i) for i in tree.query(c_src)[1])
    return cand[np.array(sorted(idx), dtype=np.int64)]


def substitute(
    skill: TaskSkill,
    tool: ToolModel | None = None,
    cfg: SubstitutionConfig | None = None,
    points_tool: Array | None = None,
    part_index: NDArray[np.int64] | None = None,
    part_roles: tuple[str, ...] | None = None,
    tool_name: str | None = None,
    functional_points_tool: Array | None = None,
) -> Substitution:
    """Align the skill's source tool with a novel tool and carry the contact area over.

    Give either ``tool`` (its surface is sampled, and its functional part(s) densely) or a
    cloud ``points_tool`` (N, 3) [m] with optional ``part_index`` (N,) and ``part_roles``
    (one role per part index), e.g. a Workshop tool's labelled cloud. The local alignment
    uses ``functional_points_tool`` (F, 3) [m] when given, else the dense sample of
    ``tool``'s functional parts, else the cloud's points on functional parts.

    Raises:
        ValueError: neither a tool nor a cloud, or a cloud with fewer than MIN_TOOL_POINTS
            points, or a tool mesh too small to sample.
    """
    cfg = cfg or SubstitutionConfig()
    if points_tool is None:
        if tool is None:
            raise ValueError("substitute needs a novel tool or its point cloud (points_tool)")
        points_tool, part_index = tool_cloud(tool, cfg.n_points, cfg.seed)
        part_roles = tuple(p.role for p in tool.parts)
    P = np.asarray(points_tool, dtype=float)
    if P.ndim != 2 or P.shape[1] != 3 or not np.all(np.isfinite(P)):
        raise ValueError(f"novel tool cloud must be a finite (N, 3) array, got shape {P.shape}")
    if len(P) < MIN_TOOL_POINTS:
        raise ValueError(f"novel tool cloud has {len(P)} points; need at least {MIN_TOOL_POINTS} for a substitution")
    if part_index is None:
        part_index = -np.ones(len(P), dtype=np.int64)
    part_index = np.asarray(part_index, dtype=np.int64)
    if part_index.shape != (len(P),):
        raise ValueError(f"part_index must have one entry per cloud point ({len(P)},), got shape {part_index.shape}")
    name = tool_name or (tool.name if tool is not None else "cloud")
    src = skill.source_points_tool

    nov_func = (
        np.asarray([part_roles[i] == "functional" if i >= 0 else False for i in part_index], dtype=bool)
        if part_roles is not None
        else np.zeros(len(P), dtype=bool)
    )
    if functional_points_tool is not None:
        F_nov = np.asarray(functional_points_tool, dtype=float).reshape(-1, 3)
    elif tool is not None:
        F_nov = functional_cloud(tool, cfg.n_functional_points, cfg.seed)
    else:
        F_nov = P[nov_func]
    F_src = skill.functional_cloud_tool

    results: dict[str, tuple[Array, float, Array, Array]] = {GLOBAL: _align(src, P, GLOBAL, cfg)}
    if len(F_src) >= cfg.min_functional_points and len(F_nov) >= cfg.min_functional_points and nov_func.any():
        def _rest_dir(whole: Array, part: Array) -> Array | None:
            d = np.mean(whole, axis=0) - np.mean(part, axis=0)
            n = float(np.linalg.norm(d))
            return d / n if n > 1e-6 else None

        d_s, d_n = _rest_dir(src, F_src), _rest_dir(P, F_nov)
        results[LOCAL] = _align(F_src, F_nov, LOCAL, cfg, None if d_s is None or d_n is None else (d_s, d_n))
    scores = {k: float(v[1]) for k, v in results.items()}
    # Mode choice (see the module docstring, step 4): the local alignment when its functional
    # parts match (score >= local_min_fitness), else the global one.
    mode = LOCAL if scores.get(LOCAL, -1.0) >= cfg.local_min_fitness else GLOBAL
    threshold = cfg.local_min_fitness if mode == LOCAL else cfg.min_fitness
    M, score, N_s, to_src_norm = results[mode]

    candidates = nov_func if mode == LOCAL else np.ones(len(P), dtype=bool)
    contact = _transfer_contact(to_src_norm, N_s, P, candidates, skill, cfg)

    ext_s = _pca_frame(src)[2]
    ext_n = _pca_frame(P)[2]
    aspect = float(abs(np.log((ext_s[1] / ext_s[0]) / max(ext_n[1] / ext_n[0], 1e-9))))
    n_src_patches = _contact_patches(skill.contact_area.points_tool, src, cfg)
    n_patches = _contact_patches(P[contact], P, cfg)
    reason = ""
    if score < threshold:
        reason = f"{mode} fitness {score:.3f} < {threshold:.3f}"
    elif mode == GLOBAL and aspect > cfg.max_aspect_log_ratio:
        reason = f"bounding-box aspect ratios differ by {np.exp(aspect):.1f}x > {np.exp(cfg.max_aspect_log_ratio):.1f}x"
    elif n_patches > n_src_patches + cfg.max_extra_contact_patches:
        reason = (
            f"the transferred contact area falls apart into {n_patches} separate patches "
            f"(the source's has {n_src_patches})"
        )
    L, b = M[:3, :3], M[:3, 3]
    U, _, Vt = np.linalg.svd(L)
    R = U @ Vt
    if np.linalg.det(R) < 0:  # cannot happen for the proper candidates; kept as a guard
        U[:, -1] *= -1
        R = U @ Vt
    return Substitution(
        tool_name=name,
        alignment=mode,
        fitness=float(score),
        scores=scores,
        reliable=not reason,
        L_source_novel=L,
        b_source_novel=b,
        R_source_novel=R,
        novel_points_tool=P,
        novel_part_index=part_index,
        contact_indices=contact,
        min_fitness=threshold,
        aspect_log_ratio=aspect,
        reason=reason,
        contact_patches=n_patches,
    )


def identity_substitution(skill: TaskSkill) -> Substitution:
    """The source tool itself (no alignment): its own contact area, fitness 1."""
    return Substitution(
        tool_name=skill.source_tool,
        alignment="identity",
        fitness=1.0,
        scores={"identity": 1.0},
        reliable=True,
        L_source_novel=np.eye(3),
        b_source_novel=np.zeros(3),
        R_source_novel=np.eye(3),
        novel_points_tool=skill.source_points_tool,
        novel_part_index=skill.source_part_index,
        contact_indices=skill.contact_area.indices,
        min_fitness=0.0,
    )


def novel_start_pose(skill: TaskSkill, sub: Substitution) -> Array:
    """The novel tool's start-of-use pose in the goal frame (4, 4): the learned start
    orientation turned by the substitution, placed so the novel contact centre is where
    the source contact centre was."""
    T_gs = skill.contact_pose_class.T_goal_tool_start
    R = T_gs[:3, :3] @ sub.R_source_novel
    p_goal_contact = T_gs[:3, :3] @ skill.contact_area.center_tool + T_gs[:3, 3]
    return make_T(R, p_goal_contact - R @ sub.contact_center_tool)

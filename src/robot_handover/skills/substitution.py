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

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from robot_handover.geometry.transforms import make_T

# Steps 1-3 (normalisation, candidates, ICP, scores) are in skills/alignment.py.
from robot_handover.skills.alignment import GLOBAL, LOCAL, align, apply_affine, pca_frame
from robot_handover.skills.clouds import MIN_TOOL_POINTS, functional_cloud, tool_cloud
from robot_handover.skills.types import TaskSkill
from robot_handover.tools.model import ToolModel

Array = NDArray[np.float64]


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


def _contact_patches(P: Array, cloud: Array, cfg: SubstitutionConfig) -> int:
    """Number of connected patches (single linkage at ``contact_link`` x the longest box edge
    of ``cloud`` (K, 3)) of the contact points ``P`` (M, 3) holding at least
    ``contact_patch_min_fraction`` of them."""
    if len(P) == 0:
        return 0
    link = cfg.contact_link * float(pca_frame(cloud)[2].max())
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
    nov_in = apply_affine(to_src_norm, P[cand])
    c_src = apply_affine(N_s, skill.contact_area.points_tool)
    tree = cKDTree(nov_in)
    near = tree.query_ball_point(c_src, r=cfg.contact_radius)
    idx = set(int(i) for lst in near for i in lst)
    idx.update(int(i) for i in tree.query(c_src)[1])
    return cand[np.array(sorted(idx), dtype=np.int64)]


@dataclass(frozen=True, eq=False)
class _NovelCloud:
    """The novel tool as the substitution sees it.

    Attributes:
        name: its name in the result.
        points: its cloud (N, 3) [m, novel tool frame].
        part_index: part index of each point (N,), -1 where unknown.
        is_functional: whether each point lies on a functional part (N,).
        functional_points: the points (F, 3) [m, novel tool frame] the local alignment registers.
    """

    name: str
    points: Array
    part_index: NDArray[np.int64]
    is_functional: NDArray[np.bool_]
    functional_points: Array


def _checked_cloud(points_tool: Array, part_index: NDArray[np.int64] | None) -> tuple[Array, NDArray[np.int64]]:
    """The cloud as a finite (N, 3) float array [m] and its part indices (N,) (-1 when not given).

    Raises:
        ValueError: a cloud of another shape, not finite, with fewer than MIN_TOOL_POINTS
            points, or part indices not one per point.
    """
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
    return P, part_index


def _novel_cloud(
    tool: ToolModel | None,
    cfg: SubstitutionConfig,
    points_tool: Array | None,
    part_index: NDArray[np.int64] | None,
    part_roles: tuple[str, ...] | None,
    tool_name: str | None,
    functional_points_tool: Array | None,
) -> _NovelCloud:
    """The novel tool's cloud, part labels and functional points (see :func:`substitute`)."""
    if points_tool is None:
        if tool is None:
            raise ValueError("substitute needs a novel tool or its point cloud (points_tool)")
        points_tool, part_index = tool_cloud(tool, cfg.n_points, cfg.seed)
        part_roles = tuple(p.role for p in tool.parts)
    P, part_index = _checked_cloud(points_tool, part_index)
    name = tool_name or (tool.name if tool is not None else "cloud")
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
    return _NovelCloud(name, P, part_index, nov_func, F_nov)


def _rest_dir(whole: Array, part: Array) -> Array | None:
    """Unit direction (3,) from the centroid of ``part`` (F, 3) to that of ``whole`` (N, 3);
    None when they (nearly) coincide."""
    d = np.mean(whole, axis=0) - np.mean(part, axis=0)
    n = float(np.linalg.norm(d))
    return d / n if n > 1e-6 else None


def _alignments(
    skill: TaskSkill, nov: _NovelCloud, cfg: SubstitutionConfig
) -> dict[str, tuple[Array, float, Array, Array]]:
    """The global alignment of the whole clouds and, when both tools have enough functional
    points, the local one of the functional parts (the tuples as :func:`align` returns them)."""
    src = skill.source_points_tool
    F_src = skill.functional_cloud_tool
    F_nov = nov.functional_points
    results: dict[str, tuple[Array, float, Array, Array]] = {GLOBAL: align(src, nov.points, GLOBAL, cfg)}
    if len(F_src) >= cfg.min_functional_points and len(F_nov) >= cfg.min_functional_points and nov.is_functional.any():
        d_s, d_n = _rest_dir(src, F_src), _rest_dir(nov.points, F_nov)
        results[LOCAL] = align(F_src, F_nov, LOCAL, cfg, None if d_s is None or d_n is None else (d_s, d_n))
    return results


def _aspect_log_ratio(src: Array, P: Array) -> float:
    """|log| of the ratio of the two clouds' middle-to-longest box edge ratios."""
    ext_s = pca_frame(src)[2]
    ext_n = pca_frame(P)[2]
    return float(abs(np.log((ext_s[1] / ext_s[0]) / max(ext_n[1] / ext_n[0], 1e-9))))


def _unreliable_reason(
    mode: str, score: float, threshold: float, aspect: float, n_patches: int, n_src_patches: int,
    cfg: SubstitutionConfig,
) -> str:
    """Why a substitution is unreliable (module docstring, step 6); "" when it is reliable."""
    if score < threshold:
        return f"{mode} fitness {score:.3f} < {threshold:.3f}"
    if mode == GLOBAL and aspect > cfg.max_aspect_log_ratio:
        return f"bounding-box aspect ratios differ by {np.exp(aspect):.1f}x > {np.exp(cfg.max_aspect_log_ratio):.1f}x"
    if n_patches > n_src_patches + cfg.max_extra_contact_patches:
        return (
            f"the transferred contact area falls apart into {n_patches} separate patches "
            f"(the source's has {n_src_patches})"
        )
    return ""


def _rotation_part(L: Array) -> Array:
    """The rotation (3, 3) of the polar decomposition of ``L`` (3, 3)."""
    U, _, Vt = np.linalg.svd(L)
    R = U @ Vt
    if np.linalg.det(R) < 0:  # cannot happen for the proper candidates; kept as a guard
        U[:, -1] *= -1
        R = U @ Vt
    return R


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
    nov = _novel_cloud(tool, cfg, points_tool, part_index, part_roles, tool_name, functional_points_tool)
    P = nov.points
    results = _alignments(skill, nov, cfg)
    scores = {k: float(v[1]) for k, v in results.items()}
    # Mode choice (see the module docstring, step 4): the local alignment when its functional
    # parts match (score >= local_min_fitness), else the global one.
    mode = LOCAL if scores.get(LOCAL, -1.0) >= cfg.local_min_fitness else GLOBAL
    threshold = cfg.local_min_fitness if mode == LOCAL else cfg.min_fitness
    M, score, N_s, to_src_norm = results[mode]
    candidates = nov.is_functional if mode == LOCAL else np.ones(len(P), dtype=bool)
    contact = _transfer_contact(to_src_norm, N_s, P, candidates, skill, cfg)
    aspect = _aspect_log_ratio(skill.source_points_tool, P)
    n_src_patches = _contact_patches(skill.contact_area.points_tool, skill.source_points_tool, cfg)
    n_patches = _contact_patches(P[contact], P, cfg)
    reason = _unreliable_reason(mode, score, threshold, aspect, n_patches, n_src_patches, cfg)
    return Substitution(
        tool_name=nov.name,
        alignment=mode,
        fitness=float(score),
        scores=scores,
        reliable=not reason,
        L_source_novel=M[:3, :3],
        b_source_novel=M[:3, 3],
        R_source_novel=_rotation_part(M[:3, :3]),
        novel_points_tool=P,
        novel_part_index=nov.part_index,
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

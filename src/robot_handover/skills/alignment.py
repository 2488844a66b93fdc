"""Aligning a novel tool's cloud with a skill's source cloud (steps 1-3 of
:mod:`robot_handover.skills.substitution`) (layer 4).

Each cloud is normalised (centred on the mean, rotated onto its principal axes, the
bounding box centred; *local* mode scales proportionally so the longest box edge is 1,
*global* mode scales the novel cloud per axis so its box equals the source's). The 24
proper box-axis rotations (plus, with ``use_ransac``, one RANSAC-on-FPFH registration)
are each refined by point-to-point ICP (Open3D) and scored by the symmetric fitness.
"""

from __future__ import annotations

import itertools
from typing import TYPE_CHECKING, Callable

import numpy as np
import open3d as o3d
from numpy.typing import NDArray
from scipy.spatial import cKDTree

if TYPE_CHECKING:
    from robot_handover.skills.substitution import SubstitutionConfig

Array = NDArray[np.float64]

GLOBAL = "global"
LOCAL = "local"

# RANSAC on small normalised clouds warns about few mutual-filter correspondences on stdout
# (it then falls back to all correspondences, which is what we want): keep stdout for results.
o3d.utility.set_verbosity_level(o3d.utility.VerbosityLevel.Error)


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


def pca_frame(P: Array) -> tuple[Array, Array, Array]:
    """(R (3, 3) principal axes as columns, right-handed, longest first; centre (3,) of the
    box in world; box extents (3,)) of the cloud ``P`` (N, 3)."""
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
    R, c, _ = pca_frame(P)
    A = np.eye(4)
    A[:3, :3] = np.diag(scale) @ R.T
    A[:3, 3] = -A[:3, :3] @ c
    return A


def apply_affine(A: Array, P: Array) -> Array:
    """The points ``P`` (N, 3) mapped by the 4x4 affine ``A``."""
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


def _ransac_map(nov_norm: Array, tgt: o3d.geometry.PointCloud, est, cfg: SubstitutionConfig) -> Array:
    """RANSAC-on-FPFH map (4, 4) of the normalised novel cloud ``nov_norm`` (M, 3) onto the
    down-sampled normalised source ``tgt`` (TRI-STAR's global registration; seeded)."""
    v = cfg.voxel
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
    return np.asarray(res.transformation)


def _icp_results(
    inputs: list[Array], tgt: o3d.geometry.PointCloud, tgt_np: Array, t_tree: cKDTree, est,
    ransac_T: Array | None, cfg: SubstitutionConfig,
) -> list[tuple[float, int, Array]]:
    """(score, candidate index, 4x4 refinement) of each candidate cloud in ``inputs``, refined
    by ICP onto ``tgt`` (its points ``tgt_np`` (K, 3), their tree ``t_tree``); the last one,
    when ``ransac_T`` is given, on top of that map."""
    v = cfg.voxel
    d = cfg.max_corr_factor * v
    crit = o3d.pipelines.registration.ICPConvergenceCriteria(max_iteration=cfg.icp_iterations)
    results = []
    for k, P in enumerate(inputs):
        src = _pcd(P).voxel_down_sample(v)
        r = o3d.pipelines.registration.registration_icp(src, tgt, d, np.eye(4), est, crit)
        T = np.asarray(r.transformation)
        score = _fitness(apply_affine(T, np.asarray(src.points)), tgt_np, d, tB=t_tree)
        T_full = T @ (ransac_T if (ransac_T is not None and k == len(inputs) - 1) else np.eye(4))
        results.append((score, k, T_full))
    return results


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
    tgt = _pcd(src_norm).voxel_down_sample(cfg.voxel)
    tgt_np = np.asarray(tgt.points)
    t_tree = cKDTree(tgt_np)
    est = o3d.pipelines.registration.TransformationEstimationPointToPoint()
    inputs = list(nov_per_candidate)
    ransac_T = None
    if cfg.use_ransac:
        ransac_T = _ransac_map(nov_norm, tgt, est, cfg)
        inputs.append(apply_affine(ransac_T, nov_norm))
    results = _icp_results(inputs, tgt, tgt_np, t_tree, est, ransac_T, cfg)
    best = (-1.0, 0, np.eye(4))
    for res in results:
        if res[0] > best[0]:
            best = res
    if tie_break is not None:
        ties = [r for r in results if r[0] >= best[0] - tie_tolerance]
        best = max(ties, key=lambda r: (tie_break(r[1], r[2]), r[0]))
    return (best[1], best[2]), best[0]


def _box_premaps(ext_s: Array, s_s: float, ext_n: Array, mode: str) -> list[Array]:
    """The 24 candidate pre-maps (4, 4) of the normalised novel cloud: each box-axis rotation,
    in *global* mode followed by the per-axis scaling of the novel box (extents ``ext_n``)
    onto the source's (extents ``ext_s`` scaled by ``s_s``)."""
    pre = []
    for G in _ROTATIONS:
        A = np.eye(4)
        A[:3, :3] = G
        if mode == GLOBAL:
            e = np.abs(G) @ (ext_n / ext_n.max())  # novel box extents after G
            A[:3, :3] = np.diag((ext_s * s_s) / np.maximum(e, 1e-9)) @ G
        pre.append(A)
    return pre


def _rest_direction_tie_break(
    pre: list[Array], N_s: Array, N_n: Array, rest_dirs: tuple[Array, Array]
) -> Callable[[int, Array], float]:
    """``(candidate k, refinement T (4, 4)) -> cosine`` between the source's rest direction and
    the novel one mapped by the candidate's whole map novel tool frame -> source tool frame."""
    d_src, d_nov = rest_dirs

    def tie_break(k: int, T: Array) -> float:
        A = pre[k] if k < len(pre) else np.eye(4)
        L = (np.linalg.inv(N_s) @ T @ A @ N_n)[:3, :3]
        m = L @ d_nov
        return float(np.dot(m, d_src) / max(np.linalg.norm(m), 1e-12))

    return tie_break


def align(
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
    _, _, ext_s = pca_frame(src)
    _, _, ext_n = pca_frame(nov)
    s_s = 1.0 / ext_s.max()
    N_s = _normaliser(src, np.full(3, s_s))
    src_n = apply_affine(N_s, src)
    N_n = _normaliser(nov, np.full(3, 1.0 / ext_n.max()))
    nov_n = apply_affine(N_n, nov)
    pre = _box_premaps(ext_s, s_s, ext_n, mode)
    tie_break = None if rest_dirs is None else _rest_direction_tie_break(pre, N_s, N_n, rest_dirs)
    (k, T), score = _register(src_n, nov_n, [apply_affine(A, nov_n) for A in pre], cfg, tie_break,
                              cfg.local_tie_tolerance)
    pre_k = pre[k] if k < len(pre) else np.eye(4)
    to_src_norm = T @ pre_k @ N_n
    M = np.linalg.inv(N_s) @ to_src_norm
    return M, score, N_s, to_src_norm


__all__ = ["GLOBAL", "LOCAL", "align", "apply_affine", "pca_frame"]

"""Orthogonal profile descriptors (OPD) and the functionality correlation of eq 1 (paper 004 §II-B, §III-F).

The paper is terse about the descriptor; this is the construction used here.

1. **Canonical frame.** A shape (the hand's silhouette or a candidate object's cloud) is
   expressed in the top view with ``u`` along its axis and ``v`` across it in the table
   plane, ``u = 0`` at the proximal end (the wrist for the hand, the handle for a tool).
   The axis is the forearm direction for the hand and the RANSAC stick line for a tool
   (see :mod:`robot_handover.planning.tool_use.augmentation`).
2. **Skeleton.** The top-view occupancy of the shape is rasterised (``cell_m``), closed
   and hole-filled, and thinned with scikit-image's ``skeletonize``; the skeleton pixels
   are the shape's task-relevant feature (§III-E: the hand's silhouette "fitted with a
   skeleton"; the object's cloud is reduced the same way so that both sides of eq 1 are
   the same kind of feature).
3. **Profiles.** The paper's YZ descriptor is the profile across the axis; its principal
   peak is where the shaft lies. Both shapes are shifted across so that this peak is at
   ``v = 0`` ("the peak of the YZ descriptor of a potential tool was first aligned with
   the peak of the YZ descriptor of the hand skeleton"). Then the skeleton is "sampled
   into equal number of bins along the X and Z directions": here ``H_X`` counts skeleton
   pixels in ``n_bins`` bins along the axis over the shape's own length (so the size of a
   tool does not enter its functionality; size is the augmentation's business, §III-G),
   and ``H_Z`` counts them in ``n_bins`` bins across the axis over a fixed metric window
   ``[-cross_half_range_m, +cross_half_range_m]`` (hand and tool heads are of the same
   scale). We read the paper's X as the along-axis and its Z as the across-axis direction
   of the top view.
4. **Score.** ``d = (d_X + d_Z) / 2`` with each ``d_k`` the normalised correlation of
   eq 1. The paper sums the two correlations; we average them so that ``d`` stays in
   ``[-1, 1]`` and the paper's threshold ``d > 1 - epsilon`` keeps its meaning. A planar
   tool turned over is the same tool, so ``d_Z`` is the better of the shape and its
   mirror image across the axis.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy import ndimage
from skimage.morphology import skeletonize

Array = NDArray[np.float64]


@dataclass(frozen=True)
class OPDConfig:
    """Descriptor settings (the paper gives no values; these are ours).

    Attributes:
        cell_m: raster cell of the top-view occupancy [m]; a few times the cloud noise.
        bin_m: X and Z bin size of the descriptor [m] (1 cm).
        windows_m: lengths of the distal windows along the axis [m] over which the X-by-Z
            bins are correlated; ``d`` is the mean over the windows. The shortest sees only
            the distal extremity (where the paper's skeleton extraction starts, §III-E:
            finger tips, a rake's hook, a pusher's prongs), the longest the whole hand
            (2F-85, 0.17 m, and its wrist's start). A window never exceeds the shorter of
            the two shapes, so a short object is compared on its whole length.
        n_bins_z: bins across the axis over the shape's own half width either side (see
            :func:`window_grid`); odd, so that the aligned axis is a bin's centre.
        min_half_width_m: least half width the across-axis offsets are divided by [m]: a
            straight stick's skeleton wanders by the cloud noise, which must stay small.
        blur_m: Gaussian blur of the skeleton density along the axis [m]: tolerance to the
            hand's and the tool's different part sizes and to cloud noise.
        blur_bins_z: Gaussian blur across the axis [bins].
        occupancy: bins count once whatever the number of skeleton pixels in them.
        peak_bin_m: bin width of the across-axis histogram whose peak locates the axis [m].
        cloud_close_iters: closing iterations on a candidate's cloud image: one cell
            bridges the gaps between sampled points; more would close a fork's slots.
        prune_ratio: corner-spur pruning of the skeleton (see :func:`skeleton_points`).
        epsilon: match when ``d > 1 - epsilon`` (paper's preset threshold; ours chosen from
            the score distributions reported by ``handover study tool-use``).
    """

    cell_m: float = 0.005
    bin_m: float = 0.01
    windows_m: tuple[float, ...] = (0.06, 0.12, 0.24)
    n_bins_z: int = 25
    min_half_width_m: float = 0.06
    blur_m: float = 0.015
    blur_bins_z: float = 1.0
    occupancy: bool = True
    peak_bin_m: float = 0.01
    cloud_close_iters: int = 1
    prune_ratio: float = 2.0
    epsilon: float = 0.4


@dataclass(frozen=True)
class OPD:
    """Orthogonal profile descriptor of one shape.

    Attributes:
        h_x: (n_x,) profile along the axis over the longest window (marginal of ``grid``).
        h_z: (n_bins_z,) profile across the axis, principal peak at the centre.
        length_m: extent of the skeleton along the axis [m].
        grid: (n_x, n_bins_z) blurred skeleton density over the X and Z bins of the
            longest window, summing to 1.
        skeleton_du_dv: (K, 2) the skeleton aligned: along-axis distance from the distal
            extremity (<= 0) and across-axis offset from the principal peak [m].
    """

    h_x: Array
    h_z: Array
    length_m: float
    grid: Array
    skeleton_du_dv: Array


def rasterise(uv: Array, cell_m: float, pad_cells: int = 3) -> tuple[NDArray[np.bool_], Array]:
    """Occupancy image of 2D points ``uv`` (N, 2) [m]; returns (mask (H, W), origin (2,) [m]).

    Pixel (i, j) covers ``origin + (i, j) * cell_m``; index 0 runs along u.
    """
    uv = np.asarray(uv, dtype=float)
    if uv.ndim != 2 or uv.shape[1] != 2 or len(uv) == 0:
        raise ValueError(f"expected (N>0, 2) points, got shape {uv.shape}")
    origin = uv.min(axis=0) - pad_cells * cell_m
    idx = np.floor((uv - origin) / cell_m).astype(int)
    shape = idx.max(axis=0) + pad_cells + 1
    mask = np.zeros(tuple(shape), dtype=bool)
    mask[idx[:, 0], idx[:, 1]] = True
    return mask, origin


def skeleton_points(
    mask: NDArray[np.bool_], origin: Array, cell_m: float, close_iters: int = 3, prune_ratio: float = 2.0
) -> Array:
    """Skeleton pixel centres (K, 2) [m] of an occupancy image after closing, hole filling
    and pruning of corner spurs.

    The medial axis of a thick part has a branch toward each of its corners (a wide
    paddle's end becomes a "Y", the closed 2F-85's block likewise); those branches are no
    part of the shape's function. A terminal branch is pruned when its length is below
    ``prune_ratio`` times the part's half thickness at its junction (the distance
    transform there): a corner spur is about as long as that half thickness (about 1.4
    times, at 45 degrees), a real limb (a rake's hook, a pusher's prong) many times.
    """
    # Spatial smoothing (§III-E: "spatially smoothed hand and wrist volume"): close small
    # gaps between meshes or cloud points, on a padded image so the border cannot clip it.
    pad = close_iters + 1
    m = np.pad(mask, pad)
    if close_iters:
        m = ndimage.binary_closing(m, structure=ndimage.generate_binary_structure(2, 1), iterations=close_iters)
    m = ndimage.binary_fill_holes(m)[pad:-pad, pad:-pad] | mask
    sk = skeletonize(m)
    if prune_ratio > 0:
        sk = _prune_spurs(sk, ndimage.distance_transform_edt(m), prune_ratio)
    ij = np.argwhere(sk)
    if len(ij) == 0:
        ij = np.argwhere(m)
    return origin + (ij + 0.5) * cell_m


_NEIGHBOURS = [(di, dj) for di in (-1, 0, 1) for dj in (-1, 0, 1) if di or dj]


def _prune_spurs(sk: NDArray[np.bool_], dist_px: Array, ratio: float) -> NDArray[np.bool_]:
    """Remove terminal branches shorter than ``ratio`` times the distance transform
    ``dist_px`` at their junction (both in pixels); one pass over all end points."""
    sk = sk.copy()
    H, W = sk.shape

    def nbrs(i: int, j: int) -> list[tuple[int, int]]:
        return [(i + a, j + b) for a, b in _NEIGHBOURS if 0 <= i + a < H and 0 <= j + b < W and sk[i + a, j + b]]

    ends = [(int(i), int(j)) for i, j in np.argwhere(sk) if len(nbrs(int(i), int(j))) == 1]
    remove: list[list[tuple[int, int]]] = []
    for e in ends:
        branch, prev, cur = [e], None, e
        while True:
            nx = [q for q in nbrs(*cur) if q != prev and q not in branch]
            if len(nx) != 1:
                junction = cur if len(nx) >= 2 else None
                break
            prev, cur = cur, nx[0]
            if len(nbrs(*cur)) >= 3:
                junction = cur
                break
            branch.append(cur)
        if junction is None:  # an isolated segment: the whole skeleton, keep it
            continue
        length = float(len(branch))
        if length < ratio * float(dist_px[junction]):
            remove.append(branch)
    for br in remove:
        for q in br:
            sk[q] = False
    return sk


def compute_opd(skel_uv: Array, config: OPDConfig = OPDConfig(), extent_u: tuple[float, float] | None = None) -> OPD:
    """The descriptor of a skeleton (K, 2) [m] given in its canonical (u along, v across) frame.

    ``extent_u`` (u_min, u_max) [m] is the shape's own extent along the axis (its
    silhouette's); it sets ``length_m``, which bounds the windows (a plate whose pruned
    skeleton is a short stub is still compared over the plate's length, where the stub
    leaves most bins empty). The alignment along the axis is on the skeleton's distal end:
    the medial line of a thick part (the 2F-85's block) lies as deep inside it as a thin
    part's (a rake's hook) lies inside that, so both distal bars meet. Defaults to the
    skeleton's extent.
    """
    skel_uv = np.asarray(skel_uv, dtype=float)
    if skel_uv.ndim != 2 or skel_uv.shape[1] != 2 or len(skel_uv) < 3:
        raise ValueError(f"expected a skeleton of (K>=3, 2) points, got shape {skel_uv.shape}")
    u, v = skel_uv[:, 0], skel_uv[:, 1]
    # Principal peak of the across-axis (YZ) profile = where the shaft lies (§III-F), taken
    # over the longest window: a long stick's slight tilt must not shift it at the head.
    distal = u >= u.max() - max(config.windows_m)
    v = v[distal] if int(distal.sum()) >= 3 else v
    edges = np.arange(v.min() - config.peak_bin_m, v.max() + 2 * config.peak_bin_m, config.peak_bin_m)
    counts, edges = np.histogram(v, bins=edges)
    k = int(np.argmax(counts))
    v_peak = float(np.mean(v[(v >= edges[k]) & (v < edges[k + 1])]))
    u_lo, u_hi = (float(u.min()), float(u.max())) if extent_u is None else (float(extent_u[0]), float(extent_u[1]))
    if not u_hi > u_lo:
        raise ValueError(f"extent_u must be (u_min, u_max) with u_max > u_min, got {extent_u}")
    length = u_hi - u_lo
    aligned = np.column_stack([u - u.max(), skel_uv[:, 1] - v_peak])
    grid = window_grid(aligned, max(config.windows_m), config)
    return OPD(grid.sum(axis=1), grid.sum(axis=0), length, grid, aligned)


def window_grid(du_dv: Array, window_m: float, config: OPDConfig = OPDConfig()) -> Array:
    """Blurred skeleton density (n_x, n_z) over the distal ``window_m`` [m], summing to 1.

    Along the axis the bins are metric (``bin_m``). Across it, the paper samples each shape
    "into equal number of bins": the offsets are divided by the shape's own half width
    inside the window (at least ``min_half_width_m``, so a plain stick stays a line), so
    that a pusher's prongs and the open 2F-85's fingers, or a rake's hook and the hand
    pointing across, fall in the same bins whatever their absolute spread.
    """
    n_x = max(int(round(window_m / config.bin_m)), 1)
    inside = du_dv[:, 0] >= -window_m
    pts = du_dv[inside]
    if len(pts) == 0:
        return np.zeros((n_x, config.n_bins_z))
    half = max(float(np.max(np.abs(pts[:, 1]))), config.min_half_width_m)
    r = 1.0 / (1.0 - 4.0 / config.n_bins_z)  # two bins of room beyond the outermost offset
    grid, _, _ = np.histogram2d(
        pts[:, 0], pts[:, 1] / half, bins=(n_x, config.n_bins_z), range=((-window_m, 1e-9), (-r, r))
    )
    # Occupancy, not pixel counts: each bin a part passes through counts once, so a bar
    # across (spread over many normalised bins) weighs as much as its extent, not as
    # little as its pixel density per bin.
    grid = ndimage.gaussian_filter((grid > 0).astype(float) if config.occupancy else grid, sigma=(config.blur_m / config.bin_m, config.blur_bins_z), mode="constant")
    total = float(grid.sum())
    return grid / total if total > 0 else grid


def correlation(h_r: Array, h_t: Array) -> float:
    """Normalised correlation of eq 1 between two descriptors of equal length; 0 when either is flat."""
    a = np.asarray(h_r, dtype=float) - np.mean(h_r)
    b = np.asarray(h_t, dtype=float) - np.mean(h_t)
    if a.shape != b.shape:
        raise ValueError(f"descriptors differ in length: {a.shape} vs {b.shape}")
    den = float(np.sqrt(np.sum(a * a) * np.sum(b * b)))
    return float(np.sum(a * b) / den) if den > 1e-15 else 0.0


@dataclass(frozen=True)
class MatchScore:
    """Functionality score of a candidate against a hand feature.

    Attributes:
        d: eq 1 over the 2D X-by-Z bins, better of the shape and its mirror image, in [-1, 1].
        d_x: eq 1 on the along-axis profiles; d_z: eq 1 on the across-axis profiles.
        match: ``d > 1 - epsilon``.
    """

    d: float
    d_x: float
    d_z: float
    match: bool


def match_score(hand: OPD, tool: OPD, config: OPDConfig = OPDConfig()) -> MatchScore:
    """Compare a tool's descriptor with the hand's: eq 1 over the X-by-Z bins of each distal
    window, averaged over the windows (see :class:`OPDConfig`).

    ``d`` correlates the two blurred skeleton densities over all X and Z bins jointly;
    ``d_x``, ``d_z`` are eq 1 on the marginal profiles of the longest common window,
    reported for comparison with the paper's sum of 1D correlations (which does not
    separate a T from an L: both have a bar across the distal end, on one side or on both).
    """
    common = min(hand.length_m, tool.length_m)
    windows = sorted({round(min(w, common), 4) for w in config.windows_m})
    windows = [w for w in windows if w >= config.bin_m] or [max(common, config.bin_m)]
    flip = tool.skeleton_du_dv * np.array([1.0, -1.0])
    ds = []
    for t in (tool.skeleton_du_dv, flip):
        ds.append(float(np.mean([
            correlation(window_grid(hand.skeleton_du_dv, w, config).ravel(), window_grid(t, w, config).ravel())
            for w in windows
        ])))
    mirrored = ds[1] > ds[0]
    d = max(ds)
    gh = window_grid(hand.skeleton_du_dv, windows[-1], config)
    gt = window_grid(flip if mirrored else tool.skeleton_du_dv, windows[-1], config)
    d_x = correlation(gh.sum(axis=1), gt.sum(axis=1))
    d_z = correlation(gh.sum(axis=0), gt.sum(axis=0))
    return MatchScore(d, d_x, d_z, bool(d > 1.0 - config.epsilon))

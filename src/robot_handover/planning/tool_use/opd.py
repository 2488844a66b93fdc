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
3. **Axis alignment.** The paper's YZ descriptor is the profile across the axis; its
   principal peak is where the shaft lies. Both shapes are shifted across so that this
   peak is at ``v = 0`` ("the peak of the YZ descriptor of a potential tool was first
   aligned with the peak of the YZ descriptor of the hand skeleton").
4. **X and Z bins (deviation: a weighted, span-normalised 2D grid).** The paper then
   samples the shape "into equal number of bins along the X and Z directions" and sums
   the two 1D correlations. Two 1D profiles cannot tell a T from an L (both have a bar
   across the distal end), and over a window as long as the hand a plain skeleton count
   is dominated by the straight stick every tool shares (the first construction scored
   matching pairs 0.60-1.0 and non-matching ones up to 0.89 with no threshold between).
   Here, read as the top view's along-axis (X) and across-axis (Z) directions:

   * along: ``n_bins_x`` bins over a metric window of ``window_m`` ending at the distal
     extremity (a shape shorter than the window is stretched over it);
   * across: ``n_bins_z`` bins over ``±cross_half_range_m`` after the shape's own half
     span (98th percentile of ``|v|`` in the window, at least ``min_half_span_m``) is
     rescaled to ``span_ref_m``: every head fills the same Z bins whatever its width
     (the open hand's fingers 9 cm apart and a U-pusher's prongs 12 cm apart meet);
   * weights: the head begins at the first skeleton point farther than ``head_band_m``
     from the axis; proximal of it (the stick, the wrist) skeleton pixels count
     ``stick_weight``, the head's 1, so the distinguishing distal features (the L hook,
     the T bar, the U prongs, a fork's middle prong) decide; a shape without a head
     (a stick, the closed hand pointing forward) is weighted uniformly;
   * a Gaussian blur, wider along (``blur_along_m``: the hand's fork leaves the axis a few
     cm before a U-pusher's cross bar) than across (``blur_across_m``).

5. **Score.** ``d`` is eq 1 over all X-by-Z bins of the two grids jointly. A planar tool
   turned over is the same tool, so ``d`` is the better of the shape and its mirror image
   across the axis. ``d_x``, ``d_z`` (eq 1 on the grid's marginals, the paper's two
   profiles) are reported alongside. A match when ``d > 1 - epsilon``.
6. **Skeleton topology (deviation: eq 1 times a topology agreement).** A blurred density
   correlation leaves three physically different shapes within a few hundredths of the
   hand (over the study's 24 tool sets, every candidate against every hand feature, the
   grid alone gave matching pairs >= 0.806 and non-matching ones up to 0.878): a fork's
   middle prong fills the cage of the open hand's "U" (the object, 6 cm across, cannot
   enter its 4 cm gaps and rides on the middle prong's tip, so the U skill does not cage
   it); a T-pusher's bar and a paddle's widened end lie on both sides of, or close to,
   the axis where the inverted "L" has one hook on one side and nothing on the other.
   Three numbers of the head, each per half span (so independent of size), describe that:

   * ``hook``: the one-sided skeleton length ``|m_+ - m_-| / s`` (``m_±`` the skeleton
     length farther than ``head_band_m`` on either side of the axis in the window, ``s``
     the half span): the L's hook (about 1), nearly 0 for symmetric heads;
   * ``other_side``: ``min(m_+, m_-) / s``, what lies on the side a hook leaves free;
   * ``cage``: the axis left free ahead of the head, ``(u_max - max u on the axis) / s``:
     about 1.2 for the open hand and a U-pusher, 0 where a prong or the stick reaches the
     distal end (the fork, a T, an L, a stick).

   The tool must offer what the hand's feature has and not fill what it leaves free:
   ``penalty = max(0, hook_h - hook_t - tol_hook) + max(0, other_t - other_h - tol_other)
   + max(0, cage_h - cage_t - tol_cage)`` and ``d = d_grid * max(0, 1 - gain * penalty)``.
   A tool with more than the hand (a cage where the closed fist has none) is left to the
   grid, which already scores such pairs low; a straight hand (0, 0, 0) penalises nothing.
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
    """Descriptor settings (the paper gives no values; these are ours, chosen from the
    score distributions of all candidate shapes against all four hand features that
    ``handover study tool-use`` reports).

    Attributes:
        cell_m: raster cell of the top-view occupancy [m]; a few times the cloud noise.
        window_m: length of the distal window along the axis [m]: the hand (2F-85,
            0.17 m) with its wrist's start; a tool's head and the end of its stick. A
            shape shorter than the window is stretched over it (its along-axis bins then
            span its own length: "an equal number of bins", §III-F).
        n_bins_x: bins along the axis over the window (1 cm each by default).
        span_ref_m: a shape's across-axis half span (robust extent of its skeleton on
            either side of the axis, within the window) is rescaled to this [m], so that
            the across-axis bins cover each shape's own extent (§III-F: "sampled into
            equal number of bins along the X and Z directions"): a U-pusher's prongs and
            the open hand's fingers fall in the same bins though they are 12 and 9 cm apart.
        min_half_span_m: the rescaling never magnifies a half span below this [m], so a
            straight shape's noise across its axis is not blown up to a head.
        cross_half_range_m: half width of the across-axis window at the reference scale [m].
        n_bins_z: bins across the axis over ``[-cross_half_range_m, cross_half_range_m]``.
        head_band_m: the head begins at the first skeleton point farther than this from
            the axis [m] (proximal of it the skeleton is the stick, or the wrist).
        stick_weight: weight of the skeleton proximal of the head (the stick, the wrist)
            against the head's 1: the shared straight stick must not dominate the
            descriptor. A shape without a head is weighted uniformly, so the weight does
            not change a straight shape's descriptor.
        blur_along_m: Gaussian blur of the skeleton density along the axis [m]: the hand's
            fork starts a few cm before a U-pusher's cross bar.
        blur_across_m: blur across the axis, at the reference scale [m]: small enough that
            a fork's middle prong stays apart from its outer prongs.
        peak_bin_m: bin width of the across-axis histogram whose peak locates the axis [m].
        tol_hook: how much less one-sided hook (per half span) than the hand's a tool may
            have unpenalised: the hand's inverted L measures 1.42 (its closed fingers add a
            spur on the hook's side), the rakes 0.90-1.03 [-].
        tol_other: how much more skeleton (per half span) on the side the hand leaves free
            a tool may have unpenalised: U-pushers have up to 0.2-0.4 more than the open
            hand's fingers [-].
        tol_cage: how much shallower (per half span) than the hand's a tool's free axis may
            be: U-pushers 0.97-1.36 against the open hand's 1.21 [-].
        topology_gain: fraction of ``d`` lost per unit of penalty beyond the tolerances [-].
        epsilon: match when ``d > 1 - epsilon`` (paper's preset threshold; 0.22 puts the
            threshold 0.78 midway between the study's matching minimum 0.806 and the
            non-matching maximum 0.762, all candidates against all four hand features).
    """

    cell_m: float = 0.005
    window_m: float = 0.24
    n_bins_x: int = 24
    span_ref_m: float = 0.08
    min_half_span_m: float = 0.07
    cross_half_range_m: float = 0.10
    n_bins_z: int = 20
    head_band_m: float = 0.02
    stick_weight: float = 0.5
    blur_along_m: float = 0.04
    blur_across_m: float = 0.02
    peak_bin_m: float = 0.01
    tol_hook: float = 0.45
    tol_other: float = 0.4
    tol_cage: float = 0.3
    topology_gain: float = 0.5
    epsilon: float = 0.22


@dataclass(frozen=True)
class OPD:
    """Orthogonal profile descriptor of one shape.

    Attributes:
        h_x: (n_bins_x,) profile along the axis (marginal of ``grid``).
        h_z: (n_bins_z,) profile across the axis, principal peak at the centre.
        length_m: extent of the skeleton along the axis [m].
        grid: (n_bins_x, n_bins_z) blurred skeleton density over the X and Z bins of the
            distal window, summing to 1.
        hook: one-sided head skeleton length per half span (module docstring, item 6) [-].
        other_side: head skeleton length on the lesser side per half span [-].
        cage: axis free ahead of the head per half span [-].
    """

    h_x: Array
    h_z: Array
    length_m: float
    grid: Array
    hook: float = 0.0
    other_side: float = 0.0
    cage: float = 0.0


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


def skeleton_points(mask: NDArray[np.bool_], origin: Array, cell_m: float, close_iters: int = 3) -> Array:
    """Skeleton pixel centres (K, 2) [m] of an occupancy image after closing and hole filling."""
    # Spatial smoothing (§III-E: "spatially smoothed hand and wrist volume"): close small
    # gaps between meshes or cloud points, on a padded image so the border cannot clip it.
    pad = close_iters + 1
    m = np.pad(mask, pad)
    if close_iters:
        m = ndimage.binary_closing(m, structure=ndimage.generate_binary_structure(2, 1), iterations=close_iters)
    m = ndimage.binary_fill_holes(m)[pad:-pad, pad:-pad] | mask
    sk = skeletonize(m)
    ij = np.argwhere(sk)
    if len(ij) < 3:  # a blob thins to a point or two: its pixels stand for it
        ij = np.argwhere(m)
    return origin + (ij + 0.5) * cell_m


def compute_opd(skel_uv: Array, config: OPDConfig = OPDConfig()) -> OPD:
    """The descriptor of a skeleton (K, 2) [m] given in its canonical (u along, v across)
    frame (see the module docstring for the construction)."""
    skel_uv = np.asarray(skel_uv, dtype=float)
    if skel_uv.ndim != 2 or skel_uv.shape[1] != 2 or len(skel_uv) < 3:
        raise ValueError(f"expected a skeleton of (K>=3, 2) points, got shape {skel_uv.shape}")
    u, v = skel_uv[:, 0], skel_uv[:, 1]
    # Principal peak of the across-axis profile = where the shaft lies.
    edges = np.arange(v.min() - config.peak_bin_m, v.max() + 2 * config.peak_bin_m, config.peak_bin_m)
    counts, edges = np.histogram(v, bins=edges)
    k = int(np.argmax(counts))
    v = v - float(np.mean(v[(v >= edges[k]) & (v < edges[k + 1])]))
    length = float(u.max() - u.min())
    W = config.window_m
    # The task-relevant end: a metric window ending at the distal extremity; a shorter
    # shape is stretched over it.
    du = (u - u.min()) * (W / length) if 0.0 < length < W else u - u.max() + W
    inw = (du >= 0.0) & (du <= W)
    # Across: the shape's own half span is rescaled to the reference.
    half_span = max(float(np.quantile(np.abs(v[inw]), 0.98)), config.min_half_span_m)
    vn = v * (config.span_ref_m / half_span)
    # The head begins where the skeleton first leaves the axis; proximal of it, the stick.
    off = inw & (np.abs(v) > config.head_band_m)
    u_head = float(u[off].min()) if off.any() else np.inf
    w = np.where(u < u_head, config.stick_weight, 1.0)
    r = config.cross_half_range_m
    grid, _, _ = np.histogram2d(
        du, vn, bins=(config.n_bins_x, config.n_bins_z), range=((0.0, W), (-r, r)), weights=w
    )
    sigma_cells = (config.blur_along_m * config.n_bins_x / W, config.blur_across_m * config.n_bins_z / (2 * r))
    grid = ndimage.gaussian_filter(grid, sigma=sigma_cells, mode="constant")
    total = float(grid.sum())
    grid = grid / total if total > 0 else grid
    # Topology of the head (item 6): skeleton length either side of the axis, per half span.
    side_m = np.array([np.count_nonzero(off & (v > 0)), np.count_nonzero(off & (v < 0))]) * config.cell_m
    on_axis = np.abs(v) <= config.head_band_m
    cage = float(u.max() - u[on_axis].max()) if on_axis.any() else 0.0
    return OPD(
        grid.sum(axis=1),
        grid.sum(axis=0),
        length,
        grid,
        hook=float(abs(side_m[0] - side_m[1]) / half_span),
        other_side=float(side_m.min() / half_span),
        cage=cage / half_span,
    )


def topology_penalty(hand: OPD, tool: OPD, config: OPDConfig = OPDConfig()) -> float:
    """How far the tool's head lacks the hand's hook or cage, or fills the side the hand
    leaves free, beyond the tolerances (module docstring, item 6) [-], >= 0."""
    return (
        max(0.0, hand.hook - tool.hook - config.tol_hook)
        + max(0.0, tool.other_side - hand.other_side - config.tol_other)
        + max(0.0, hand.cage - tool.cage - config.tol_cage)
    )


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
        d_grid: eq 1 over the grid alone, before the topology agreement.
        penalty: the topology penalty (``d = d_grid * max(0, 1 - gain * penalty)``).
    """

    d: float
    d_x: float
    d_z: float
    match: bool
    d_grid: float = float("nan")
    penalty: float = 0.0


def match_score(hand: OPD, tool: OPD, config: OPDConfig = OPDConfig()) -> MatchScore:
    """Compare a tool's descriptor with the hand's: eq 1 over the X-by-Z bins of the window.

    ``d`` correlates the two blurred skeleton densities over all X and Z bins jointly;
    ``d_x``, ``d_z`` are eq 1 on the marginal profiles, reported for comparison with the
    paper's sum of 1D correlations (which does not separate a T from an L: both have a
    bar across the distal end, on one side or on both).
    """
    d_plain = correlation(hand.grid.ravel(), tool.grid.ravel())
    d_mirror = correlation(hand.grid.ravel(), tool.grid[:, ::-1].ravel())
    mirrored = d_mirror > d_plain
    d_grid = max(d_plain, d_mirror)
    # The topology numbers do not change under the mirror image (item 6).
    penalty = topology_penalty(hand, tool, config)
    d = d_grid * max(0.0, 1.0 - config.topology_gain * penalty)
    d_x = correlation(hand.h_x, tool.h_x)
    d_z = correlation(hand.h_z, tool.h_z[::-1] if mirrored else tool.h_z)
    return MatchScore(d, d_x, d_z, bool(d > 1.0 - config.epsilon), d_grid, penalty)

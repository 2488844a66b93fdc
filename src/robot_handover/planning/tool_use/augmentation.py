"""The tool's stick, handle and head from its cloud, and the augmentation it offers (paper 004 §III-C, §III-G).

The paper segments the stick with PCL's sample-consensus stick model. Here:

* the **handle** is the thin vertical cluster rising above the flat body (tools are
  presented handle up, §III-B); its highest point is the grasp point (§III-C);
* the **stick axis** is a RANSAC line (scikit-learn's ``RANSACRegressor``) through the
  top view of the body: the shaft carries most of the points along one line, the head
  is the outlier set;
* the **stick** is the longest run of bins along that axis whose width stays near the
  shaft's width (the head widens the silhouette; a plain stick or paddle is all stick);
* ``l_T`` is the stick's bounding-box extent along the axis, ``w_T`` its extent across
  it in the table plane (§III-G), taken per 1 cm bin and the median over the stick's
  bins (a single bounding box would include the head's first bin);
* the **head** is the body beyond the stick's distal end; its centroid is the tool
  centre point (§III-C). A straight tool has no head: its distal ``head_length_straight_m``
  of the stick stands for it (a fixed length, so the working point keeps the same
  distance from the tip on any stick, which the tool's reach margin counts on).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from sklearn.linear_model import RANSACRegressor, LinearRegression

from robot_handover.planning.tool_use.clouds import ObjectCloud

Array = NDArray[np.float64]


@dataclass(frozen=True)
class StickConfig:
    """Segmentation settings.

    Attributes:
        handle_rise_m: a point belongs to the handle when it lies this far above the body's
            top (the body top is the ``body_quantile`` height quantile) [m].
        body_quantile: height quantile taken as the top of the flat body [-].
        ransac_threshold_m: inlier distance of the stick line [m].
        bin_m: bin length along the axis for the width profile [m].
        width_ratio: a bin still belongs to the stick while its width is at most this
            multiple of the shaft width (median over bins) [-].
        head_length_straight_m: distal length of a straight tool taken as its head [m]
            (its centroid, the working point, lies half of it before the tip).
        dense_fraction: a bin 1-6 cm from the handle holding at least this share of the
            upper quartile of those bins' point counts is seen densely (the shaft's width is taken over such bins) [-].
        seed: RANSAC seed.
    """

    handle_rise_m: float = 0.02
    body_quantile: float = 0.5
    ransac_threshold_m: float = 0.012
    bin_m: float = 0.01
    width_ratio: float = 1.6
    head_length_straight_m: float = 0.04
    dense_fraction: float = 0.6
    seed: int = 0


@dataclass(frozen=True)
class ToolSegmentation:
    """What the tool's cloud says about it (world frame, metres).

    Attributes:
        p_world_grasp: (3,) highest point of the handle cluster.
        axis_world: (3,) unit stick axis in the table plane, from handle to head.
        p_world_axis_origin: (3,) the axis' foot under the handle at body height.
        length_m: ``l_T``, stick extent along the axis.
        width_m: ``w_T``, stick extent across the axis in the table plane.
        total_length_m: extent of the whole body along the axis.
        p_world_head: (3,) centroid of the head (tool centre point).
        uv_body: (M, 2) body points in the canonical top view (u along, v across) [m].
        uv_head: (H, 2) head points in the same frame.
        has_head: whether a head wider than the stick was found.
        handle_found: whether a handle cluster was found.
    """

    p_world_grasp: Array
    axis_world: Array
    p_world_axis_origin: Array
    length_m: float
    width_m: float
    total_length_m: float
    p_world_head: Array
    uv_body: Array
    uv_head: Array
    has_head: bool
    handle_found: bool


def _handle(cloud: ObjectCloud, config: StickConfig) -> tuple[bool, Array, Array]:
    """Whether a handle cluster rises above the flat body, the body's points (M, 3) (the
    whole cloud without a handle) and the grasp point (3,) [m]: the handle's highest point
    (the mean top-view position of its top centimetre), else the cloud's highest point."""
    P = cloud.points_world
    z = P[:, 2] - cloud.z_table
    z_body = float(np.quantile(z, config.body_quantile))
    is_handle = z > z_body + config.handle_rise_m
    handle_found = int(is_handle.sum()) >= 10
    body = P[~is_handle] if handle_found else P
    if handle_found:
        H = P[is_handle]
        top = H[H[:, 2] >= H[:, 2].max() - 0.01]
        p_grasp = np.array([*top[:, :2].mean(axis=0), H[:, 2].max()])
    else:
        p_grasp = P[np.argmax(P[:, 2])].copy()
    return handle_found, body, p_grasp


@dataclass(frozen=True, eq=False)
class _Corridor:
    """The stick's corridor in the top view, from the handle's foot.

    Attributes:
        a0: unit bearing (2,) of the corridor.
        n0: its normal (2,).
        u0: each body point's coordinate (M,) along ``a0`` [m].
        v0: each body point's coordinate (M,) along ``n0`` [m].
        mask: the points (M,) the stick line is fitted to.
    """

    a0: Array
    n0: Array
    u0: Array
    v0: Array
    mask: NDArray[np.bool_]


def _beyond_first_wide_bin(u0: Array, v0: Array, half_w: float, config: StickConfig) -> NDArray[np.bool_]:
    """The points (M,) from the first ``bin_m`` bin along ``u0`` whose half width exceeds
    ``width_ratio`` x ``half_w`` [m] (where the head widens the body); none if no bin does."""
    wide = np.zeros(len(u0), dtype=bool)
    for b0 in np.arange(0.0, float(u0.max()), config.bin_m):
        inb = (u0 >= b0) & (u0 < b0 + config.bin_m)
        if int(inb.sum()) >= 3 and float(np.abs(v0[inb]).max()) > config.width_ratio * half_w:
            wide = u0 >= b0
            break
    return wide


def _stick_corridor(xy: Array, foot: Array, config: StickConfig) -> _Corridor:
    """The corridor of the stick leaving the handle's foot (2,) through the body's top view
    ``xy`` (M, 2) [m], up to where the body first widens (see :func:`segment_tool`)."""
    a0 = _best_bearing(xy - foot, config)
    n0 = np.array([-a0[1], a0[0]])
    rel = xy - foot
    u0, v0 = rel @ a0, rel @ n0
    # The corridor is as wide as the stick where it leaves the handle (a paddle is wide);
    # its points' principal direction is the stick's (the best bearing of a wide paddle is
    # only known to within the corridor's play).
    near = (u0 > 0.01) & (u0 < 0.06)
    half_w = (float(np.quantile(np.abs(v0[near]), 0.95)) if int(near.sum()) >= 10 else 0.0) + config.ransac_threshold_m
    corridor = (np.abs(v0) <= half_w) & (u0 >= -config.ransac_threshold_m)
    # Only the stick itself: up to where the body first widens (the head).
    corridor &= ~_beyond_first_wide_bin(u0, v0, half_w, config)
    if int(corridor.sum()) >= 10:
        _, _, Vt = np.linalg.svd(rel[corridor] - rel[corridor].mean(axis=0), full_matrices=False)
        a0 = Vt[0] if Vt[0] @ a0 > 0 else -Vt[0]
        n0 = np.array([-a0[1], a0[0]])
        u0, v0 = rel @ a0, rel @ n0
        corridor = (np.abs(v0) <= half_w) & (u0 >= -config.ransac_threshold_m)
    if int(corridor.sum()) < 10:
        corridor = np.ones(len(xy), dtype=bool)
    return _Corridor(a0, n0, u0, v0, corridor)


def _stick_axis(xy: Array, foot: Array, p_grasp: Array, config: StickConfig) -> tuple[Array, Array, Array]:
    """The stick's unit axis (2,) from the handle to the far end, its normal (2,) and a point
    (2,) [m] of the RANSAC line fitted to the corridor's points."""
    cor = _stick_corridor(xy, foot, config)
    ransac = RANSACRegressor(
        LinearRegression(), residual_threshold=config.ransac_threshold_m, random_state=config.seed, max_trials=200
    )
    ransac.fit(cor.u0[cor.mask][:, None], cor.v0[cor.mask])
    slope = float(ransac.estimator_.coef_[0])
    icpt = float(ransac.estimator_.intercept_)
    a = (cor.a0 + slope * cor.n0) / np.hypot(1.0, slope)
    n = np.array([-a[1], a[0]])
    p_line = foot + icpt * cor.n0
    # Orient the axis from the handle to the far end.
    if (p_grasp[:2] - p_line) @ a > np.median((xy - p_line) @ a):
        a, n = -a, -n
    return a, n, p_line


def _width_profile(u: Array, v: Array, u_min: float, config: StickConfig) -> tuple[NDArray[np.int64], Array, NDArray[np.int64]]:
    """Each point's ``bin_m`` bin (M,) along the axis from ``u_min`` [m], each bin's width
    across it (nb,) [m] (NaN for a bin of fewer than 3 points) and its point count (nb,)."""
    nb = max(int(np.ceil((u.max() - u_min) / config.bin_m)), 1)
    k = np.minimum(((u - u_min) / config.bin_m).astype(int), nb - 1)
    counts = np.bincount(k, minlength=nb)
    width = np.full(nb, np.nan)
    for b in range(nb):
        vb = v[k == b]
        if len(vb) >= 3:
            width[b] = vb.max() - vb.min()
    return k, width, counts


def _shaft_width(width: Array, counts: NDArray[np.int64], centres: Array, u_handle: float, config: StickConfig) -> float:
    """The shaft's width where it leaves the handle [m]: the median over the five bins 1-6
    cm out when all are seen densely (at least ``dense_fraction`` of the upper quartile of
    their point counts), else over the bins seen that densely 1-10 cm out. On a short tool
    the head's bins can outnumber the shaft's, so a median over all bins would be the
    head's width; and a camera above the table sees the body beside the handle's post only
    in part (the post hides it), where a few points give a bin a fraction of the shaft's
    width. The extreme-point width of a bin a camera sees also varies by +-20 % along a
    shaft, too much for a median of two or three bins."""
    seen = np.isfinite(width)
    near = seen & (centres > u_handle + 0.01) & (centres < u_handle + 0.06)
    if not near.any():
        return float(np.nanmedian(width)) if seen.any() else float("nan")
    least = config.dense_fraction * float(np.percentile(counts[near], 75))
    if int((near & (counts >= least)).sum()) >= 5:
        return float(np.median(width[near]))
    dense = seen & (counts >= least) & (centres > u_handle + 0.01) & (centres < u_handle + 0.10)
    return float(np.median(width[dense])) if int(dense.sum()) >= 3 else float(np.median(width[near]))


def _stick_bins(width: Array, counts: NDArray[np.int64], u_min: float, u_handle: float, config: StickConfig) -> tuple[int, int]:
    """First and last bin of the longest run of bins whose ``width`` (nb,) [m] stays within
    ``width_ratio`` x the shaft's width (:func:`_shaft_width`)."""
    nb = len(width)
    centres = u_min + (np.arange(nb) + 0.5) * config.bin_m
    w_shaft = _shaft_width(width, counts, centres, u_handle, config)
    ok = np.nan_to_num(width, nan=np.inf) <= config.width_ratio * w_shaft
    # A bin left unseen within 6 cm of the handle (hidden by its post) does not cut the stick.
    ok |= ~np.isfinite(width) & (centres > u_handle) & (centres < u_handle + 0.06)
    # Longest run of stick bins.
    best, run, best_end = 0, 0, 0
    for b in range(nb):
        run = run + 1 if ok[b] else 0
        if run > best:
            best, best_end = run, b
    return best_end - best + 1, best_end


def _hidden_foot(width: Array, b0: int, u_min: float, u_handle: float, config: StickConfig) -> bool:
    """Whether the bins between the handle and the stick's first bin ``b0`` are all unseen
    (the handle's post hides the body at its foot from a camera above)."""
    first = int(np.floor((u_handle - u_min) / config.bin_m))
    return b0 > max(first, 0) and bool(np.all(~np.isfinite(width[max(first, 0):b0])))


def segment_tool(cloud: ObjectCloud, config: StickConfig = StickConfig()) -> ToolSegmentation:
    """Split a presented tool's cloud into handle, stick and head."""
    handle_found, body, p_grasp = _handle(cloud, config)
    xy = body[:, :2]
    # The stick leaves the handle (§III-B: the handle is at the stick's proximal end), so its
    # direction is searched from the handle's foot: the bearing whose corridor of half width
    # ``ransac_threshold_m`` holds the most body points (a principal direction alone fails
    # when the head is as long as the stick, e.g. a short rake). The RANSAC line is then
    # fitted to the points of that corridor.
    foot = p_grasp[:2] if handle_found else xy.mean(axis=0)
    a, n, p_line = _stick_axis(xy, foot, p_grasp, config)
    u = (xy - p_line) @ a
    v = (xy - p_line) @ n
    u_handle = float((p_grasp[:2] - p_line) @ a)
    u_min = min(float(u.min()), u_handle)
    k, width, counts = _width_profile(u, v, u_min, config)
    b0, b1 = _stick_bins(width, counts, u_min, u_handle, config)
    in_stick = (k >= b0) & (k <= b1)
    us = u[in_stick]
    # A stick whose foot the handle's post hides starts at the handle (not at its first
    # seen point); the post's half width behind the handle's centre is not counted.
    u_start = u_handle if handle_found and _hidden_foot(width, b0, u_min, u_handle, config) else float(us.min())
    length = float(us.max() - u_start)
    # Width across the axis: the median bin width over the stick (robust to the bins where
    # the head begins and to the handle's foot).
    w_t = float(np.nanmedian(width[b0 : b1 + 1]))
    head = k > b1
    has_head = int(head.sum()) >= 20
    if not has_head:
        head = in_stick & (u >= us.max() - min(config.head_length_straight_m, 0.5 * length))
    origin = np.array([*(p_line + u_min * a), float(np.median(body[:, 2]))])
    uv = np.column_stack([u - u_min, v])
    return ToolSegmentation(
        p_world_grasp=p_grasp,
        axis_world=np.array([a[0], a[1], 0.0]),
        p_world_axis_origin=origin,
        length_m=length,
        width_m=w_t,
        total_length_m=float(u.max() - u_min),
        p_world_head=body[head].mean(axis=0),
        uv_body=uv,
        uv_head=uv[head],
        has_head=has_head,
        handle_found=handle_found,
    )


def _best_bearing(rel_xy: Array, config: StickConfig) -> Array:
    """Unit top-view direction (2,) from the handle's foot along which a corridor of half
    width ``ransac_threshold_m`` holds the most points of ``rel_xy`` (M, 2) [m] (1 degree steps)."""
    ang = np.deg2rad(np.arange(0.0, 360.0, 1.0))
    dirs = np.column_stack([np.cos(ang), np.sin(ang)])
    u = rel_xy @ dirs.T  # (M, 360)
    v = rel_xy @ np.column_stack([-dirs[:, 1], dirs[:, 0]]).T
    inside = (np.abs(v) <= config.ransac_threshold_m) & (u > 0.0)
    count = inside.sum(axis=0).astype(float)
    # A wide stick (a paddle) holds the corridor over a range of bearings around its axis;
    # its middle is the axis: the circular mean of the bearings within 5 % of the best.
    k = int(np.argmax(count))
    near = count >= 0.95 * count[k]
    d = ((ang - ang[k] + np.pi) % (2 * np.pi)) - np.pi
    plateau = near & (np.abs(d) < np.pi / 3)
    a = ang[k] + float(np.mean(d[plateau]))
    return np.array([np.cos(a), np.sin(a)])


def sufficient_length(l_t_m: float, shortfall_m: float) -> bool:
    """Task A (eq 8): the tool augments reach enough when ``l_T > L``."""
    return bool(l_t_m > shortfall_m)


def sufficient_width(w_t_m: float, channel_width_m: float) -> bool:
    """Task B (eq 9): the tool fits the channel when ``w_T < w_c``."""
    return bool(w_t_m < channel_width_m)

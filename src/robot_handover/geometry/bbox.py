"""Oriented bounding boxes and width profiles of point sets (layer 1, numpy/scipy only).

:func:`min_volume_obb` searches the boxes that have one face flush with a face of
the points' convex hull: for each distinct hull-face normal it projects the hull
onto the plane normal to it and finds the minimum-area enclosing rectangle by
rotating calipers (one edge of the optimal rectangle is collinear with an edge
of the 2D hull, Freeman and Shapira 1975). O'Rourke (1985) showed that the true
minimum-volume box has two faces flush with hull *edges*, so a face-flush search
can miss it by a little for some shapes; for tool meshes (prisms, slabs) the
optimum is face-flush. The PCA axes are added as one more candidate.
"""

from __future__ import annotations

import hashlib
from collections import OrderedDict
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial import ConvexHull, QhullError

Array = NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class OrientedBox:
    """A box in space.

    Attributes:
        T_world_box: pose of the box frame (4, 4): origin at the box centre, x along
            the longest edge, y the middle, z the shortest (right-handed).
        extents_m: full edge lengths (3,) [m] along the box's x, y, z, descending.
    """

    T_world_box: Array
    extents_m: Array

    @property
    def center_m(self) -> Array:
        """Box centre (3,) [m] in the world frame."""
        return self.T_world_box[:3, 3]

    @property
    def axes(self) -> Array:
        """Box axes as columns (3, 3): primary (longest), secondary, tertiary."""
        return self.T_world_box[:3, :3]

    @property
    def volume_m3(self) -> float:
        """Volume [m^3]."""
        return float(np.prod(self.extents_m))

    def to_box(self, points_world: ArrayLike) -> Array:
        """Points (N, 3) expressed in the box frame [m]."""
        p = np.asarray(points_world, dtype=float).reshape(-1, 3)
        return (p - self.center_m) @ self.axes

    def contains(self, points_world: ArrayLike, tol_m: float = 1e-9) -> NDArray[np.bool_]:
        """True per point (N,) inside the box grown by ``tol_m`` [m]."""
        return np.all(np.abs(self.to_box(points_world)) <= self.extents_m / 2 + tol_m, axis=1)

    def corners(self) -> Array:
        """The 8 corners (8, 3) in the world frame [m]."""
        signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], dtype=float)
        return self.center_m + (signs * self.extents_m / 2) @ self.axes.T


def _angular_dedupe(normals: Array, order: Array, tol_rad: float) -> Array:
    """The indices ``order`` (largest first) less those whose normal lies within
    ``tol_rad`` (up to sign) of an earlier kept one."""
    if tol_rad <= 0 or len(order) < 2:
        return order
    n = normals[order] / np.linalg.norm(normals[order], axis=1, keepdims=True)
    cos_tol = np.cos(tol_rad)
    alive = np.ones(len(order), bool)
    keep = []
    for i in range(len(order)):
        if not alive[i]:
            continue
        keep.append(i)
        alive &= np.abs(n @ n[i]) < cos_tol
    return order[np.asarray(keep, dtype=np.int64)]


def _min_area_rect(p2: Array) -> tuple[float, Array, Array, Array]:
    """Minimum-area rectangle of 2D points (N, 2): area, axis u (2,), centre (2,), extents (2,)."""
    try:
        hull = p2[ConvexHull(p2).vertices]
    except (QhullError, ValueError):
        hull = p2  # collinear: the rectangle degenerates to a segment
    edges = np.roll(hull, -1, axis=0) - hull
    norms = np.linalg.norm(edges, axis=1)
    edges = edges[norms > 1e-15] / norms[norms > 1e-15, None]
    if len(edges) == 0:
        return 0.0, np.array([1.0, 0.0]), p2.mean(axis=0), np.zeros(2)
    u = edges  # (E, 2) candidate directions
    v = np.column_stack([-u[:, 1], u[:, 0]])
    pu = hull @ u.T  # (H, E)
    pv = hull @ v.T
    ext_u = pu.max(axis=0) - pu.min(axis=0)
    ext_v = pv.max(axis=0) - pv.min(axis=0)
    area = ext_u * ext_v
    k = int(np.argmin(area))
    cu = (pu[:, k].max() + pu[:, k].min()) / 2
    cv = (pv[:, k].max() + pv[:, k].min()) / 2
    centre = cu * u[k] + cv * v[k]
    return float(area[k]), u[k], centre, np.array([ext_u[k], ext_v[k]])


def _box_from_axes(points: Array, R: Array) -> tuple[float, Array, Array]:
    """Volume, centre (3,) and extents (3,) of the box with axes R (columns) around points."""
    local = points @ R
    lo, hi = local.min(axis=0), local.max(axis=0)
    ext = hi - lo
    return float(np.prod(ext)), R @ ((lo + hi) / 2), ext


def _canonical(R: Array, centre: Array, ext: Array) -> OrientedBox:
    """Sort axes by extent (descending) and make the frame right-handed."""
    order = np.argsort(-ext, kind="stable")
    R = R[:, order]
    ext = ext[order]
    if np.linalg.det(R) < 0:
        R[:, 2] = -R[:, 2]
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = centre
    return OrientedBox(T_world_box=T, extents_m=ext.copy())


#: Results of :func:`min_volume_obb` by the points' bytes (the same hull is boxed by the
#: loader, the part inference and the planners' views).
_OBB_MEMO: "OrderedDict[tuple, OrientedBox]" = OrderedDict()
_OBB_MEMO_SIZE = 256
#: Hulls with more distinct face normals than this get them thinned by angle.
DEDUPE_ABOVE_NORMALS = 400
#: Hulls with more vertices than this search their axes on a snapped copy (see below).
SNAP_ABOVE_VERTICES = 400
SNAP_CELLS = 300


def min_volume_obb(points: ArrayLike, max_normals: int = 2000, normal_tol_rad: float = np.radians(0.5)) -> OrientedBox:
    """Memoised :func:`_min_volume_obb` (same points, same options: the same box)."""
    p = np.ascontiguousarray(np.asarray(points, dtype=float))
    key = (hashlib.sha1(p.tobytes()).hexdigest(), p.shape, int(max_normals), float(normal_tol_rad))
    hit = _OBB_MEMO.get(key)
    if hit is not None:
        _OBB_MEMO.move_to_end(key)
        return hit
    box = _min_volume_obb(p, max_normals, normal_tol_rad)
    _OBB_MEMO[key] = box
    if len(_OBB_MEMO) > _OBB_MEMO_SIZE:
        _OBB_MEMO.popitem(last=False)
    return box


def _checked_points(points: ArrayLike) -> Array:
    """``points`` as a float array (N, 3), N >= 1, all finite.

    Raises:
        ValueError: points of the wrong shape, empty, or non-finite.
    """
    p = np.asarray(points, dtype=float)
    if p.ndim != 2 or p.shape[1] != 3 or len(p) == 0:
        raise ValueError(f"points must be a non-empty (N, 3) array, got shape {p.shape}")
    if not np.all(np.isfinite(p)):
        raise ValueError("points contain NaN or inf")
    return p


def _pca_frame(q: Array) -> tuple[Array, int]:
    """Principal axes (3, 3) as right-handed columns, largest spread first, and the rank of the
    centred points ``q`` (N, 3).

    From the 3x3 scatter matrix, not an SVD of the (N, 3) points: O(N) memory for any N
    (a full SVD would build an N x N factor).
    """
    w, V = np.linalg.eigh(q.T @ q)
    order = np.argsort(w)[::-1]
    s = np.sqrt(np.clip(w[order], 0.0, None))
    R_pca = V[:, order].copy()
    if np.linalg.det(R_pca) < 0:
        R_pca[:, 2] = -R_pca[:, 2]
    scale = max(float(np.abs(q).max()), 1e-12)
    # The eigenvalues carry round-off of ~1e-16 of the largest, i.e. ~1e-8 in s: the rank
    # test allows for it.
    rank = int(np.sum(s > max(1e-9 * scale * np.sqrt(len(q)), 1e-7 * s[0])))
    return R_pca, rank


def _search_hull(q: Array) -> tuple[ConvexHull, Array]:
    """The hull whose faces the search tries, and the points (M, 3) it indexes: the hull of
    ``q`` (N, 3), or for a dense hull that of its vertices snapped to a grid."""
    hull = ConvexHull(q)
    hv = q[hull.vertices]
    if len(hv) <= SNAP_ABOVE_VERTICES:
        return hull, q
    # A dense (scanned) hull: search the axes on its vertices snapped to a grid of
    # 1/SNAP_CELLS of the largest extent (~1 mm for a 30 cm tool), which has a few
    # hundred faces; the box's extents are still taken over every point, so it
    # contains them all and is at most a grid cell's tilt from the optimum.
    cell = float(np.ptp(hv, axis=0).max()) / SNAP_CELLS
    snapped = np.unique(np.round(hv / cell) * cell, axis=0)
    try:
        return ConvexHull(snapped), snapped
    except QhullError:
        return hull, q


def _normals_to_try(hull: ConvexHull, q_search: Array, max_normals: int, normal_tol_rad: float) -> Array:
    """The hull-face normals (K, 3) the search tries, the largest faces first.

    Distinct normals up to sign; normals within ``normal_tol_rad`` of a larger face's are not
    tried again when there are more than DEDUPE_ABOVE_NORMALS (a scanned, curved surface has
    thousands of hull faces a fraction of a degree apart: the box flush with one of them is
    within that angle of the box flush with the others; small hulls keep the exact search).
    At most ``max_normals``.
    """
    normals = hull.equations[:, :3]
    tri = q_search[hull.simplices]
    areas = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
    key = np.round(np.where(normals[:, [0]] < 0, -normals, normals), 6)
    _, first = np.unique(key, axis=0, return_index=True)
    first = first[np.argsort(-areas[first])]
    if len(first) > DEDUPE_ABOVE_NORMALS:
        first = _angular_dedupe(normals, first, normal_tol_rad)
    return normals[first[:max_normals]]


def _rect_frame(n: Array, e1: Array, e2: Array, u: Array) -> Array:
    """Box axes (3, 3): the rectangle's axis ``u`` (2,) in the plane basis ``e1``, ``e2`` (3,),
    then ``n`` x that, then the plane normal ``n`` (3,)."""
    d1 = u[0] * e1 + u[1] * e2
    return np.column_stack([d1, np.cross(n, d1), n])


def _face_flush_box(hv: Array, n: Array) -> tuple[float, Array]:
    """Volume [m^3] of the smallest box around the hull vertices ``hv`` (M, 3) with one face
    normal to ``n`` (3,), and its axes (3, 3)."""
    n = n / np.linalg.norm(n)
    a = np.array([1.0, 0.0, 0.0]) if abs(n[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    e1 = np.cross(n, a)
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(n, e1)
    area, u, _, _ = _min_area_rect(hv @ np.column_stack([e1, e2]))
    pn = hv @ n
    return area * float(pn.max() - pn.min()), _rect_frame(n, e1, e2, u)


def _best_face_flush(q: Array, best: tuple, max_normals: int, normal_tol_rad: float) -> tuple:
    """``best`` (volume, centre, extents, axes) improved by the boxes flush with a face of the
    hull of the full-rank points ``q`` (N, 3)."""
    hull, q_search = _search_hull(q)
    hv = q_search[hull.vertices]
    for n in _normals_to_try(hull, q_search, max_normals, normal_tol_rad):
        vol, R = _face_flush_box(hv, n)
        if vol < best[0] - 1e-18:
            best = _box_from_axes(q, R) + (R,)
    return best


def _planar_box(q: Array, R_pca: Array) -> tuple:
    """(volume, centre, extents, axes) of the minimum-area rectangle of the planar points
    ``q`` (N, 3) in their PCA plane (``R_pca`` (3, 3): its first two columns span it)."""
    n = R_pca[:, 2]
    e1, e2 = R_pca[:, 0], R_pca[:, 1]
    _, u, _, _ = _min_area_rect(q @ np.column_stack([e1, e2]))
    R = _rect_frame(n, e1, e2, u)
    return _box_from_axes(q, R) + (R,)


def _min_volume_obb(points: ArrayLike, max_normals: int = 2000, normal_tol_rad: float = np.radians(0.5)) -> OrientedBox:
    """Minimum-volume oriented bounding box of points (N, 3) [m] (face-flush search).

    Args:
        points: at least 1 finite point (N, 3).
        max_normals: cap on the number of distinct hull-face normals tried
            (the largest faces first), to bound the cost on dense hulls.
        normal_tol_rad: a hull-face normal within this angle of a larger face's is not
            tried again [rad].

    Returns:
        The box, x along its longest edge. Planar or collinear sets give a box
        with zero extents in the missing directions.

    Raises:
        ValueError: points of the wrong shape, empty, or non-finite.
    """
    p = _checked_points(points)
    c0 = p.mean(axis=0)
    q = p - c0
    # PCA axes: a candidate, and the frame for degenerate (planar / collinear) sets.
    R_pca, rank = _pca_frame(q)
    best = _box_from_axes(q, R_pca) + (R_pca,)
    if rank == 3:
        best = _best_face_flush(q, best, max_normals, normal_tol_rad)
    elif rank == 2:
        best = _planar_box(q, R_pca)
    _, centre, ext = best[:3]
    return _canonical(best[3].copy(), centre + c0, ext)


@dataclass(frozen=True, eq=False)
class WidthProfile:
    """Extent of a point set across an axis, bin by bin along it.

    Attributes:
        centers_m: bin centres along ``axis`` (n_bins,) [m], measured from ``origin_m``.
        width_m: extent along ``width_axis`` per bin (n_bins,) [m]; NaN for an empty bin.
        thickness_m: extent along ``thickness_axis`` per bin (n_bins,) [m]; NaN when empty.
        count: points per bin (n_bins,).
        axis: unit profile axis (3,).
        width_axis: unit axis of the width (3,), perpendicular to ``axis``.
        thickness_axis: unit axis of the thickness (3,), = axis x width_axis.
        origin_m: the point (3,) from which positions along ``axis`` are measured.
    """

    centers_m: Array
    width_m: Array
    thickness_m: Array
    count: NDArray[np.int64]
    axis: Array
    width_axis: Array
    thickness_axis: Array
    origin_m: Array


def _unit_axis(axis: ArrayLike) -> Array:
    """``axis`` (3,) normalised; raises ValueError when it is zero."""
    a = np.asarray(axis, dtype=float).reshape(3)
    na = np.linalg.norm(a)
    if not na > 1e-12:
        raise ValueError(f"axis must be non-zero, got {a.tolist()}")
    return a / na


def _width_direction(perp: Array, a: Array, width_axis: ArrayLike | None) -> Array:
    """Unit width axis (3,) perpendicular to the unit axis ``a`` (3,): ``width_axis`` projected,
    or the largest spread of the points' components ``perp`` (N, 3) across ``a``."""
    if width_axis is None:
        c = perp - perp.mean(axis=0)
        if len(perp) > 1 and np.linalg.norm(c) > 0:
            w = np.linalg.svd(c, full_matrices=False)[2][0]
        else:
            w = np.cross(a, [0.0, 0.0, 1.0]) if abs(a[2]) < 0.9 else np.cross(a, [1.0, 0.0, 0.0])
    else:
        w = np.asarray(width_axis, dtype=float).reshape(3)
    w = w - np.dot(w, a) * a
    nw = np.linalg.norm(w)
    if not nw > 1e-9:
        raise ValueError(f"width_axis {np.asarray(width_axis).tolist()} is parallel to axis {a.tolist()}")
    return w / nw


def _bin_edges(t: Array, n_bins: int) -> Array:
    """``n_bins`` + 1 equal bin edges from the lowest to the highest of ``t`` (N,) (one narrow
    bin when they are all equal)."""
    lo, hi = float(t.min()), float(t.max())
    return np.linspace(lo, hi, int(n_bins) + 1) if hi > lo else np.array([lo - 0.5e-9, hi + 0.5e-9])


def _bin_extents(idx: Array, n: int, pw: Array, pt: Array) -> tuple[Array, Array, NDArray[np.int64]]:
    """Per bin (n,): the extent of ``pw`` and of ``pt`` (N,) over the points of the bin
    (``idx`` (N,)), NaN when empty, and the point count."""
    width = np.full(n, np.nan)
    thick = np.full(n, np.nan)
    count = np.bincount(idx, minlength=n).astype(np.int64)
    for k in np.flatnonzero(count):
        s = idx == k
        width[k] = pw[s].max() - pw[s].min()
        thick[k] = pt[s].max() - pt[s].min()
    return width, thick, count


def width_profile(
    points: ArrayLike,
    axis: ArrayLike,
    n_bins: int = 20,
    width_axis: ArrayLike | None = None,
    origin: ArrayLike | None = None,
) -> WidthProfile:
    """Width and thickness of a point cloud (N, 3) [m] in ``n_bins`` slabs along ``axis`` (3,).

    Args:
        points: the cloud (N, 3), N >= 1.
        axis: profile direction (need not be unit).
        n_bins: number of equal slabs from the lowest to the highest projection.
        width_axis: direction of the width (projected perpendicular to ``axis``);
            default: the direction of largest spread of the cloud across ``axis``
            (PCA of the perpendicular components).
        origin: point from which positions along the axis are measured (default: the
            origin of the points' frame).

    Raises:
        ValueError: bad shapes, a zero or parallel axis, n_bins < 1, non-finite input.
    """
    p = _checked_points(points)
    if int(n_bins) < 1:
        raise ValueError(f"n_bins must be >= 1, got {n_bins}")
    a = _unit_axis(axis)
    o = np.zeros(3) if origin is None else np.asarray(origin, dtype=float).reshape(3)
    q = p - o
    t = q @ a
    w = _width_direction(q - np.outer(t, a), a, width_axis)
    th = np.cross(a, w)
    edges = _bin_edges(t, n_bins)
    n = len(edges) - 1
    idx = np.clip(np.searchsorted(edges, t, side="right") - 1, 0, n - 1)
    width, thick, count = _bin_extents(idx, n, q @ w, q @ th)
    return WidthProfile(
        centers_m=(edges[:-1] + edges[1:]) / 2, width_m=width, thickness_m=thick, count=count,
        axis=a, width_axis=w, thickness_axis=th, origin_m=o,
    )

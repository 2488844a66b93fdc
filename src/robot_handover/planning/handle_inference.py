"""Handle and functional part of a bare mesh, from its shape alone (000 §II-A).

000 segments a novel tool into parts before it substitutes a skill; for a handover the
part that matters is the handle (where the receiver holds it). Here a mesh without part
labels is segmented by its **cross-section profile along the primary axis**:

1. The primary axis is the longest edge of the mesh's minimum-volume bounding box
   (:func:`robot_handover.geometry.bbox.min_volume_obb`), as in the adjusted tool frame.
2. Seeded surface samples are binned along it (``bin_m``); each bin's cross-section size
   is the larger of its extents across the axis (width, thickness) [m].
3. From each end, a segment grows inward over the bins whose size lies in the human
   power-grip range (``grip_min_m`` .. ``grip_max_m``: handle diameters people grasp with
   the whole hand, ~1.5 to 5 cm) and stays within ``max_rel_change`` of the segment's
   running median (a handle is a long, nearly uniform section; a blade, a shaft or a
   head is too thin, too thick or changes abruptly).
4. The handle is the end whose segment is longer, capped at ``max_handle_m`` (a hand and
   a half); the rest of the tool is the functional side. The confidence is the
   segment's share of the two ends' segment lengths times its share of the
   ``min_handle_m`` needed for a full hand (0 when no end qualifies).

A bin whose section is two separate arms that one hand closes around (pliers', locking
pliers' handles: each arm 6-30 mm, both within 75 mm) counts with the larger arm's size,
so two handles side by side read as one handle (a single 57 mm section would not).

The method needs no labels and no learning; it fails on tools whose handle is not at an
end of the primary axis (a C-clamp's screw handle), on compact tools (a tape measure's
case) and on thin ones held in a pinch (an Allen key): the confidence then is low.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
import trimesh
from numpy.typing import NDArray

from robot_handover.geometry.bbox import min_volume_obb
from robot_handover.tools.model import FUNCTIONAL, HANDLE, ToolModel, ToolPart

Array = NDArray[np.float64]


@dataclass(frozen=True)
class HandleInferenceConfig:
    """Attributes:
    bin_m: bin length along the primary axis [m].
    grip_min_m / grip_max_m: cross-section sizes a whole hand grasps [m] (power grasp
        of cylinders 15-50 mm; anthropometric grip-span data).
    max_rel_change: largest relative change of a bin's size from the segment's running
        median [-].
    min_handle_m: a segment this long holds a whole hand (palm breadth ~85 mm) [m].
    max_handle_m: longest handle reported [m] (1.5 hands).
    n_samples: surface samples. seed: their seed.
    arm_min_m / arm_max_m / arms_max_span_m: a bin whose section is two pieces (pliers'
        or locking pliers' two handles) is handle-like when each piece's size lies in
        [arm_min_m, arm_max_m] and both together span at most ``arms_max_span_m`` (one
        hand closes around both handles, ~75 mm open); its size is then the larger
        arm's [m].
    piece_gap_m: a gap across the section at least this wide separates two pieces [m].
    max_skip_bins: bins that may break a segment without ending it (see ``_grow``).
    """

    bin_m: float = 0.005
    grip_min_m: float = 0.012
    grip_max_m: float = 0.050
    max_rel_change: float = 0.4
    min_handle_m: float = 0.085
    max_handle_m: float = 0.13
    n_samples: int = 6000
    seed: int = 0
    arm_min_m: float = 0.010
    arm_max_m: float = 0.030
    arms_max_span_m: float = 0.075
    piece_gap_m: float = 0.006
    max_skip_bins: int = 2


@dataclass(frozen=True, eq=False)
class HandleInference:
    """The inferred handle.

    Attributes:
        T_mesh_box: the bounding box frame in the mesh frame (4, 4): x the primary axis
            pointing from the handle toward the functional side.
        handle_interval_m: (lo, hi) extent of the handle along the box x [m].
        functional_interval_m: (lo, hi) extent of the rest along the box x [m].
        confidence: in [0, 1] (see the module docstring).
        bins_m (B,) and size_m (B,): the cross-section profile (NaN where empty) [m].
        reason: what decided, or why nothing qualified.
    """

    T_mesh_box: Array
    handle_interval_m: tuple[float, float]
    functional_interval_m: tuple[float, float]
    confidence: float
    bins_m: Array
    size_m: Array
    reason: str

    def axis_coordinate(self, p_mesh: Array) -> Array:
        """Coordinates along the box x [m] of mesh-frame points (N, 3) or (3,)."""
        p = np.atleast_2d(np.asarray(p_mesh, float))
        return (p - self.T_mesh_box[:3, 3]) @ self.T_mesh_box[:3, 0]

    def in_handle(self, p_mesh: Array) -> NDArray[np.bool_]:
        """True per point whose axis coordinate lies within the handle's interval."""
        s = self.axis_coordinate(p_mesh)
        lo, hi = self.handle_interval_m
        return (s >= lo) & (s <= hi)


def _grow(size: Array, cfg: HandleInferenceConfig) -> int:
    """Number of leading bins of ``size`` that form a handle-like segment.

    Up to ``max_skip_bins`` consecutive bins that break the segment (a hanging hole, a
    ridge) do not end it when the bin after them continues it; empty bins inside a
    segment (sparse samples) never do."""

    def fits(v: float, run: list[float]) -> bool:
        if not (cfg.grip_min_m <= v <= cfg.grip_max_m):
            return False
        if run:
            med = float(np.median(run))
            return abs(v - med) <= cfg.max_rel_change * med
        return True

    n, i = 0, 0
    run: list[float] = []
    while i < len(size):
        v = size[i]
        if not np.isfinite(v):
            if not run:
                break
            n, i = n + 1, i + 1
            continue
        if fits(float(v), run):
            run.append(float(v))
            n, i = n + 1, i + 1
            continue
        if not run:
            break
        ahead = [j for j in range(i + 1, min(len(size), i + 1 + cfg.max_skip_bins))
                 if np.isfinite(size[j]) and fits(float(size[j]), run)]
        if not ahead:
            break
        n, i = n + (ahead[0] - i), ahead[0]
    return n


def _bin_size(q: Array, cfg: HandleInferenceConfig) -> float:
    """The grip size [m] of one bin's samples (K, 3) in the box frame: the larger of its
    width and thickness; for a section of two arms that one hand closes around (each in
    the arm range, both within the span), the larger arm's size instead."""
    whole = float(max(np.ptp(q[:, 1]), np.ptp(q[:, 2])))
    if np.ptp(q[:, 1]) > cfg.arms_max_span_m:
        return whole
    order = np.argsort(q[:, 1])
    y = q[order, 1]
    cut = np.flatnonzero(np.diff(y) > cfg.piece_gap_m)
    if len(cut) != 1:
        return whole
    arms = (q[order[: cut[0] + 1]], q[order[cut[0] + 1:]])
    sizes = [float(max(np.ptp(a[:, 1]), np.ptp(a[:, 2]))) if len(a) >= 2 else 0.0 for a in arms]
    if all(cfg.arm_min_m <= v <= cfg.arm_max_m for v in sizes):
        return max(sizes)
    return whole


def infer_handle(mesh: trimesh.Trimesh, config: HandleInferenceConfig = HandleInferenceConfig()) -> HandleInference:
    """Infer the handle of ``mesh`` (in metres; labels, colours and frames ignored).

    Raises:
        ValueError: an empty or degenerate mesh (named).
    """
    cfg = config
    if mesh is None or len(mesh.faces) == 0:
        raise ValueError("infer_handle needs a non-empty triangle mesh")
    V = np.asarray(mesh.convex_hull.vertices, float)
    box = min_volume_obb(V)
    if box.extents_m[0] < 2 * cfg.bin_m:
        raise ValueError(f"mesh is {box.extents_m[0] * 1000:.1f} mm long: too small to segment")
    P, _ = trimesh.sample.sample_surface(mesh, cfg.n_samples, seed=cfg.seed)
    Q = box.to_box(P)
    lo, hi = float(Q[:, 0].min()), float(Q[:, 0].max())
    nb = max(2, int(np.ceil((hi - lo) / cfg.bin_m)))
    edges = np.linspace(lo, hi, nb + 1)
    k = np.clip(np.searchsorted(edges, Q[:, 0], side="right") - 1, 0, nb - 1)
    size = np.full(nb, np.nan)
    for b in range(nb):
        q = Q[k == b]
        if len(q) >= 3:
            size[b] = _bin_size(q, cfg)
    step = (hi - lo) / nb
    n_lo, n_hi = _grow(size, cfg), _grow(size[::-1], cfg)
    L_lo, L_hi = n_lo * step, n_hi * step
    T = box.T_world_box.copy()
    if L_lo == 0.0 and L_hi == 0.0:
        # No end has a graspable section: take the thinner end (a flat lever, a wrench).
        e = max(1, int(round(cfg.min_handle_m / step)))
        thin_lo = np.nanmedian(size[:e]) <= np.nanmedian(size[-e:])
        L, at_lo, conf = min(cfg.min_handle_m, hi - lo) / 2, bool(thin_lo), 0.0
        reason = "no end's cross-section is in the grip range; the thinner end is taken"
    else:
        at_lo = L_lo >= L_hi
        L = min(max(L_lo, L_hi), cfg.max_handle_m)
        share = max(L_lo, L_hi) / (L_lo + L_hi)
        conf = float(share * min(1.0, L / cfg.min_handle_m))
        reason = (f"handle-like segments: {L_lo * 1000:.0f} mm from one end, {L_hi * 1000:.0f} mm from the other "
                  f"(grip range {cfg.grip_min_m * 1000:.0f}-{cfg.grip_max_m * 1000:.0f} mm)")
    if not at_lo:
        # Flip the box frame so that x points from the handle toward the functional side.
        T[:3, 0] *= -1.0
        T[:3, 1] *= -1.0
        lo, hi = -hi, -lo
        size = size[::-1]
    bins = 0.5 * (edges[:-1] + edges[1:]) if at_lo else -0.5 * (edges[:-1] + edges[1:])[::-1]
    return HandleInference(T, (lo, lo + L), (lo + L, hi), conf, bins, size, reason)


def tool_with_inferred_parts(tool: ToolModel, config: HandleInferenceConfig = HandleInferenceConfig(),
                             hazardous_functional: bool = False) -> tuple[ToolModel, HandleInference]:
    """``tool`` re-segmented from its whole mesh alone: a "handle" part (role handle) and a
    "functional" part (role functional), cut by the plane across the primary axis at the
    inferred handle's end: the faces are sliced by that plane (``trimesh.intersections.
    slice_faces_plane``, no cap: a CAD export's triangles run up to 22 cm along a hammer's
    handle, and giving whole faces to the side of their centroid had put 9 cm of the
    shaft into the handle). The parts are left open at the cut: nothing downstream needs
    closed parts (the planners sample the parts' surfaces, the cell collides with each
    part's convex hull, and the tool's mass properties are kept from the whole mesh).
    Frames are kept; the given labels are ignored."""
    mesh = tool.mesh()
    inf = infer_handle(mesh, config)
    n = inf.T_mesh_box[:3, 0]
    o = inf.T_mesh_box[:3, 3] + inf.handle_interval_m[1] * n
    handle, func = _side_of_plane(mesh, o, -n), _side_of_plane(mesh, o, n)
    parts = []
    if handle is not None:
        parts.append(ToolPart("handle", handle, False, HANDLE))
    if func is not None:
        parts.append(ToolPart("functional", func, hazardous_functional, FUNCTIONAL))
    if not parts:
        raise ValueError(f"tool {tool.name!r}: cutting at the inferred handle end left no part")
    return replace(tool, parts=tuple(parts), rgba={}), inf


def _side_of_plane(mesh: trimesh.Trimesh, origin: Array, normal: Array) -> trimesh.Trimesh | None:
    """The part of ``mesh`` on the side of the plane through ``origin`` (3,) [m] that
    ``normal`` (3,) points to, its faces cut at the plane (open there); None when nothing
    lies on that side."""
    from trimesh.intersections import slice_faces_plane

    out = slice_faces_plane(np.asarray(mesh.vertices, float), np.asarray(mesh.faces), np.asarray(normal, float),
                            np.asarray(origin, float))
    v, f = out[0], out[1]
    if len(f) == 0:
        return None
    part = trimesh.Trimesh(v, f, process=True)
    return part if len(part.faces) else None

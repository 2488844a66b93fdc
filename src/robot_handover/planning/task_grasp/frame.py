"""The adjusted tool frame of 000 §II-D1 and the tool's width profile in it
(:class:`AdjustedFrame`), the projection on the primary axis, the tool's cached surface
samples and the part at a grasp point (:mod:`robot_handover.planning.task_grasp`)."""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from robot_handover.geometry import make_T
from robot_handover.geometry.bbox import min_volume_obb
from robot_handover.planning.task_grasp.config import TaskGraspConfig
from robot_handover.tools.model import ToolModel

Array = NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class AdjustedFrame:
    """The adjusted tool frame of §II-D1 and the tool's profile in it.

    Attributes:
        T_world_adj: the frame (4, 4): x primary axis (horizontal), z up, origin at the
            bounding-box centre.
        bins_m: bin centres along x (B,) [m]; width_m (B,) across y; top_m / bottom_m (B,)
            highest / lowest z in the bin [m]; NaN where the bin is empty.
        handle_interval_m: (lo, hi) extent of the handle along x [m], or None.
        handle_centre_m: the handle's centre along x [m] (middle of its extent), or None.
        x_range_m: (lo, hi) extent of the tool along x [m].
        points_adj: the surface samples (N, 3) in the adjusted frame [m].
    """

    T_world_adj: Array
    bins_m: Array
    width_m: Array
    top_m: Array
    bottom_m: Array
    handle_interval_m: tuple[float, float] | None
    handle_centre_m: float | None
    x_range_m: tuple[float, float]
    points_adj: Array

    def side_contact_height(self, lo: float, hi: float, z_tip: float, pad_length_m: float, side_band_m: float) -> float:
        """Height [m] over which the pads touch the part's sides in the band [lo, hi] along
        x: on each side (+y, -y) the z range of the samples within ``side_band_m`` of the
        outermost one, clipped to the pads' span [z_tip, z_tip + pad_length_m] (adjusted
        frame heights); the smaller of the two sides (both pads must hold)."""
        Q = self.points_adj
        m = (Q[:, 0] >= lo) & (Q[:, 0] <= hi)
        if not np.any(m):
            return 0.0
        q = Q[m]
        out = []
        for side in (q[:, 1] >= q[:, 1].max() - side_band_m, q[:, 1] <= q[:, 1].min() + side_band_m):
            zs = q[side, 2]
            out.append(min(float(zs.max()), z_tip + pad_length_m) - max(float(zs.min()), z_tip))
        return max(0.0, min(out))

    def band_min_width(self, lo: float, hi: float) -> float:
        """Smallest width [m] over the filled bins in [lo, hi] (0 when none)."""
        half = 0.5 * (self.bins_m[1] - self.bins_m[0]) if len(self.bins_m) > 1 else 0.0
        m = (self.bins_m + half >= lo) & (self.bins_m - half <= hi) & np.isfinite(self.width_m)
        return float(self.width_m[m].min()) if np.any(m) else 0.0

    def band(self, lo: float, hi: float) -> tuple[float, float, float, int]:
        """Largest width, highest top, lowest bottom [m] and number of filled bins in [lo, hi]."""
        half = 0.5 * (self.bins_m[1] - self.bins_m[0]) if len(self.bins_m) > 1 else 0.0
        m = (self.bins_m + half >= lo) & (self.bins_m - half <= hi) & np.isfinite(self.width_m)
        if not np.any(m):
            return 0.0, -np.inf, np.inf, 0
        return float(self.width_m[m].max()), float(self.top_m[m].max()), float(self.bottom_m[m].min()), int(m.sum())


@functools.lru_cache(maxsize=64)
def _tool_samples(tool: ToolModel, n: int) -> tuple[Array, Array, Array]:
    """Surface samples (n, 3), their part index (n,) and the hull vertices of the tool, in
    the tool frame (cached per tool: a tool model is immutable)."""
    P, idx = tool.sample_surface(n, seed=0)
    V = np.asarray(tool.mesh().convex_hull.vertices, float)
    return P, idx, V


@functools.lru_cache(maxsize=64)
def _tool_obb(tool: ToolModel, n: int):
    """The minimum-volume bounding box of the tool's hull, in the tool frame (cached)."""
    return min_volume_obb(_tool_samples(tool, n)[2])


def handle_part_indices(tool: ToolModel) -> list[int]:
    return [i for i, p in enumerate(tool.parts) if p.role == "handle"]


def adjusted_frame(tool: ToolModel, T_world_tool: Array, config: TaskGraspConfig = TaskGraspConfig()) -> AdjustedFrame:
    """The adjusted tool frame and width profile of ``tool`` at ``T_world_tool`` (4, 4)."""
    P, idx, V = _tool_samples(tool, config.n_samples)
    R, t = T_world_tool[:3, :3], T_world_tool[:3, 3]
    # The minimum box is a property of the rigid shape: found once in the tool frame.
    box_tool = _tool_obb(tool, config.n_samples)
    box_axes = R @ box_tool.axes
    box_c = R @ box_tool.center_m + t
    box = type(box_tool)(make_T(box_axes, box_c), box_tool.extents_m)
    x = box.axes[:, 0].copy()
    tilt = float(np.arcsin(min(1.0, abs(x[2]))))
    if tilt > config.max_primary_tilt_rad:
        raise ValueError(f"tool {tool.name!r} stands: its primary axis (the minimum bounding box's longest edge, "
                         f"{box.extents_m[0] * 1000:.0f} mm) is {np.degrees(tilt):.0f} deg from the table plane (at most "
                         f"{np.degrees(config.max_primary_tilt_rad):.0f}); 000's top-down grasp needs the tool lying down")
    x[2] = 0.0
    x /= np.linalg.norm(x)
    Pw = P @ R.T + t
    hmask = np.isin(idx, handle_part_indices(tool))
    c = box.center_m
    if hmask.any() and (~hmask).any():
        if np.dot(Pw[~hmask].mean(axis=0) - Pw[hmask].mean(axis=0), x) < 0:
            x = -x
    z = np.array([0.0, 0.0, 1.0])
    y = np.cross(z, x)
    T_adj = make_T(np.column_stack([x, y, z]), c)
    Q = (Pw - c) @ T_adj[:3, :3]
    lo, hi = float(Q[:, 0].min()), float(Q[:, 0].max())
    bins, width, top, bot = _profile(Q, lo, hi, config.profile_bin_m)
    h_int = None
    if hmask.any():
        h_int = (float(Q[hmask, 0].min()), float(Q[hmask, 0].max()))
    h_c = None if h_int is None else 0.5 * (h_int[0] + h_int[1])
    return AdjustedFrame(T_adj, bins, width, top, bot, h_int, h_c, (lo, hi), Q)


def _profile(Q: Array, lo: float, hi: float, bin_m: float) -> tuple[Array, Array, Array, Array]:
    """The width profile of the samples ``Q`` (N, 3) [m, adjusted frame] along x over
    [``lo``, ``hi``] [m] in bins of about ``bin_m`` [m]: bin centres (B,), width across y,
    highest and lowest z (B,) each [m], NaN where a bin is empty."""
    nb = max(1, int(np.ceil((hi - lo) / bin_m)))
    edges = np.linspace(lo, hi, nb + 1)
    k = np.clip(np.searchsorted(edges, Q[:, 0], side="right") - 1, 0, nb - 1)
    width = np.full(nb, np.nan)
    top = np.full(nb, np.nan)
    bot = np.full(nb, np.nan)
    for b in range(nb):
        q = Q[k == b]
        if len(q):
            width[b] = float(np.ptp(q[:, 1]))
            top[b] = float(q[:, 2].max())
            bot[b] = float(q[:, 2].min())
    return 0.5 * (edges[:-1] + edges[1:]), width, top, bot


def project_on_primary_axis(frame: AdjustedFrame, p_world: Array) -> float:
    """000 §II-D2: the coordinate [m] along the primary axis of the projection of
    ``p_world`` (3,) onto the axis through the bounding-box centre."""
    x = frame.T_world_adj[:3, 0]
    return float(np.dot(np.asarray(p_world, float) - frame.T_world_adj[:3, 3], x))


def _part_at(tool: ToolModel, T_world_tool: Array, p_world: Array, n: int) -> str:
    """The part whose surface samples lie nearest the grasp axis point."""
    P, idx, _ = _tool_samples(tool, n)
    pt = np.linalg.inv(T_world_tool) @ np.append(p_world, 1.0)
    d = np.linalg.norm(P[:, :2] - pt[:2], axis=1)
    return tool.parts[int(idx[int(np.argmin(d))])].name

"""The section of the tool between the pads and how it settles when they squeeze it
(Goldberg's diameter function, :mod:`robot_handover.planning.squeeze`) (:mod:`robot_handover.planning.task_grasp`)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from robot_handover.planning.task_grasp.config import TaskGraspConfig
from robot_handover.planning.task_grasp.frame import AdjustedFrame
from robot_handover.planning.squeeze import SqueezeResult, squeeze
from robot_handover.tools.model import ToolModel

Array = NDArray[np.float64]


def _clip_z(P: Array, z_lo: float, z_hi: float) -> Array:
    """The convex polygon ``P`` (K, 2) in (y, z), ordered, clipped to z_lo <= z <= z_hi
    (Sutherland-Hodgman against the two lines)."""
    def clip(poly: Array, keep) -> Array:
        out = []
        n = len(poly)
        for i in range(n):
            a, b = poly[i], poly[(i + 1) % n]
            fa, fb = keep(a), keep(b)
            if fa >= 0:
                out.append(a)
            if (fa >= 0) != (fb >= 0):
                t = fa / (fa - fb)
                out.append(a + t * (b - a))
        return np.asarray(out, float).reshape(-1, 2)
    P = clip(P, lambda q: q[1] - z_lo)
    return clip(P, lambda q: z_hi - q[1]) if len(P) else P


def pad_section(tool: ToolModel, frame: AdjustedFrame, T_world_tool: Array, lo: float, hi: float, z_lo: float,
                z_hi: float) -> Array:
    """The part of the tool's cross-section the pads close on, as a convex polygon (K, 2)
    in the adjusted frame's (y, z) [m]: the hull of the mesh's sections across the primary
    axis at the pads' ends and middle (``lo``, ``hi`` along x, 1 mm inside), clipped to the
    pads' span ``z_lo``..``z_hi`` (adjusted-frame heights). Empty (0, 2) when no section."""
    from robot_handover.planning.squeeze import section_hull

    mesh = tool.mesh()
    T_tool_adj = np.linalg.inv(T_world_tool) @ frame.T_world_adj
    n_tool = T_tool_adj[:3, 0]
    pts = []
    for x in (lo + 0.001, 0.5 * (lo + hi), hi - 0.001):
        o = (T_tool_adj @ np.array([x, 0.0, 0.0, 1.0]))[:3]
        sl = mesh.section(plane_origin=o, plane_normal=n_tool)
        if sl is None:
            continue
        V = np.asarray(sl.vertices, float)
        Q = (V - T_tool_adj[:3, 3]) @ T_tool_adj[:3, :3]
        pts.append(Q[:, 1:3])
    if not pts:
        return np.zeros((0, 2))
    H = section_hull(np.vstack(pts))
    if len(H) >= 3:
        H = _clip_z(H, z_lo, z_hi)
    return H


def _settle(H: Array, tilt_rad: float, cfg: TaskGraspConfig) -> tuple[SqueezeResult, float]:
    """Squeeze of the pads' section ``H`` (K, 2): (result at the chosen tilt, the tilt [rad]).
    At a maximum of the diameter function the gripper is tilted by ``tilt_rad`` (the turn
    then goes toward the flats on that side)."""
    r0 = squeeze(H, 0.0, 1.0, cfg.squeeze)
    if abs(r0.turn_rad) > cfg.max_settle_turn_rad:
        # A flat slab whose minimum lies far away (a bowl squeezed across its width, where
        # the squeeze would stand it on edge): the pads' friction holds it in the cell.
        return SqueezeResult(0.0, 0.0, 0.0, r0.width0_m, r0.width0_m, False), 0.0
    if not r0.at_maximum or tilt_rad == 0.0:
        return r0, 0.0
    return squeeze(H, tilt_rad, 1.0, cfg.squeeze), tilt_rad


def _polygon_centroid(H: Array) -> Array:
    """Area centroid (2,) of the ordered polygon ``H`` (K, 2); the vertex mean when degenerate."""
    if len(H) < 3:
        return H.mean(axis=0)
    x, y = H[:, 0], H[:, 1]
    xs, ys = np.roll(x, -1), np.roll(y, -1)
    c = x * ys - xs * y
    A = 0.5 * c.sum()
    if abs(A) < 1e-12:
        return H.mean(axis=0)
    return np.array([((x + xs) * c).sum(), ((y + ys) * c).sum()]) / (6.0 * A)

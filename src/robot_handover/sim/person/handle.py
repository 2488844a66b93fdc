"""The person's own view of a tool's handle: its axis, extent and radius, from the tool's
shape (the parts marked as the handle), without the robot's model of the handle."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from robot_handover.tools.model import ToolModel

Array = NDArray[np.float64]


@dataclass(frozen=True)
class SeenHandle:
    """A handle in the tool frame: ``origin`` (3,) [m] on its axis, unit ``axis`` (3,)
    toward the tool's functional end, its extent ``t_lo_m``..``t_hi_m`` along the axis from
    ``origin`` (butt to functional side) [m], its largest ``radius_m`` about the axis [m],
    and the functional end's extent ``t_far_lo_m``..``t_far_hi_m`` (the parts that are not
    the handle) [m]."""

    origin: Array
    axis: Array
    t_lo_m: float
    t_hi_m: float
    radius_m: float
    t_far_lo_m: float
    t_far_hi_m: float

    @staticmethod
    def of(tool: ToolModel) -> "SeenHandle":
        """The handle of ``tool`` (parts with role "handle"); ValueError without one."""
        parts = tool.parts_with_role("handle")
        if not parts:
            raise ValueError(f"tool {tool.name!r} has no part with role 'handle'; parts: {[p.name for p in tool.parts]}")
        V = np.concatenate([np.asarray(p.mesh.convex_hull.vertices, float) for p in parts])
        c = V.mean(axis=0)
        a = np.linalg.svd(V - c, full_matrices=False)[2][0]
        rest = [np.asarray(p.mesh.vertices, float) for p in tool.parts if p.role != "handle"]
        W = np.concatenate(rest) if rest else V
        if rest and np.dot(W.mean(axis=0) - c, a) < 0:
            a = -a
        t = (V - c) @ a
        radial = np.linalg.norm((V - c) - np.outer(t, a), axis=1)
        tw = (W - c) @ a
        return SeenHandle(c, a, float(t.min()), float(t.max()), float(radial.max()), float(tw.min()), float(tw.max()))

    def world(self, T_world_tool: Array) -> tuple[Array, Array]:
        """Origin (3,) [m] and axis (3,) of the handle in the world."""
        R, p = T_world_tool[:3, :3], T_world_tool[:3, 3]
        return R @ self.origin + p, R @ self.axis

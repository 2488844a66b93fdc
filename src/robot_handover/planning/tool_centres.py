"""Where a tool's parts are and where its hazard points (layer 5): the centres of the
hazardous, functional and neck parts in the tool frame, and the hazard angle of a pose
toward the receiver's palm (000 §II-E, 001 §IV-D/§V-B; used by the strategies of
:mod:`robot_handover.planning.strategies`)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from robot_handover.planning.presentation import handle_centre_tool
from robot_handover.tools.model import ToolModel

Array = NDArray[np.float64]


def _centre(parts) -> Array:
    V = np.concatenate([np.asarray(p.mesh.vertices) for p in parts])
    return 0.5 * (V.min(axis=0) + V.max(axis=0))


def hazard_centre_tool(tool: ToolModel) -> Array | None:
    """Centre (3,) [m, tool frame] of the hazardous parts, None when there are none."""
    hz = [p for p in tool.parts if p.hazardous]
    return _centre(hz) if hz else None


def functional_centre_tool(tool: ToolModel) -> Array:
    """Centre of the hazardous parts, else of the functional parts, else of the non-handle ones."""
    hz = hazard_centre_tool(tool)
    if hz is not None:
        return hz
    f = tool.parts_with_role("functional") or tuple(p for p in tool.parts if p.role != "handle") or tool.parts
    return _centre(f)


def neck_centre_tool(tool: ToolModel, slab_m: float, n_samples: int = 4000) -> Array:
    """Centre (3,) [m, tool frame] of the functional side's section next to the handle: the
    bounding-box centre of the functional (else non-handle) parts' surface within ``slab_m``
    [m] beyond the handle's functional-side end, along the handle centre → functional
    centre direction (surface points sampled with a fixed seed, ``n_samples``; a part's
    long faces, e.g. a shaft running through the handle, have no vertices there). Raises
    ValueError when the tool has no such part, the two centres coincide or the functional
    parts do not extend beyond the handle."""
    import trimesh

    c_h = handle_centre_tool(tool)
    c_f = functional_centre_tool(tool)
    u = c_f - c_h
    n = float(np.linalg.norm(u))
    parts = tool.parts_with_role("functional") or tuple(p for p in tool.parts if p.role != "handle")
    handles = tool.parts_with_role("handle")
    if not parts or not handles or n < 1e-6:
        raise ValueError(f"tool {tool.name!r}: no functional part apart from the handle to grasp next to it "
                         f"(parts {[p.name for p in tool.parts]}, handle-to-functional distance {n * 1000:.1f} mm)")
    u = u / n
    t_end = max(float(np.max((np.asarray(h.mesh.vertices) - c_h) @ u)) for h in handles)
    mesh = trimesh.util.concatenate([p.mesh for p in parts])
    P, _ = trimesh.sample.sample_surface(mesh, n_samples, seed=0)
    t = (np.asarray(P) - c_h) @ u
    S = P[(t >= t_end) & (t <= t_end + slab_m)]
    if len(S) < 3:
        raise ValueError(f"tool {tool.name!r}: the functional parts have no surface within {slab_m * 1000:.0f} mm "
                         f"beyond the handle's end")
    return 0.5 * (S.min(axis=0) + S.max(axis=0))


def hazard_angle_deg(tool: ToolModel, T_world_tool: Array, p_world_palm: Array) -> float:
    """Angle [deg] between the functional part's direction (handle centre → functional
    centre) and the direction from the functional centre to the palm; 180 = pointing
    straight away from the receiver, < 90 = toward them."""
    R, t = T_world_tool[:3, :3], T_world_tool[:3, 3]
    c_h = R @ handle_centre_tool(tool) + t
    c_f = R @ functional_centre_tool(tool) + t
    d = c_f - c_h
    u = np.asarray(p_world_palm, float) - c_f
    cosang = float(np.dot(d, u) / max(np.linalg.norm(d) * np.linalg.norm(u), 1e-12))
    return float(np.degrees(np.arccos(np.clip(cosang, -1.0, 1.0))))

"""Small tool models for the perception tests (trimesh primitives), and library tools."""

from __future__ import annotations

import numpy as np
import trimesh

from robot_handover.tools.model import ToolModel, ToolPart


def box_tool(length: float = 0.15, width: float = 0.03, height: float = 0.03, name: str = "box") -> ToolModel:
    """A box tool: the handle half (−x) and a functional half (+x)."""
    h = trimesh.creation.box([length / 2, width, height])
    f = h.copy()
    h.apply_translation([-length / 4, 0, 0])
    f.apply_translation([length / 4, 0, 0])
    return ToolModel(
        name=name, parts=(ToolPart("handle", h, role="handle"), ToolPart("head", f, role="functional")),
        mass_kg=0.2, com_tool_m=np.zeros(3), inertia_com_kgm2=np.eye(3) * 1e-4,
    )


def two_boxes_touching(length: float = 0.15, width: float = 0.03, height: float = 0.03) -> ToolModel:
    """Two box tools end to end, touching (one 'tool' for the scene, two objects for perception)."""
    a = trimesh.creation.box([length, width, height])
    b = a.copy()
    a.apply_translation([-length / 2, 0, 0])
    b.apply_translation([length / 2 + 0.001, 0.01, 0])
    return ToolModel(
        name="two_boxes", parts=(ToolPart("a", a), ToolPart("b", b)), mass_kg=0.4, com_tool_m=np.zeros(3),
        inertia_com_kgm2=np.eye(3) * 1e-4,
    )

"""A tool re-segmented from its shape alone: the parts partition the mesh and the
inferred handle holds the labelled handle's centre."""

import numpy as np

from robot_handover.planning.handle_inference import tool_with_inferred_parts
from robot_handover.tools import get_tool


def test_inferred_parts_partition_the_mesh_and_find_the_handle():
    tool = get_tool("screwdriver")
    inferred, inf = tool_with_inferred_parts(tool)
    roles = [p.role for p in inferred.parts]
    assert roles == ["handle", "functional"]
    assert sum(len(p.mesh.faces) for p in inferred.parts) == len(tool.mesh().faces)
    V = np.concatenate([np.asarray(p.mesh.vertices) for p in tool.parts_with_role("handle")])
    c_label = 0.5 * (V.min(axis=0) + V.max(axis=0))
    H = np.asarray(inferred.parts[0].mesh.vertices)
    assert np.all(c_label >= H.min(axis=0) - 1e-9) and np.all(c_label <= H.max(axis=0) + 1e-9)
    assert inf.confidence > 0.5
    assert inferred.mass_kg == tool.mass_kg

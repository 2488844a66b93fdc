"""A tool re-segmented from its shape alone: the parts partition the mesh and the
inferred handle holds the labelled handle's centre."""

import numpy as np
import pytest

from robot_handover.planning.handle_inference import tool_with_inferred_parts
from robot_handover.tools import get_tool


def test_inferred_parts_partition_the_mesh_and_find_the_handle():
    tool = get_tool("screwdriver")
    inferred, inf = tool_with_inferred_parts(tool)
    roles = [p.role for p in inferred.parts]
    assert roles == ["handle", "functional"]
    # The parts partition the surface, cut exactly at the plane across the axis at the
    # handle's end: their areas add up to the mesh's, and no vertex crosses the plane.
    assert sum(p.mesh.area for p in inferred.parts) == pytest.approx(tool.mesh().area, rel=1e-9)
    n = inf.T_mesh_box[:3, 0]
    o = inf.T_mesh_box[:3, 3] + inf.handle_interval_m[1] * n
    assert np.max((np.asarray(inferred.parts[0].mesh.vertices) - o) @ n) <= 1e-9
    assert np.min((np.asarray(inferred.parts[1].mesh.vertices) - o) @ n) >= -1e-9
    V = np.concatenate([np.asarray(p.mesh.vertices) for p in tool.parts_with_role("handle")])
    c_label = 0.5 * (V.min(axis=0) + V.max(axis=0))
    H = np.asarray(inferred.parts[0].mesh.vertices)
    assert np.all(c_label >= H.min(axis=0) - 1e-9) and np.all(c_label <= H.max(axis=0) + 1e-9)
    assert inf.confidence > 0.5
    assert inferred.mass_kg == tool.mass_kg


def test_a_cad_mesh_with_faces_as_long_as_the_tool_is_cut_at_the_handle_end():
    """A stick of 12 triangles, each running its whole length (as CAD exports write a
    prism), with a head at one end: the handle part ends where the inferred handle does,
    the rest of the stick belongs to the functional part (a face given whole to the side of
    its centroid would carry the stick to one side)."""
    import trimesh

    from robot_handover.tools.model import ToolModel, ToolPart

    stick = trimesh.creation.box((0.30, 0.025, 0.025))
    head = trimesh.creation.box((0.03, 0.09, 0.03), transform=trimesh.transformations.translation_matrix([0.165, 0, 0]))
    mesh = trimesh.util.concatenate([stick, head])
    tool = ToolModel("stick", (ToolPart("body", mesh, False, "other"),), mass_kg=0.3,
                     com_tool_m=np.zeros(3), inertia_com_kgm2=np.eye(3) * 1e-3)
    inferred, inf = tool_with_inferred_parts(tool)
    handle, func = inferred.parts
    s_h = inf.axis_coordinate(np.asarray(handle.mesh.vertices))
    s_f = inf.axis_coordinate(np.asarray(func.mesh.vertices))
    lo, hi = inf.handle_interval_m
    assert s_h.max() == pytest.approx(hi, abs=1e-9) and s_f.min() == pytest.approx(hi, abs=1e-9)
    assert hi - lo < 0.25  # the handle is the stick's far end, not all of it
    # the functional part holds the rest of the stick up to the head
    assert np.ptp(s_f) > 0.3 - (hi - lo) - 1e-6

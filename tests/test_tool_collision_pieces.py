"""A tool part far from convex collides as its convex pieces, not as a solid hull
(``sim.world.tool.add_tool_body`` with ``tools.collision.convex_pieces``)."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
import trimesh

from robot_handover.sim.world.tool import ToolBodyParams, add_tool_body, part_of_geom
from robot_handover.tools.collision import coacd_available
from robot_handover.tools.model import ToolModel, ToolPart


def _c_frame() -> trimesh.Trimesh:
    """A C of three 15 mm bars, 120 x 100 mm: its hull is a solid 120 x 100 mm slab."""
    bars = [trimesh.creation.box([0.12, 0.015, 0.015]), trimesh.creation.box([0.12, 0.015, 0.015]),
            trimesh.creation.box([0.015, 0.10, 0.015])]
    bars[0].apply_translation([0.0, 0.0425, 0.0])
    bars[1].apply_translation([0.0, -0.0425, 0.0])
    bars[2].apply_translation([-0.0525, 0.0, 0.0])
    return trimesh.boolean.union(bars) if trimesh.boolean.engines_available else trimesh.util.concatenate(bars)


def _tool(mesh: trimesh.Trimesh) -> ToolModel:
    handle = trimesh.creation.box([0.1, 0.03, 0.03])
    handle.apply_translation([-0.12, 0.0, 0.0])
    return ToolModel(name="c_frame", parts=(ToolPart("handle", handle, role="handle"),
                                            ToolPart("frame", mesh, role="functional")),
                     mass_kg=0.3, com_tool_m=np.zeros(3), inertia_com_kgm2=np.eye(3) * 1e-3, source="/data/c.stl")


@pytest.mark.skipif(not coacd_available(), reason="needs the 'collision' extra (coacd)")
def test_a_c_shaped_part_collides_as_pieces_and_the_mouth_stays_open():
    spec = mujoco.MjSpec()
    add_tool_body(spec, _tool(_c_frame()), ToolBodyParams(p_world_m=(0.0, 0.0, 0.5)))
    m = spec.compile()
    names = [m.geom(g).name for g in range(m.ngeom) if m.geom_contype[g]]
    frame = [n for n in names if part_of_geom(n) == "tool/frame"]
    assert len(frame) >= 2, names
    assert part_of_geom("tool/frame~3") == "tool/frame"
    # A point in the C's mouth (between the bars, away from the back) is inside no piece.
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    p = np.array([0.03, 0.0, 0.5])
    for g in range(m.ngeom):
        if part_of_geom(m.geom(g).name) != "tool/frame":
            continue
        mid = m.geom_dataid[g]
        V = m.mesh_vert[m.mesh_vertadr[mid]:m.mesh_vertadr[mid] + m.mesh_vertnum[mid]].astype(float)
        W = V @ d.geom_xmat[g].reshape(3, 3).T + d.geom_xpos[g]
        inside = trimesh.convex.convex_hull(W).contains([p])[0]
        assert not inside, m.geom(g).name


def test_without_decomposition_the_part_is_one_hull():
    spec = mujoco.MjSpec()
    add_tool_body(spec, _tool(_c_frame()), ToolBodyParams(p_world_m=(0.0, 0.0, 0.5), decompose=False))
    m = spec.compile()
    names = [m.geom(g).name for g in range(m.ngeom) if m.geom_contype[g]]
    assert [n for n in names if part_of_geom(n) == "tool/frame"] == ["tool/frame"]

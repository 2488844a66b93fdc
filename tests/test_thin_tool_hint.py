"""A tool too thin to tell from the table in depth: the perception failure says why."""

import numpy as np
import trimesh

from robot_handover.perception.locator import thin_tool_hint
from robot_handover.tools import get_tool
from robot_handover.tools.model import ToolModel, ToolPart


def _plate(thickness_m: float) -> ToolModel:
    mesh = trimesh.creation.box((0.16, 0.02, thickness_m))
    return ToolModel("plate", (ToolPart("body", mesh, False, "handle"),), mass_kg=0.01,
                     com_tool_m=np.zeros(3), inertia_com_kgm2=np.eye(3) * 1e-6)


def test_a_tool_lower_than_the_depth_test_gets_a_hint_naming_its_height():
    hint = thin_tool_hint(_plate(0.001), 0.004)
    assert "1.0 mm high" in hint and "4 mm" in hint
    # as thick as the depth test's least height: nothing to explain
    assert thin_tool_hint(_plate(0.0045), 0.004) == ""


def test_a_hand_tool_gets_no_hint():
    assert thin_tool_hint(get_tool("screwdriver"), 0.004) == ""

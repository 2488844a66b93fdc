"""A mesh tool lies on the table as it comes to rest, not as its file frame stands it
(``tools.view.adjusted_tool_view`` / ``resting_up``)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from perception_helpers import box_tool
from robot_handover.tools.view import adjusted_tool_view, resting_up


def _extents(tool) -> np.ndarray:
    view, _ = adjusted_tool_view(tool)
    b = np.asarray(view.bounds_m())
    return b[1] - b[0]


def test_a_ruler_standing_on_its_edge_in_its_file_lies_flat():
    """A 165 x 1 x 20 mm strip whose file frame has the 20 mm side up: a mesh tool lies on
    its flat side (1 mm up); the same shape modelled procedurally keeps its frame."""
    ruler = replace(box_tool(0.165, 0.001, 0.020, name="strip"), source="/data/strip.stl")
    ext = _extents(ruler)
    assert ext[0] == pytest.approx(0.165, abs=1e-3)
    assert ext[2] == pytest.approx(0.001, abs=2e-4)
    procedural = box_tool(0.165, 0.001, 0.020, name="strip_p")
    assert _extents(procedural)[2] == pytest.approx(0.020, abs=1e-3)


def test_the_up_direction_of_a_lying_box_is_its_thin_side():
    tool = replace(box_tool(0.20, 0.06, 0.015, name="slab"), source="/data/slab.stl")
    up = resting_up(tool, np.array([1.0, 0.0, 0.0]))
    assert up is not None
    assert abs(up[2]) == pytest.approx(1.0, abs=1e-6)


def test_a_tool_whose_rest_stands_its_axis_up_keeps_the_old_rule():
    """A squat block that rests on its long end (the primary axis up) gets no resting up."""
    tool = replace(box_tool(0.05, 0.2, 0.2, name="squat"), source="/data/squat.stl")
    assert resting_up(tool, np.array([1.0, 0.0, 0.0])) is None

"""The Fig. 4-style panel figure: the receiver's view and one panel per cell."""

import numpy as np

from robot_handover.eval.studies.presentation_figure import R_VIEW_WORLD, presented_panels
from robot_handover.geometry import R_to_quat


def test_receiver_view_axes():
    # The receiver stands at +y looking toward -y: world up is panel up, world -x is panel
    # right, and world +y (toward the receiver) is toward the viewer.
    np.testing.assert_allclose(R_VIEW_WORLD @ [0, 0, 1], [0, 1, 0])
    np.testing.assert_allclose(R_VIEW_WORLD @ [-1, 0, 0], [1, 0, 0])
    np.testing.assert_allclose(R_VIEW_WORLD @ [0, 1, 0], [0, 0, 1])
    assert np.linalg.det(R_VIEW_WORLD) == 1.0


def test_panels_written_only_when_a_presentation_was_measured(tmp_path):
    q = R_to_quat(np.eye(3)).tolist()
    rows = [{"cell": "screwdriver/screw", "tool": "screwdriver", "strategy": s, "success": True, "present_quat": q,
             "in_hand_deg": 3.0} for s in ("task", "typical")]
    rows.append({"cell": "spoon/stir", "tool": "spoon", "strategy": "task", "success": False, "present_quat": [],
                 "in_hand_deg": float("nan")})
    out = presented_panels(rows, tmp_path / "p.png")
    assert out is not None and out.stat().st_size > 5000
    assert presented_panels([dict(r, present_quat=[]) for r in rows], tmp_path / "none.png") is None

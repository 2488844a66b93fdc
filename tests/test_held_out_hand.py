"""The handover goal brought to a held-out hand (``planning.held_out_hand``): the handle over
the seen palm, on its side, and the robot kept clear of that hand, in the cell."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
import trimesh

from robot_handover.eval.scenarios import default_config, run_scenario
from robot_handover.planning.held_out_hand import (
    HELD_OUT_GAP_M,
    handle_point_over_palm,
    handle_radius_m,
    palm_facing,
    seen_hand_spheres,
)
from robot_handover.planning.receiver_hand import FINGER_RADIUS, PALM_HALF_EXTENTS, HandleGeometry, hand_chain_local


def _palm_up_keypoints(p_world: np.ndarray) -> np.ndarray:
    """The model hand flat, palm up (its z along world z), centred at ``p_world``."""
    kp, _ = hand_chain_local(0.0)
    return kp + p_world


def test_the_seen_hand_is_covered_by_spheres() -> None:
    K = _palm_up_keypoints(np.array([0.4, 0.6, 0.95]))
    P, r = seen_hand_spheres(K)
    assert P.shape == (len(r), 3) and np.all(r > 0)
    # every keypoint is a sphere centre, and a point halfway along each finger bone is
    # inside a sphere of the finger's radius
    d = np.linalg.norm(K[:, None, :] - P[None], axis=2).min(axis=1)
    assert d.max() < 1e-12
    mid = 0.5 * (K[6] + K[7])
    assert (np.linalg.norm(P - mid, axis=1) - r).min() < 0.0
    # the palm between wrist and middle MCP is covered by the palm's half thickness
    c = 0.5 * (K[0] + K[9])
    assert (np.linalg.norm(P - c, axis=1) - r).min() <= -PALM_HALF_EXTENTS[2] + FINGER_RADIUS


def test_a_hand_not_tracked_is_refused() -> None:
    K = _palm_up_keypoints(np.zeros(3))
    K[3] = np.nan
    with pytest.raises(ValueError, match="finite"):
        seen_hand_spheres(K)
    with pytest.raises(ValueError, match="21, 3"):
        seen_hand_spheres(K[:20])


def test_the_handle_goes_over_the_palm_on_the_planned_side() -> None:
    p = np.array([0.4, 0.6, 0.95])
    K = _palm_up_keypoints(p)
    centre = K[[0, 1, 5, 9, 13, 17]].mean(axis=0)
    for above in (+1.0, -1.0):
        planned = centre + np.array([0.02, -0.01, above * 0.09])
        n = palm_facing(K, planned)
        assert n @ (planned - centre) > 0 and abs(abs(n[2]) - 1.0) < 1e-9
        target = handle_point_over_palm(K, planned, 0.015)
        assert np.linalg.norm(target - centre) == pytest.approx(PALM_HALF_EXTENTS[2] + 0.015 + HELD_OUT_GAP_M)
        assert np.sign(target[2] - centre[2]) == above


def test_handle_radius_of_a_cylinder() -> None:
    cyl = trimesh.creation.cylinder(radius=0.015, height=0.12, sections=64)
    V = np.asarray(cyl.vertices)
    h = HandleGeometry(V.mean(axis=0), np.array([0.0, 0.0, 1.0]), V)
    assert handle_radius_m(h) == pytest.approx(0.015, abs=1e-6)


def test_hammer_seed_6_meets_the_held_out_palm_without_touching_it() -> None:
    """Hammer, seed 6: the receiver holds the open palm out below the planned handle. The
    goal's move to the hand had put the handle's centre 3 cm along the planned approach from
    the palm centre, the gripper's pad into the palm (840 N at this budget); now the handle
    comes over the palm and the robot never touches the person."""
    cfg = replace(default_config("demo"), tool="hammer", seed=6)
    cfg = replace(cfg, episode=replace(cfg.episode, compute_budget_s=(0.1, 0.5)))
    res = run_scenario(cfg, None, plots=False).result
    assert res.success, res.failure_detail
    assert res.metrics["robot_receiver_contacts"] == 0
    ev = [e for e in res.events if e["event"] == "goal_to_hand"]
    assert len(ev) == 1 and ev[0]["moved"], ev
    assert res.metrics["min_robot_receiver_distance_m"] > 0.0

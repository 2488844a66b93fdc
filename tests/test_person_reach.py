"""The physical person reaches for the handle the way a person does: it takes a handle
presented across its front from its own side, its hand goes round the tool and the giver
instead of through them, and a hand that touches the tool on its way draws back instead of
pushing on. In the cell, default demo seeds 1 and 5 (fixed compute budget) had ended
``dropped`` and ``contact_with_receiver``: the reach knocked the tool out of the pads."""

from __future__ import annotations

import numpy as np
import pytest

from robot_handover.sim.person.grasp_choice import palm_orientation
from robot_handover.sim.person.population import PersonProfile
from robot_handover.sim.person.reach_path import (REACH_CLEARANCE_M, ReachPath, plan_reach,
                                                  remaining_clearance)

P_BODY = np.array([0.5, 0.9, 1.2])
P_GRIP = np.array([0.5, 0.3, 1.0])
UP = np.array([0.0, 0.0, 1.0])


def _profile(side: str) -> PersonProfile:
    return PersonProfile(side=side, palm_roll_rad=0.0)


@pytest.mark.parametrize("side", ["right", "left"])
@pytest.mark.parametrize("axis", [(1.0, 0.0, 0.0), (-1.0, 0.0, 0.0), (0.77, 0.0, -0.64), (-0.77, 0.0, -0.64)])
def test_a_handle_across_the_front_is_taken_from_the_persons_side(side, axis):
    """The pre-grasp pose, 10 cm back along the palm normal, lies nearer the body than the
    grip, and the fingers do not point up (seed 1's screwdriver lay across the person, its
    axis (-0.77, 0, -0.64): the pre-grasp was chosen 10 cm beyond it, on the robot's side)."""
    a = np.asarray(axis) / np.linalg.norm(axis)
    R = palm_orientation(a, P_GRIP, P_BODY, _profile(side), p_world_palm=P_GRIP + np.array([0.0, 0.25, -0.1]))
    z, x = R[:, 2], R[:, 0]
    p_pre = P_GRIP - 0.10 * z
    fwd = (P_GRIP - P_BODY) * np.array([1, 1, 0])
    fwd /= np.linalg.norm(fwd)
    assert (p_pre - P_GRIP) @ fwd <= 1e-9, f"pre-grasp {p_pre} beyond the handle (palm normal {z})"
    assert x @ UP <= 1e-9, f"fingers point up: {x}"
    assert abs(z @ a) < 1e-9 and abs(np.linalg.det(R) - 1.0) < 1e-9


@pytest.mark.parametrize("side", ["right", "left"])
def test_a_handle_pointing_at_the_person_keeps_the_horizontal_palm_from_the_hands_side(side):
    """The rule the default demos run on: the normal horizontal, the palm on the taking
    hand's side of the handle (a right hand from the person's right, world -x here)."""
    a = np.array([0.0, -1.0, -0.3])
    a /= np.linalg.norm(a)
    z = palm_orientation(a, P_GRIP, P_BODY, _profile(side))[:, 2]
    assert abs(z[2]) < 1e-9
    person_right = np.array([-1.0, 0.0, 0.0])  # facing -y
    side_sign = 1.0 if side == "right" else -1.0
    assert side_sign * (-z) @ person_right > 0.99, z


def _rod(p0, p1, n: int = 200) -> np.ndarray:
    return np.linspace(p0, p1, n)


def _pose(p, R=np.eye(3)) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, p
    return T


def test_the_reach_goes_round_a_tool_on_its_straight_path_and_not_round_one_beside_it():
    T0, T1 = _pose([0.0, 0.0, 1.0]), _pose([0.4, 0.0, 1.0])
    rod = _rod([0.2, -0.1, 1.0], [0.2, 0.1, 1.0])  # across the straight line's middle
    path = plan_reach(T0, T1, np.eye(4), rod, 1.0)
    assert path.c_tool is not None and path.clearance_m >= REACH_CLEARANCE_M
    assert remaining_clearance(ReachPath(), T0, T1, np.eye(4), rod, 1.0, 0.0)[0] < 0.015
    beside = rod + np.array([0.0, 0.0, 0.3])
    assert plan_reach(T0, T1, np.eye(4), beside, 1.0).c_tool is None


def test_the_rest_of_a_reach_is_checked_where_the_tool_is_now():
    """A tool the giver moves into the hand's way after the reach began is seen there."""
    T0, T1 = _pose([0.0, 0.0, 1.0]), _pose([0.4, 0.0, 1.0])
    rod = _rod([0.2, -0.1, 1.25], [0.2, 0.1, 1.25])
    path = plan_reach(T0, T1, np.eye(4), rod, 1.0)
    assert path.c_tool is None
    moved = rod - np.array([0.0, 0.0, 0.25])
    assert remaining_clearance(path, T0, T1, np.eye(4), moved, 1.0, 0.3)[0] < 0.015
    assert remaining_clearance(path, T0, T1, np.eye(4), moved, 1.0, 0.9)[0] > 0.05  # passed already


@pytest.mark.slow
@pytest.mark.parametrize("seed", [1, 5])
def test_the_persons_reach_no_longer_knocks_the_tool_out_of_the_pads(seed):
    """Default demo, physical person, fixed compute budget: seed 1 had ended ``dropped``
    (the reach pushed through a screwdriver lying across the person) and seed 5
    ``contact_with_receiver`` (the robot brought the handle into the hand's path and the
    palm pushed it round into the gripper)."""
    pytest.importorskip("gymnasium_robotics", reason="the physical hand needs the 'person' extra")
    from dataclasses import replace

    from robot_handover.eval.scenarios import default_config, run_scenario, with_seed

    cfg = replace(with_seed(default_config("demo"), seed), hand="physical")
    cfg = replace(cfg, episode=replace(cfg.episode, compute_budget_s=(0.1, 0.5)))
    rec = run_scenario(cfg, plots=False).record
    assert rec["success"], (rec["failure"], rec["failure_detail"])


def test_the_givers_wrist_just_beyond_the_butt_keeps_the_hand_on_the_handle():
    """A vertical handle (butt up) with the robot's wrist 5 cm above the butt and its
    fingers on the shaft below: the hand goes on the handle, its little-finger side off
    the wrist (population seed 21 had placed it 18 cm off the handle, in the air, and the
    hand closed on nothing)."""
    from robot_handover.sim.person.grasp_choice import CLEARANCE_M, choose_grasp
    from robot_handover.sim.person.hand_model import HAND_EXTENT_LITTLE_SIDE_M
    from robot_handover.sim.person.handle import SeenHandle

    handle = SeenHandle(np.zeros(3), np.array([0.0, 0.0, -1.0]), -0.05, 0.05, 0.015, 0.06, 0.20)
    T_tool = _pose([0.45, 0.2, 1.0])
    fingers = np.array([[0.45 + dx, 0.2, 1.0 - 0.13] for dx in (-0.02, 0.0, 0.02)])
    wrist = np.array([[0.45 + dx, 0.2, 1.0 + 0.10] for dx in (-0.03, 0.0, 0.03)])
    g = choose_grasp(T_tool, handle, _profile("right"), 1.0, P_BODY, np.concatenate([fingers, wrist]))
    assert handle.t_lo_m <= g.t_along_m <= handle.t_hi_m, g.t_along_m
    assert g.t_along_m >= -0.10 + CLEARANCE_M + HAND_EXTENT_LITTLE_SIDE_M - 1e-9
    # The giver's fingers on the handle itself still bound the free part.
    on_handle = np.array([[0.45, 0.2, 1.0 - 0.02]])
    g2 = choose_grasp(T_tool, handle, _profile("right"), 1.0, P_BODY, np.concatenate([on_handle, wrist]))
    assert g2.free_hi_m == pytest.approx(0.02 - CLEARANCE_M)

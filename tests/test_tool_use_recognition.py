"""Functionality (eq 1 on OPD of skeletons) and augmentation (stick l_T, w_T) of candidate tools."""

import numpy as np
import pytest

from robot_handover.geometry.transforms import R_from_axis_angle, make_T
from robot_handover.planning.tool_use.augmentation import segment_tool
from robot_handover.planning.tool_use.hand_feature import HAND_SKILLS, hand_feature
from robot_handover.planning.tool_use.selection import ToolNeed, assess_candidate
from robot_handover.planning.tool_use.opd import OPDConfig, compute_opd, correlation, match_score, rasterise, skeleton_points
from robot_handover.sim.tool_use.clouds import sample_cloud
from robot_handover.sim.tool_use.tools import SHAPE_FOR_SKILL, e_fork, l_hook, paddle, plate, stick, t_pusher, u_pusher

CFG = OPDConfig()


def _score(tool, skill, seed=0):
    """The selection's own assessment of one presented object (segmentation, skeleton, OPD, eq 1)."""
    rng = np.random.default_rng(seed)
    T = make_T(R_from_axis_angle([0, 0, 1], rng.uniform(-0.5, 0.5)), [0.35, 0.45, 0.0])
    return assess_candidate(sample_cloud(tool, T, rng), ToolNeed(skill, True, 0.0), CFG)


def test_correlation_eq1_bounds():
    a = np.array([0.0, 1.0, 3.0, 1.0])
    assert correlation(a, a) == pytest.approx(1.0)
    assert correlation(a, -a) == pytest.approx(-1.0)
    assert correlation(a, 2 * a + 5) == pytest.approx(1.0)
    assert correlation(a, np.ones(4)) == 0.0


def test_hand_features_from_gripper_meshes():
    # Channel fist is rolled: its width across is the 2F-85's narrow side (75 mm), narrower
    # than the open "U" (outer knuckles ~148 mm apart).
    assert hand_feature("channel").width_m == pytest.approx(0.075, abs=0.005)
    assert hand_feature("push_forward").width_m == pytest.approx(0.148, abs=0.01)
    for s in HAND_SKILLS:
        assert len(hand_feature(s).skeleton_uv) > 20


TOOLS = [
    l_hook("L", 0.35), l_hook("Lm", 0.45, side=1.0), u_pusher("U", 0.35), t_pusher("T", 0.35),
    stick("I", 0.35), paddle("P", 0.35), plate("plate"), e_fork("E", 0.3),
]


@pytest.mark.parametrize("skill", sorted(HAND_SKILLS))
def test_matching_shape_scores_above_threshold_and_above_every_other_shape(skill):
    need = SHAPE_FOR_SKILL[skill]
    scores = {t.name: _score(t, skill)[0] for t in TOOLS}
    shape = {t.name: t.shape for t in TOOLS}
    good = [n for n in scores if shape[n] == need]
    bad = [n for n in scores if shape[n] != need]
    assert all(scores[n].shape_match for n in good), {n: scores[n].d for n in good}
    assert min(scores[n].d for n in good) > max(scores[n].d for n in bad), {n: round(s.d, 2) for n, s in scores.items()}
    # The acceptance of eq 1 itself decides: every other shape (the T bar, the fork, the
    # paddle's flat end, the plate) stays below 1 - epsilon.
    assert not any(scores[n].shape_match for n in bad), {n: round(scores[n].d, 2) for n in bad}


@pytest.mark.parametrize("tool", [stick("s", 0.3), paddle("p", 0.4), l_hook("l", 0.3), u_pusher("u", 0.45)])
def test_stick_length_and_width_from_cloud(tool):
    _, seg = _score(tool, "push_sideways", seed=3)
    # l_T within 2.5 cm of the design (cloud noise 2 mm, 1 cm bins, the head's bar edge);
    # w_T within 1.2 cm (noise spread at both edges).
    assert seg.length_m == pytest.approx(tool.shaft_length_m, abs=0.025)
    assert seg.width_m == pytest.approx(tool.shaft_width_m, abs=0.012)
    assert seg.handle_found
    # The grasp point is the handle's top (post foot at the tool origin, 13 cm high).
    assert seg.p_world_grasp[2] == pytest.approx(0.13, abs=0.01)


@pytest.mark.parametrize("tool", [l_hook("rake_short", 0.12), u_pusher("u_short", 0.12)])
def test_short_tool_stick_found_from_its_handle(tool):
    # A head as long as the stick (16 cm hook on a 12 cm stick) misleads a principal
    # direction (the stick axis then runs along the hook); the stick leaves the handle,
    # which the bearing search uses.
    for seed in range(3):
        rng = np.random.default_rng(seed)
        yaw = rng.uniform(-3.0, 3.0)
        seg = segment_tool(sample_cloud(tool, make_T(R_from_axis_angle([0, 0, 1], yaw), [0.35, 0.45, 0.0]), rng))
        # Axis within 12 degrees of the stick's (a 10 cm stick in a corridor of +-12 mm
        # leaves ~7 degrees of play, the head's near edge pulls a little more; a principal
        # direction is 45-60 degrees off here); l_T within 3.5 cm (1 cm bins, the head's
        # first bin and the handle's foot at the two ends of a short stick).
        assert seg.axis_world[:2] @ [np.cos(yaw), np.sin(yaw)] > np.cos(np.deg2rad(12.0)), seed
        assert seg.length_m == pytest.approx(tool.shaft_length_m, abs=0.035), seed
        assert seg.has_head


def _descriptor(tool, seed=0):
    rng = np.random.default_rng(seed)
    T = make_T(R_from_axis_angle([0, 0, 1], rng.uniform(-0.5, 0.5)), [0.35, 0.45, 0.0])
    seg = segment_tool(sample_cloud(tool, T, rng))
    mask, origin = rasterise(seg.uv_body, CFG.cell_m)
    return compute_opd(skeleton_points(mask, origin, CFG.cell_m), CFG)


def test_head_topology_from_the_tool_geometry():
    # Per half span s (the 98th percentile of |v|, at least min_half_span_m = 0.07 m).
    u = _descriptor(u_pusher("U", 0.35))  # prongs 0.08 m ahead of the bar, s = 0.07 m
    assert u.cage == pytest.approx(0.08 / 0.07, abs=0.25)
    fork = _descriptor(e_fork("E", 0.35))  # the middle prong reaches the distal end
    assert fork.cage < 0.3
    hook = _descriptor(l_hook("L", 0.40))  # 0.16 m hook on one side, s about the hook length
    assert hook.hook == pytest.approx(1.0, abs=0.15) and hook.other_side < 0.1
    t = _descriptor(t_pusher("T", 0.40))  # 0.08 m either side, s = 0.08 m
    assert t.hook < 0.6 and t.other_side > 0.6
    # The hand's own feature has the same topology as its shape class.
    assert hand_feature("push_forward").opd.cage > 1.0 and hand_feature("pull_back").opd.hook > 1.0
    assert hand_feature("pull_back").opd.other_side < 0.1


def test_topology_decides_where_the_grid_alone_is_close():
    # The fork's grid is close to the open hand's, but its middle prong fills the cage.
    ms = match_score(hand_feature("push_forward").opd, _descriptor(e_fork("E", 0.35)), CFG)
    assert ms.penalty > 0.3 and ms.d < ms.d_grid and not ms.match
    # A T's bar fills the side the inverted L leaves free.
    ms = match_score(hand_feature("pull_back").opd, _descriptor(t_pusher("T", 0.40)), CFG)
    assert ms.penalty > 0.3 and not ms.match
    # A matching U-pusher loses nothing.
    ms = match_score(hand_feature("push_forward").opd, _descriptor(u_pusher("U", 0.35)), CFG)
    assert ms.penalty == 0.0 and ms.d == ms.d_grid and ms.match

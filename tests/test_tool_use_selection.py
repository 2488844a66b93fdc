"""Knowing a tool is needed (eq 6), the choice, and the bad inputs."""

import numpy as np
import pytest

from robot_handover.geometry.transforms import R_from_axis_angle, make_T
from robot_handover.planning.tool_use.hand_feature import HAND_SKILLS, hand_feature
from robot_handover.planning.tool_use.reach import cascaded_reach, channel_width_test
from robot_handover.planning.tool_use.selection import ToolNeed, select_tool
from robot_handover.planning.tool_use.skills import quintic, skill_path
from robot_handover.sim.tool_use.clouds import PresentedClouds
from robot_handover.sim.tool_use.kinematics import Q_SEEDS, reach_ik
from robot_handover.sim.tool_use.tools import l_hook, plate, stick, t_pusher, u_pusher


def test_reach_shortfall_zero_inside_and_grows_one_to_one_outside():
    ik = reach_ik()
    R = HAND_SKILLS["push_forward"].R_S_tcp
    inside = cascaded_reach(ik, [[0.7, 0.0, 0.06]], R, Q_SEEDS)
    assert inside.shortfall_m == 0.0 and inside.delta_min_m == 0.0
    a = cascaded_reach(ik, [[1.15, 0.0, 0.06]], R, Q_SEEDS).shortfall_m
    b = cascaded_reach(ik, [[1.35, 0.0, 0.06]], R, Q_SEEDS).shortfall_m
    assert a > 0.005
    # Radially outward the shortfall grows with the distance: 0.2 m more target, ~0.2 m more L.
    assert b - a == pytest.approx(0.2, abs=0.03)


def test_channel_width_eq9():
    w_h = hand_feature("channel").width_m
    assert channel_width_test(w_h, 0.14, 0.01, 0.2).fits
    r = channel_width_test(w_h, 0.06, 0.01, 0.2)
    assert not r.fits and r.delta_min_m == pytest.approx(0.06 - (w_h + 0.02)) and r.depth_shortfall_m == 0.2


def test_via_points_every_5cm_beyond_10cm_and_quintic_ends():
    p = skill_path("push_forward", np.array([0.5, 0, 0]), np.array([0.8, 0, 0]), 0.03, 0.01, 0.06)
    task = p.points[[k == "task" for k in p.kinds]]
    steps = np.linalg.norm(np.diff(np.vstack([p.points[1], task]), axis=0), axis=1)
    assert np.all(steps <= 0.05 + 1e-9) and len(task) >= 6
    short = skill_path("push_forward", np.array([0.5, 0, 0]), np.array([0.58, 0, 0]), 0.03, 0.01, 0.06)
    assert sum(k == "task" for k in short.kinds) == 1
    q0, q1 = np.zeros(6), np.ones(6)
    assert np.allclose(quintic(q0, q1, 1.0, 0.0), q0) and np.allclose(quintic(q0, q1, 1.0, 1.0), q1)
    h = 1e-4  # zero end velocity
    assert np.allclose((quintic(q0, q1, 1.0, h) - q0) / h, 0.0, atol=1e-6)
    with pytest.raises(ValueError, match="goal lies"):
        skill_path("pull_back", np.array([0.5, 0, 0]), np.array([0.8, 0, 0]), 0.03, 0.01, 0.06)


def _clouds(tools, seed=0):
    rng = np.random.default_rng(seed)
    poses = [make_T(R_from_axis_angle([0, 0, 1], rng.uniform(-0.4, 0.4)), [0.35, 0.45, 0]) for _ in tools]
    return PresentedClouds(tools, poses, seed).clouds()


def test_chooses_the_right_tool_and_names_why_none():
    need = ToolNeed("pull_back", True, 0.25, None, 0.25)
    tools = [stick("stick", 0.45), l_hook("rake_short", 0.15), l_hook("rake", 0.40), t_pusher("tee", 0.45), plate("plate")]
    sel = select_tool(need, _clouds(tools))
    assert sel.reason == "tool_chosen" and sel.chosen_name == "rake"
    assert "rake_short" in sel.candidates[1].name and "l_T" in sel.candidates[1].why_not

    assert select_tool(ToolNeed("pull_back", False, 0.0), _clouds(tools)).reason == "no_tool_needed"
    none = select_tool(need, [])
    assert none.reason == "no_candidate" and "no candidate" in none.message
    bad = select_tool(need, _clouds([stick("stick", 0.45), u_pusher("u", 0.45), l_hook("rake_short", 0.15)]))
    assert bad.reason == "all_unsuitable" and bad.chosen is None and "rake_short" in bad.message
    far = select_tool(ToolNeed("pull_back", True, 0.9, None, 0.9), _clouds(tools))
    assert far.reason == "unreachable_with_longest_tool" and "longest" in far.message


def test_channel_needs_a_thin_stick():
    need = ToolNeed("channel", True, 0.15, 0.06, 0.06 - 0.095)
    from robot_handover.sim.tool_use.tools import paddle

    sel = select_tool(need, _clouds([paddle("paddle", 0.4), stick("stick", 0.3), l_hook("rake", 0.4)], seed=2))
    assert sel.chosen_name == "stick"
    assert "w_T" in sel.candidates[0].why_not


def test_tool_holding_shortfall_puts_the_hand_on_the_reach_boundary():
    from robot_handover.planning.tool_use.reach import tool_holding_shortfall
    from robot_handover.robot.description import Q_HOME

    ik = reach_ik()
    R = np.diag([1.0, -1.0, -1.0])  # top-down, hand x (the stick) along world +x
    x_dir = np.array([1.0, 0.0, 0.0])
    near = tool_holding_shortfall(ik, [[0.5, 0.0, 0.0]], R, x_dir, 0.11, [Q_HOME], margin_m=0.04)
    assert near.standoff_m[0] == 0.0 and near.shortfall_m == pytest.approx(0.04)
    far = tool_holding_shortfall(ik, [[1.25, 0.05, 0.0]], R, x_dir, 0.11, [Q_HOME], margin_m=0.04)
    s = far.standoff_m[0]
    assert 0.1 < s < 0.8 and far.shortfall_m == pytest.approx(s + 0.04)

    def ok(x):
        T = np.eye(4)
        T[:3, :3], T[:3, 3] = R, [x, 0.05, 0.11]
        return ik.solve(T, [Q_HOME]).ok

    # Bisection to 5 mm: the hand reaches at the standoff and not 1 cm short of it.
    assert ok(1.25 - s) and not ok(1.25 - s + 0.01)
    # The longest standoff keeps the hand outside the arm's inner limit (~0.12 m).
    assert s < far.max_standoff_m < 1.25 - 0.08 and ok(1.25 - far.max_standoff_m)
    with pytest.raises(ValueError, match="horizontal"):
        tool_holding_shortfall(ik, [[1.0, 0, 0]], R, [0, 0, 1.0], 0.11, [Q_HOME], 0.04)


def test_a_stick_too_long_for_the_arm_is_not_suitable():
    need = ToolNeed("pull_back", True, 0.25, None, 0.25, max_length_m=0.5)
    sel = select_tool(need, _clouds([l_hook("rake_long", 0.7), l_hook("rake", 0.40)]))
    assert sel.chosen_name == "rake"
    assert "L_max" in sel.candidates[0].why_not


def test_seeded_tool_sets_hold_a_sufficient_tool_inside_the_usable_range():
    from robot_handover.sim.tool_use.tools import SHAPE_FOR_SKILL, random_tool_set

    for seed in range(20):
        rng = np.random.default_rng(seed)
        skill = ("pull_back", "push_forward", "push_sideways", "channel")[seed % 4]
        L, L_max = 0.2 + 0.02 * seed, 0.45 + 0.02 * seed
        tools = random_tool_set(rng, skill, L, 6, L_max)
        good = [t for t in tools if t.name == "cand_good"][0]
        short = [t for t in tools if t.name == "cand_short"][0]
        assert good.shape == SHAPE_FOR_SKILL[skill] and L + 0.02 < good.shaft_length_m < L_max - 0.03 + 1e-9
        assert short.shaft_length_m < L - 0.02
    with pytest.raises(ValueError, match="no usable stick length"):
        random_tool_set(np.random.default_rng(0), "pull_back", 0.3, 6, 0.32)


def test_withdrawal_lifts_clear_before_backing_off():
    from robot_handover.planning.tool_use.skills import SkillConfig

    cfg = SkillConfig()
    p = skill_path("channel", np.array([0.5, 0, 0]), np.array([0.75, 0, 0]), 0.03, 0.01, 0.06, cfg)
    end = p.points[max(k for k, kind in enumerate(p.kinds) if kind == "task")]
    w = p.points[[k == "withdraw" for k in p.kinds]]
    assert len(w) == 3
    # Off the object by release_m at task height, straight up by lift_m, then back by backoff_m.
    assert np.allclose(w[0], end - [cfg.release_m, 0, 0])
    assert np.allclose(w[1], w[0] + [0, 0, cfg.lift_m])
    assert np.allclose(w[2], end + [-cfg.backoff_m, 0, cfg.lift_m])


def test_demo_rejects_an_unknown_task():
    from robot_handover.cli.commands.tool_use import run_tool_use_demo

    with pytest.raises(ValueError, match="unknown tool-use task 'push'"):
        run_tool_use_demo("push", 0, None, False, None)

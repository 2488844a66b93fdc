"""The episode record's in-hand adjustment: measured at the first tick the receiver holds the tool."""

from dataclasses import replace
from types import SimpleNamespace

import numpy as np
import pytest

from robot_handover.eval.scenarios import _in_hand_metrics, default_config
from robot_handover.geometry import R_from_axis_angle, R_to_quat
from robot_handover.skills.usage import skill_for
from robot_handover.tools import get_tool


def test_in_hand_adjustment_is_the_rotation_left_when_the_receiver_takes_it():
    tool = get_tool("stubby_screwdriver")
    cfg = default_config("demo")
    cfg = replace(cfg, tool="stubby_screwdriver", episode=replace(cfg.episode, task="screw"))
    R_use = skill_for("screw", tool, None).R_world_tool_candidates[0]
    # Off by 40 deg about world x before the take, by 25 deg when the hand holds it.
    R_before = R_from_axis_angle([1, 0, 0], np.deg2rad(40)) @ R_use
    R_taken = R_from_axis_angle([1, 0, 0], np.deg2rad(25)) @ R_use
    q = np.array([R_to_quat(R_before), R_to_quat(R_taken), R_to_quat(R_use)])
    res = SimpleNamespace(trace={"t": np.array([0.0, 0.002, 0.004]), "tool_quat": q,
                                 "truth_receiver_holds": np.array([0.0, 1.0, 1.0])})
    m = _in_hand_metrics(res, tool, cfg)
    # A tilt about world x is across the screw class's (vertical) axis: no class member
    # absorbs any of it, the full 25 deg remain.
    assert m["in_hand_measured_at_s"] == pytest.approx(0.002)
    assert m["in_hand_adjustment_deg"] == pytest.approx(25.0, abs=0.5)
    # Never held: no measurement; no task: none either.
    res.trace["truth_receiver_holds"] = np.zeros(3)
    assert _in_hand_metrics(res, tool, cfg) == {}
    assert _in_hand_metrics(res, tool, replace(cfg, episode=replace(cfg.episode, task=None))) == {}

"""Task-oriented and safe presentations executed in the MuJoCo cell (papers 000 §II-D/E,
001 §V-B): two whole episodes of the presentation study, measured as the study does."""

from __future__ import annotations

import numpy as np
import pytest

from robot_handover.eval.scenarios import run_scenario
from robot_handover.eval.studies.presentation_study import (
    Cell,
    ContactMonitor,
    PresentationStudyConfig,
    measure,
    scenario_for,
)
from robot_handover.tools import get_tool


def _run(cell: Cell, strategy: str, seed: int = 0):
    cfg = PresentationStudyConfig()
    res = run_scenario(scenario_for(cell, strategy, seed, cfg), None, plots=False, monitor_factory=ContactMonitor).result
    return res, measure(res, cell, get_tool(cell.tool), cfg.turn_end_m)


def test_task_oriented_episode_hands_over_with_the_handle_free():
    cell = Cell("stubby_screwdriver", "push")
    res, m = _run(cell, "task")
    assert res.success, (res.failure, res.failure_detail)
    # the robot's fingers never touched the handle part (cell contacts, every tick)
    assert not m["handle_covered"]
    assert "truth_finger_handle_contacts" in res.trace
    # the receiver holds the tool: the in-hand adjustment is measured, and it is well
    # below the typical handover's (handle horizontal toward the receiver: ~110-165 deg
    # for this tool and task in this cell)
    assert np.isfinite(m["in_hand_deg"]) and m["in_hand_deg"] < 90.0
    assert m["level"] == "II"


def test_safe_episode_keeps_the_hazard_away_on_the_way():
    cell = Cell("stubby_screwdriver", "screw")
    res, m = _run(cell, "safe")
    assert res.success, (res.failure, res.failure_detail)
    assert res.plans["presentation"]["strategy"] == "safe"
    # 001 §V-B: after the turn above the grasp point the hazardous tip stays >= 90 deg from
    # the direction to the receiver's palm at every sampled tick of the transport
    assert m["hazard_min_deg"] >= 90.0
    assert not m["handle_covered"]
    # before the turn the tool lies as the cell placed it, tip toward the receiver's side
    assert m["hazard_start_deg"] < 90.0

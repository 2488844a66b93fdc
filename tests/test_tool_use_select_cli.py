"""``handover select``: the study's own selection over named candidates, for a handover."""

import argparse

import pytest

from robot_handover.cli.commands import select as select_cmd
from robot_handover.sim.tool_use.tools import catalogue


def test_reach_beyond_the_hand_picks_a_rake_long_enough():
    out = select_cmd.select_for_task("reach", distance_m=0.25, objects=["stick", "rake_short", "rake", "u_pusher", "plate"])
    assert out["reason"] == "tool_chosen" and out["chosen"] == "rake"
    by = {c["name"]: c for c in out["candidates"]}
    # The rake's stick (45 cm design, 2 cm hook bar) measured within 2.5 cm, longer than L;
    # the short rake has the shape but not the length; the stick and the U not the shape.
    assert by["rake"]["l_T_m"] == pytest.approx(catalogue()["rake"].shaft_length_m, abs=0.025)
    assert by["rake"]["shape_match"] and by["rake_short"]["shape_match"]
    assert not by["rake_short"]["size_ok"] and "l_T" in by["rake_short"]["why_not"]
    assert not by["stick"]["shape_match"] and not by["u_pusher"]["shape_match"]
    assert all(k in by["rake"] for k in ("d", "d_x", "d_z", "w_T_m"))


def test_every_candidate_too_short_names_the_shortfall():
    out = select_cmd.select_for_task("reach", distance_m=0.9, objects=["rake", "rake_short", "stick"])
    assert out["chosen"] is None and out["reason"] == "unreachable_with_longest_tool"
    assert "L=0.900" in out["message"] and "longest" in out["message"]


def test_bad_input_is_named():
    with pytest.raises(ValueError, match="unknown object"):
        select_cmd.select_for_task("reach", distance_m=0.2, objects=["rake", "spoon"])
    with pytest.raises(ValueError, match="--width"):
        select_cmd.select_for_task("channel", distance_m=0.2)
    with pytest.raises(ValueError, match="--distance must be >= 0"):
        select_cmd.select_for_task("reach", distance_m=-0.1)


def test_parser_lists_the_objects_and_examples():
    parser = argparse.ArgumentParser()
    select_cmd.register(parser.add_subparsers())
    sub = parser._subparsers._group_actions[0].choices["select"]
    text = sub.format_help()
    assert "examples:" in text and all(n in text for n in catalogue())
    args = parser.parse_args(["select", "--task", "channel", "--width", "0.08", "--json"])
    assert args.width == 0.08 and args.distance is None and args.json

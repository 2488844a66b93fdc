"""The failure taxonomy as a type: one name per reason, plain strings where records need them."""

from __future__ import annotations

import json

import pytest

from robot_handover.episode.failures import FAILURES, EpisodeFailure, Failure, failure


def test_every_reason_is_one_member_and_its_name():
    assert FAILURES == tuple(f.value for f in Failure)
    assert len(set(FAILURES)) == len(FAILURES)
    for name in FAILURES:
        assert failure(name) is Failure(name)
        assert Failure(name) == name and str(Failure(name)) == name and f"{Failure(name)}" == name


def test_an_episode_failure_takes_a_member_or_its_name_and_refuses_others():
    e = EpisodeFailure(Failure.DROPPED, "slipped")
    assert e.reason is Failure.DROPPED and e.detail == "slipped" and str(e) == "dropped: slipped"
    assert EpisodeFailure("timeout").reason is Failure.TIMEOUT
    with pytest.raises(ValueError, match="unknown failure reason 'dropped_it'"):
        EpisodeFailure("dropped_it")


def test_a_reason_writes_as_its_plain_name():
    assert json.dumps({"failure": Failure.NO_GESTURE}) == '{"failure": "no_gesture"}'
    assert str({Failure.TIMEOUT: 2}) == "{'timeout': 2}"


def test_a_tool_drawn_out_by_the_receiver_is_not_a_drop():
    from types import SimpleNamespace

    from robot_handover.episode.runner import Episode

    class Monitor:
        def __init__(self, holds):
            self.holds = holds

        def receiver_holds_tool(self):
            return self.holds

    for holds, expected in ((True, Failure.PULLED_OUT), (False, Failure.DROPPED), (None, Failure.DROPPED)):
        exc = Episode._lost_grip(SimpleNamespace(monitor=Monitor(holds)), "during transport")
        assert exc.reason is expected and "during transport" in exc.detail
    assert Episode._lost_grip(SimpleNamespace(monitor=None), "during transport").reason is Failure.DROPPED

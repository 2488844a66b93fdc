"""The gesture vote over tracked frames: a flicker or a dropout does not restart it, a
hand not seen clears it, a hand that does not gesture never reaches it."""

from __future__ import annotations

import numpy as np
import pytest

from robot_handover.errors import ConfigError
from robot_handover.perception.gesture_vote import GestureVote


def feed(vote: GestureVote, frames) -> list[bool]:
    return [vote.update(d, g) for d, g in frames]


def test_three_of_four_frames_show_the_gesture_despite_one_flicker():
    out = feed(GestureVote(3, 4), [(True, True), (True, False), (True, True), (True, True)])
    assert out == [False, False, False, True]


def test_a_dropout_neither_votes_nor_breaks_the_window():
    out = feed(GestureVote(3, 4), [(True, True), (False, False), (True, True), (True, True)])
    assert out[-1] is True


def test_a_hand_not_seen_for_longer_than_the_votes_clears_the_window():
    v = GestureVote(3, 4)
    feed(v, [(True, True), (True, True)] + [(False, False)] * 4)
    assert v.count == 0 and not v.update(True, True)


def test_a_hand_that_does_not_gesture_is_never_read_as_one():
    rng = np.random.default_rng(0)
    v = GestureVote(3, 4)
    # A classifier wrong on 10 % of frames of a hand that does not gesture: 3 of 4 needs 3 errors in 4.
    hits = sum(v.update(True, bool(rng.random() < 0.1)) for _ in range(3000))
    assert hits / 3000 < 0.01


@pytest.mark.parametrize("votes, window", [(0, 4), (4, 3)])
def test_bad_settings_are_refused(votes, window):
    with pytest.raises(ConfigError, match="votes"):
        GestureVote(votes, window)

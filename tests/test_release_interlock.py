"""The release interlock's hand: the robot lets go only to a hand seen holding (fingers
curled), never to an open hand under or against the tool."""

from __future__ import annotations

from types import SimpleNamespace

from robot_handover.episode.carry import Carry
from robot_handover.perception.hand_model import gesture_keypoints
from robot_handover.signals import HandObservation


def _episode(keypoints, t_seen: float = 1.0, t_now: float = 1.05):
    hand = HandObservation(t_seen, keypoints, True)
    return SimpleNamespace(_last_valid_hand=hand, _t_palm_seen=t_seen, cell=SimpleNamespace(time=lambda: t_now))


def test_a_holding_hand_passes_and_an_open_one_does_not() -> None:
    assert Carry._hand_wraps(_episode(gesture_keypoints("fist")))
    assert Carry._hand_wraps(_episode(gesture_keypoints("pointing")))  # the index along the handle
    assert not Carry._hand_wraps(_episode(gesture_keypoints("open_palm")))


def test_a_stale_or_missing_frame_never_passes() -> None:
    assert not Carry._hand_wraps(_episode(gesture_keypoints("fist"), t_seen=1.0, t_now=1.3))
    ep = _episode(gesture_keypoints("fist"))
    ep._last_valid_hand = None
    assert not Carry._hand_wraps(ep)

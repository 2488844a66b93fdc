"""A gesture read from a stream of tracked frames: a vote over the last few detections.

The per-frame classifier (:func:`robot_handover.perception.hand.classify_gesture`) flickers
on keypoint noise: with the simulated tracker's 5 mm noise one open-palm frame in ~8 reads
as "unknown", so a rule of N *consecutive* frames restarts often and, with 5 % dropouts
breaking runs too, had added 0.1-0.2 s to the gesture start (measured in the cell). Here the
gesture counts once it shows on ``votes`` of the last ``window`` frames with a detection;
frames without one do not vote, and more than ``votes`` of them in a row clear the window
(the hand is then not being seen).
"""

from __future__ import annotations

from collections import deque

from robot_handover.errors import ConfigError


class GestureVote:
    """Votes of one gesture over a sliding window of tracked frames."""

    def __init__(self, votes: int = 3, window: int = 4) -> None:
        if int(votes) < 1 or int(window) < int(votes):
            raise ConfigError(f"GestureVote needs 1 <= votes ({votes!r}) <= window ({window!r})")
        self.votes, self.window = int(votes), int(window)
        self._seen: deque[bool] = deque(maxlen=self.window)
        self._gap = 0

    def update(self, detected: bool, shows_gesture: bool) -> bool:
        """Add one frame: ``detected`` whether the tracker found the hand, ``shows_gesture``
        whether the classifier read the gesture on it. Returns :attr:`shown`."""
        if not detected:
            self._gap += 1
            if self._gap > self.votes:
                self._seen.clear()
            return self.shown
        self._gap = 0
        self._seen.append(bool(shows_gesture))
        return self.shown

    @property
    def count(self) -> int:
        """Frames of the window that showed the gesture."""
        return sum(self._seen)

    @property
    def shown(self) -> bool:
        """The gesture shows on at least ``votes`` of the window's frames."""
        return self.count >= self.votes

    def clear(self) -> None:
        self._seen.clear()
        self._gap = 0

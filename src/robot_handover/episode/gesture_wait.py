"""The episode's wait for the receiver's open palm (001 §V-A: the handover starts on the
person's gesture), holding the lifted tool turned into its delivery orientation: the
:class:`GestureWait` part of :class:`robot_handover.episode.runner.Episode`."""

from __future__ import annotations

from collections import deque

import numpy as np
from numpy.typing import NDArray

from robot_handover.episode.failures import EpisodeFailure, Failure
from robot_handover.signals import Wrench

Array = NDArray[np.float64]


class GestureWait:
    """The wait for the gesture (methods of :class:`~robot_handover.episode.runner.Episode`,
    which holds the state they use)."""

    def _wait_gesture(self) -> None:
        """Turn the tool into its delivery orientation (001 §V-B) and hold it until the
        tracked hand shows the open palm on ``gesture_frames`` consecutive frames (001
        §V-A); ``no_gesture`` after the timeout, the tool still held (fail safe)."""
        cfg = self.config
        self._begin("gesture")
        turned_before = self._turned
        self._turn()
        t_end = self.cell.time() + cfg.gesture_timeout_s
        n_still = max(1, int(round(0.1 / self.cell.control_dt)))
        forces: deque[Array] = deque(maxlen=n_still)  # the last 0.1 s: the still tare at the gesture
        if turned_before and self._lifted_wrench is not None:
            # The arm has not moved since the lift check averaged the wrist at rest (0.1 s,
            # just before): that average is the still tare; a gesture already shown starts
            # the carry at once instead of after another 0.1 s.
            forces.extend([self._lifted_wrench.force] * n_still)
        while self.cell.time() < t_end:
            self._tick()
            w = self.cell.wrist_wrench()
            forces.append(w.force)
            if self.tare_empty is not None:
                self._check_wrist(float(self.tare_empty.force[2] - w.force[2]), self.hand)
            seen = self._t_palm_seen is not None and self.cell.time() - self._t_palm_seen <= 0.1
            if self._gesture.shown and len(forces) >= n_still and seen:
                # Frames counted since the lift (the robot watched while it lifted and
                # turned); the still tare needs 0.1 s at rest after the motion.
                self._gesture_seen_t = self.cell.time()
                self._palm_at_gesture = self._p_palm_seen.copy()
                self.tare_still = Wrench(self.cell.time(), np.mean(forces, axis=0), np.zeros(3))
                self._event("gesture_detected", frames=self._gesture.count)
                return
            if not self._held():
                raise self._lost_grip("while waiting for the gesture")
        raise EpisodeFailure(Failure.NO_GESTURE, f"the receiver did not show an open palm within {cfg.gesture_timeout_s:.0f} s; "
                                           "holding the tool")

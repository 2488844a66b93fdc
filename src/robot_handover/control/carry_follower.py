"""The carry's follower: the commanded TCP position that tracks the transport's desired
one under a speed cap (the speed-and-separation rule near the person) and an acceleration
bound.

Why a follower: a transport that stops at once (its hold when the hand is lost) or a speed
cap that drops as the hand comes near would otherwise change the TCP's velocity in one
tick, and the gripper's and tool's ~1.5 kg would put 50-110 N on the wrist for that tick
(measured in the cell).

The law, per control period ``dt`` [s], with ``p`` the follower's position, ``v`` its
velocity, ``p_d``, ``v_d`` the transport's desired position and velocity [m, m/s]:

* the point to brake toward is where the desired motion would stop under the same
  acceleration bound ``a``: ``p_stop = p_d + v_d |v_d| / (2 a)``;
* the speed toward it is the largest that can still stop there,
  ``v_allow = min(v_cap, sqrt(2 a |p_stop - p|), |p_stop - p| / dt)``;
* the velocity changes toward that by at most ``a dt``;
* unless the desired motion itself turns back (``v_d`` against the follower's last
  direction of motion), the follower does not: one that braked past a held target stops
  there and waits for the resumed target to come level.

Without the look-ahead (``p_stop = p_d``, as this follower first was) it lags a moving
target by ``v^2 / (2 a)``: 0.1 m at 0.7 m/s, which had added ~0.3 s to every carry. With it,
a target moving at a steady speed is tracked with the transport's own speed, and a sudden
hold stops the follower within ``v^2 / (2 a)`` of where it was, as before.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

Array = NDArray[np.float64]


class CarryFollower:
    """Rate- and speed-limited tracking of a moving desired TCP position.

    Args:
        accel_m_s2: the acceleration bound ``a`` [m/s^2], > 0.
    """

    def __init__(self, accel_m_s2: float) -> None:
        if not (math.isfinite(accel_m_s2) and accel_m_s2 > 0.0):
            raise ValueError(f"accel_m_s2 must be a positive finite acceleration [m/s^2], got {accel_m_s2!r}")
        self.accel_m_s2 = float(accel_m_s2)
        self.v = np.zeros(3)
        self._u: Array | None = None  # the direction of the last motion

    def reset(self) -> None:
        """At rest, no direction of motion."""
        self.v = np.zeros(3)
        self._u = None

    def step(self, p: ArrayLike, p_desired: ArrayLike, v_desired: ArrayLike, v_cap_m_s: float, dt: float) -> Array:
        """The next commanded position (3,) [m] from the current one ``p`` (3,) [m], toward
        ``p_desired`` (3,) [m] moving at ``v_desired`` (3,) [m/s], no faster than
        ``v_cap_m_s`` [m/s], over ``dt`` [s]."""
        p = np.asarray(p, float)
        v_d = np.asarray(v_desired, float)
        a = self.accel_m_s2
        speed_d = float(np.linalg.norm(v_d))
        gap = np.asarray(p_desired, float) + v_d * (speed_d / (2.0 * a)) - p
        dist = float(np.linalg.norm(gap))
        v_allow = min(max(v_cap_m_s, 0.0), math.sqrt(2.0 * a * dist), dist / dt)
        v_goal = gap * (v_allow / dist) if dist > 1e-12 else np.zeros(3)
        speed = float(np.linalg.norm(self.v))
        if speed > 1e-9:
            self._u = self.v / speed
        if self._u is not None and float(np.dot(v_d, self._u)) >= 0.0:
            # A target held, or one resuming behind a follower that braked past it: do not
            # turn back (the desired motion itself reversing is followed).
            back = float(np.dot(v_goal, self._u))
            if back < 0.0:
                v_goal = v_goal - back * self._u
        dv = v_goal - self.v
        n_dv = float(np.linalg.norm(dv))
        if n_dv > a * dt:
            dv *= a * dt / n_dv
        self.v = self.v + dv
        return p + self.v * dt

    def scale(self, factor: float) -> None:
        """Scale the velocity by ``factor`` (the joints could not keep up: the carry slows)."""
        self.v = self.v * float(factor)

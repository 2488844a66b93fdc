"""A check of the wrist force sensor against the tool's measured weight while the robot
carries the tool alone.

A strain-gauge wrist sensor's bias drifts (temperature, creep): the reading moves while
the load does not. 003's release reads the load as the tare-relative wrist force, so a
downward drift reads as a heavier tool - the load never falls to the slight pull and the
robot keeps its grip until the receiver draws the tool out of it - and an upward drift as
the load leaving, a release cue with nobody holding. Not in 003, which assumed a sensor
that was right.

The check: after the lift the robot knows what the tool weighs on its wrist (``W``, the
load measured at rest against the empty gripper's reading, which the lift check accepts).
While it holds the tool at rest and on ticks of steady motion in the carry (the arm's own
dynamics out of the reading), with the receiver's tracked hand far from the tool (nobody
can be carrying part of it), the load must stay at ``W``. The median over the last
``window_s`` of such ticks departing from ``W`` by more than the tolerance, for
``persist_s`` on end, is a drift. ``W`` is measured, not the model's mass: a tool whose
mass is only estimated (a bare scan's hull) does not read as a drift.

A drift found is a sensor fault: the episode stops the arm where it is, the tool held
(``sensor_fault``), before the receiver's hand comes near. Neither alternative holds up:

* compensating the drift by its rate, fitted to the checked ticks, was measured on the
  cell's screwdriver and hammer (2 N/s, 16 episodes, before the cell's wrist read the
  integrated motion, ``sim.wrist_sensor``): the fitted rate ranged 1.3-2.9 N/s even with
  three standard errors taken off, and 4 of the 16 let go before the receiver held the
  tool, one with nobody holding it;
* the arm's joint torque (003 eq 2) needs its tare at the transfer's pose with the robot
  alone holding the tool, and a receiver who takes part of the tool in the carry (usual
  with the reactive transport) leaves no such moment: measured, its tare then took the
  receiver's share for the tool's weight and never let go.

The tolerance is ``max(tolerance_n, tolerance_share W)``: 0.3 N for the 0.65-0.96 N
sticks and screwdriver, 0.7 N for the 4.7 N hammer. Fault-free, the median departed by
at most 0.08 N (the screwdriver, default seeds 0-9; a bare-mesh stick, seeds 0-2) and
0.29 N (the hammer, seeds 0-5), fixed compute budget: the steady ticks still carry the
arm's dynamics up to 0.5 m/s^2 (the gripper's ~1 kg: ~0.5 N a tick), which the median
mostly cancels. A 2 N/s drift crosses the tolerance 0.15 s (1 N tool) to 0.35 s (the
hammer) after it starts, found 0.3 s later (the window's lag and ``persist_s``).
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from robot_handover.errors import ConfigError


@dataclass(frozen=True)
class WristDriftConfig:
    """Attributes:
        tolerance_n: least departure from ``W`` that counts [N].
        tolerance_share: ... or this share of ``W``, whichever is larger.
        window_s: the median runs over the steady ticks of the last ``window_s`` [s] (a knock
            or a push lasts 50-100 ms and moves the median by little).
        persist_s: how long the median must stay out of tolerance [s].
        min_samples: least number of ticks in the window before the median counts.
    """

    tolerance_n: float = 0.3
    tolerance_share: float = 0.15
    window_s: float = 0.3
    persist_s: float = 0.15
    min_samples: int = 10

    def __post_init__(self) -> None:
        for name in ("tolerance_n", "window_s"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ConfigError(f"WristDriftConfig.{name}={v!r} must be a positive number")
        for name in ("tolerance_share", "persist_s"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0):
                raise ConfigError(f"WristDriftConfig.{name}={v!r} must be a number >= 0")
        if int(self.min_samples) < 1:
            raise ConfigError(f"WristDriftConfig.min_samples={self.min_samples!r} must be >= 1")


class WristDriftMonitor:
    """The check of the module docstring for one carry.

    Args:
        config: the tolerances.
        weight_n: ``W`` [N], the load measured at rest after the lift.
    """

    def __init__(self, config: WristDriftConfig, weight_n: float) -> None:
        if not math.isfinite(weight_n):
            raise ConfigError(f"weight_n={weight_n!r} must be a finite load in N")
        self.config = config
        self.weight_n = float(weight_n)
        self.tolerance_n = max(config.tolerance_n, config.tolerance_share * abs(self.weight_n))
        self._samples: deque[tuple[float, float]] = deque()
        self._t_out_since: float | None = None
        #: The largest |median - W| seen [N] (a record's margin to the tolerance).
        self.max_departure_n = 0.0
        #: When the drift was found [s], or None.
        self.t_drift: float | None = None
        #: The median's departure from ``W`` then [N].
        self.departure_n = 0.0

    @property
    def drifted(self) -> bool:
        return self.t_drift is not None

    def update(self, t: float, load_n: float) -> bool:
        """One steady tick with the receiver away: ``load_n`` [N] at ``t`` [s]. Returns
        :attr:`drifted` (latched: once found, the sensor stays distrusted)."""
        if self.drifted:
            return True
        if not math.isfinite(load_n):
            return False  # a non-finite reading is the load estimators' fault, not a drift
        c, s = self.config, self._samples
        s.append((float(t), float(load_n)))
        while s and t - s[0][0] > c.window_s:
            s.popleft()
        if len(s) < c.min_samples:
            return False
        departure = float(np.median([v for _, v in s])) - self.weight_n
        self.max_departure_n = max(self.max_departure_n, abs(departure))
        if abs(departure) <= self.tolerance_n:
            self._t_out_since = None
            return False
        if self._t_out_since is None:
            self._t_out_since = t
        if t - self._t_out_since >= c.persist_s - 1e-9:
            self.t_drift, self.departure_n = float(t), departure
        return self.drifted

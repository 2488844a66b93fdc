"""An injected bump: a short external knock on the tool while the robot presents it.

Paper 003's release holds the grip while the object accelerates hard, so that a
collision with the object is not taken for the receiver's pull (§III-B, Fig. 4). The
cell can inject such a collision: with :class:`KnockConfig` ``peak_force_n > 0``, a force
is applied at the tool's centre of mass, half-sine in time over ``duration_s``, once,
``delay_s`` after the robot first holds the tool presented to the receiver and at rest.
The delay and the direction are drawn per seed from a generator of their own, so a cell
with a knock draws everything else (tool pose, receiver) as the same seed without one.

The robot is not told: it meets the knock only through its own sensors (wrist force,
joint positions). The cell reports it as ground truth (``SimCell.truth_knock_force_n``)
for the instrument that judges the release (``eval.transfer_metrics.released_on_bump``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]

#: Second word of the knock's seed sequence ``[seed, KNOCK_STREAM]``: its draws never
#: shift those of the cell's own generator.
KNOCK_STREAM = 0x6B6E6F63


@dataclass(frozen=True)
class KnockConfig:
    """The knock on the tool.

    Attributes:
        peak_force_n: peak of the half-sine force [N]; 0 (the default): no knock. A few
            tens of newtons over ~50 ms is a knock of the hand against the object, short of
            pulling it out of the robot's grip.
        duration_s: the knock's duration [s].
        delay_s: (min, max) from the moment the robot first holds the tool presented (the
            cell's ``truth_presenting``) and at rest to the knock's start [s], drawn per seed.
        direction: the knock's nominal direction (3,), world frame (normalised here). Up by
            default: the direction in which a load-following release reads the knock as
            the receiver's pull.
        spread_deg: the direction is drawn per seed uniformly (in solid angle) within this
            cone about ``direction`` [deg]; 0: exactly ``direction``.
        rest_speed_m_s: the tool counts as at rest below this speed [m/s].
    """

    peak_force_n: float = 0.0
    duration_s: float = 0.05
    delay_s: tuple[float, float] = (0.25, 0.45)
    direction: tuple[float, float, float] = (0.0, 0.0, 1.0)
    spread_deg: float = 30.0
    rest_speed_m_s: float = 0.01

    def __post_init__(self) -> None:
        if not (math.isfinite(self.peak_force_n) and self.peak_force_n >= 0):
            raise ValueError(f"KnockConfig.peak_force_n={self.peak_force_n!r} must be a force >= 0 N (0: no knock)")
        if not (math.isfinite(self.duration_s) and self.duration_s > 0):
            raise ValueError(f"KnockConfig.duration_s={self.duration_s!r} must be > 0 s")
        lo, hi = (float(v) for v in self.delay_s)
        if not (math.isfinite(lo) and math.isfinite(hi) and 0 <= lo <= hi):
            raise ValueError(f"KnockConfig.delay_s={self.delay_s!r} must be (min, max) with 0 <= min <= max [s]")
        d = np.asarray(self.direction, float)
        if d.shape != (3,) or not np.all(np.isfinite(d)) or float(np.linalg.norm(d)) < 1e-9:
            raise ValueError(f"KnockConfig.direction={self.direction!r} must be a non-zero 3-vector")
        if not (math.isfinite(self.spread_deg) and 0 <= self.spread_deg <= 180):
            raise ValueError(f"KnockConfig.spread_deg={self.spread_deg!r} must lie in [0, 180] deg")
        if not (math.isfinite(self.rest_speed_m_s) and self.rest_speed_m_s > 0):
            raise ValueError(f"KnockConfig.rest_speed_m_s={self.rest_speed_m_s!r} must be > 0 m/s")

    @property
    def enabled(self) -> bool:
        return self.peak_force_n > 0

    @property
    def impulse_n_s(self) -> float:
        """The knock's impulse [N s]: a half-sine of peak F over T carries 2 F T / pi."""
        return 2.0 * self.peak_force_n * self.duration_s / math.pi


def direction_in_cone(axis: Array, spread_rad: float, rng: np.random.Generator) -> Array:
    """A unit vector (3,) drawn uniformly in solid angle within ``spread_rad`` [rad] of ``axis``."""
    a = np.asarray(axis, float) / float(np.linalg.norm(axis))
    cos_t = 1.0 - rng.uniform() * (1.0 - math.cos(spread_rad))
    phi = rng.uniform(0.0, 2.0 * math.pi)
    helper = np.array([1.0, 0.0, 0.0]) if abs(a[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    u = np.cross(a, helper)
    u /= float(np.linalg.norm(u))
    v = np.cross(a, u)
    sin_t = math.sqrt(max(0.0, 1.0 - cos_t * cos_t))
    return cos_t * a + sin_t * (math.cos(phi) * u + math.sin(phi) * v)


class Knock:
    """One episode's knock: waits for the tool presented at rest, then knocks once.

    States (:attr:`state`): ``"waiting"`` for the tool presented at rest; ``"armed"``
    (:attr:`t_start` set); ``"knocking"``; ``"done"``; ``"skipped"`` (the robot no longer
    held the tool when the knock was due).

    Args:
        config: the knock (``peak_force_n > 0``).
        seed: the episode's seed; the draws use ``[seed, KNOCK_STREAM]``.
    """

    def __init__(self, config: KnockConfig, seed: int) -> None:
        if not config.enabled:
            raise ValueError(f"Knock needs KnockConfig.peak_force_n > 0, got {config.peak_force_n!r}")
        rng = np.random.default_rng([int(seed), KNOCK_STREAM])
        self.config = config
        self.delay_s = float(rng.uniform(*config.delay_s))
        self.direction = direction_in_cone(np.asarray(config.direction, float), math.radians(config.spread_deg), rng)
        self.state = "waiting"
        self.t_rest: float | None = None
        self.t_start: float | None = None

    def at_rest(self, t: float) -> None:
        """The robot holds the tool presented and at rest at ``t`` [s]: the knock is due
        ``delay_s`` later (only the first call counts)."""
        if self.state == "waiting":
            self.t_rest, self.t_start, self.state = float(t), float(t) + self.delay_s, "armed"

    def due(self, t: float) -> bool:
        """The armed knock's start time has come at ``t`` [s]."""
        return self.state == "armed" and t + 1e-12 >= self.t_start

    def start(self, robot_holds: bool) -> None:
        """Begin the due knock, or skip it when the robot no longer holds the tool."""
        if self.state == "armed":
            self.state = "knocking" if robot_holds else "skipped"

    def force_world_n(self, t: float) -> Array:
        """The knock's force on the tool (3,) [N], world frame, at ``t`` [s]."""
        if self.state != "knocking":
            return np.zeros(3)
        s = (t - self.t_start) / self.config.duration_s
        if s >= 1.0:
            self.state = "done"
            return np.zeros(3)
        return self.config.peak_force_n * math.sin(math.pi * max(s, 0.0)) * self.direction

    def summary(self) -> dict:
        """What the knock did, for the episode's metrics."""
        out: dict = {"knock_state": self.state, "knock_peak_force_n": self.config.peak_force_n,
                     "knock_duration_s": self.config.duration_s, "knock_impulse_n_s": self.config.impulse_n_s,
                     "knock_direction": [float(v) for v in self.direction]}
        if self.t_start is not None:
            out["knock_start_s"] = self.t_start
        return out

"""How hard the 2F-85 must squeeze to hold a tool at a grasp, and how hard it can.

A parallel gripper holds a tool by two soft-finger contacts. Each pad resists a sliding
force up to ``mu N`` and a twist about the closing axis up to ``mu_t N`` (``mu_t`` [m], the
pad's torsional friction: the rubber patch's effective radius). With the limit surface of a
soft finger approximated by an ellipse, ``(f_t / (mu N))^2 + (tau / (mu_t N))^2 <= 1``, and
each of the two pads carrying half of the weight ``W`` [N] and half of its moment ``W r``
about the closing axis, the least squeeze is

    N_min = (W / 2) sqrt((1 / mu)^2 + (r / mu_t)^2),        N_hold = SF N_min,

with ``r`` [m] the distance of the tool's centre of mass from the closing axis (its
gravity lever in the worst orientation the tool passes through while lifted, turned and
carried) and ``SF`` a margin for the motion's accelerations (Howe & Cutkosky 1996 for the
soft-finger limit surface; SF = 2 as in the release's ``GripForceReleaseConfig``).

A tool grasped far from its centre of mass needs far more than its weight: the Workshop
pliers (6.2 N) held at their jaws 116 mm from it need ~144 N, where the gripper's default
force (44 N in the cell) let them turn out of the pads during the lift.

What the gripper can give (``max_squeeze_n``): the 2F-85's datasheet force range ends at
235 N; the Menagerie model's position servo (force ``0.314 u - 100 L - 10 dL/dt`` on its
tendon, clipped to the force range) gives less near its closed end, where ``L`` is large.
``SQUEEZE_CEILING_TABLE`` is that ceiling, measured in the cell's model on a fixed box
between the pads (``tests/test_grasp_hold.py`` measures it again).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from robot_handover.errors import ConfigError

#: (width between the pads [m], the most squeeze the cell's 2F-85 gives there [N]):
#: measured on a fixed 22 x w x 12 mm box, force range opened until the squeeze stops rising.
SQUEEZE_CEILING_TABLE: tuple[tuple[float, float], ...] = ((0.006, 50.0), (0.014, 103.0), (0.026, 187.0),
                                                          (0.040, 235.0))
#: Robotiq 2F-85 datasheet: grip force 20-235 N.
DATASHEET_MAX_SQUEEZE_N = 235.0
#: Gravity [m/s^2].
G = 9.81


@dataclass(frozen=True)
class HoldConfig:
    """Attributes:
        sliding_friction: pads' sliding friction on a tool (the lower of the 2F-85 model's
            two pad boxes, 0.6; ``robot.description.PAD_SLIDING_FRICTION``).
        torsional_friction_m: pads' torsional friction [m] (0.005 m,
            ``robot.description.PAD_TORSIONAL_FRICTION_M``).
        safety_factor: margin on the least squeeze [-].
        ceiling_table: (width [m], most squeeze [N]) pairs, see ``SQUEEZE_CEILING_TABLE``.
        max_squeeze_n: the gripper's rated largest squeeze [N].
    """

    sliding_friction: float = 0.6
    torsional_friction_m: float = 0.005
    safety_factor: float = 2.0
    ceiling_table: tuple[tuple[float, float], ...] = SQUEEZE_CEILING_TABLE
    max_squeeze_n: float = DATASHEET_MAX_SQUEEZE_N

    def __post_init__(self) -> None:
        for name in ("sliding_friction", "torsional_friction_m", "safety_factor", "max_squeeze_n"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ConfigError(f"HoldConfig.{name}={v!r} must be a finite value > 0")

    def max_squeeze_n_at(self, width_m: float) -> float:
        """The most squeeze [N] the gripper gives on a part ``width_m`` [m] wide."""
        w, f = np.asarray(self.ceiling_table, float).T
        return float(min(np.interp(width_m, w, f), self.max_squeeze_n))


def moment_arm_m(T_tool_tcp: ArrayLike, com_tool_m: ArrayLike) -> float:
    """Distance [m] of the centre of mass from the pads' closing axis (the TCP's y axis
    through the TCP), for the TCP pose ``T_tool_tcp`` (4, 4) and the COM (3,), tool frame:
    the weight's largest lever about that axis over the orientations the tool passes."""
    T = np.asarray(T_tool_tcp, float)
    r = np.asarray(com_tool_m, float) - T[:3, 3]
    y = T[:3, 1] / np.linalg.norm(T[:3, 1])
    return float(np.linalg.norm(r - np.dot(r, y) * y))


def hold_squeeze_n(weight_n: float, lever_m: float, config: HoldConfig = HoldConfig()) -> float:
    """``SF (W / 2) sqrt((1 / mu)^2 + (r / mu_t)^2)`` [N]: the squeeze that holds a tool of
    weight ``weight_n`` [N] whose centre of mass lies ``lever_m`` [m] from the closing axis."""
    if not (math.isfinite(weight_n) and weight_n >= 0):
        raise ConfigError(f"weight_n={weight_n!r} must be a finite weight >= 0 N")
    if not (math.isfinite(lever_m) and lever_m >= 0):
        raise ConfigError(f"lever_m={lever_m!r} must be a finite distance >= 0 m")
    c = config
    return c.safety_factor * 0.5 * weight_n * math.hypot(1.0 / c.sliding_friction, lever_m / c.torsional_friction_m)


@dataclass(frozen=True)
class HoldNeed:
    """A grasp's hold: the weight's lever about the closing axis [m], the squeeze that holds
    the tool there [N] and the most the gripper gives at the grasp's width [N]."""

    lever_m: float
    needed_n: float
    most_n: float

    @property
    def holds(self) -> bool:
        return self.needed_n <= self.most_n


def hold_need(mass_kg: float, com_tool_m: ArrayLike, T_tool_tcp: ArrayLike, width_m: float,
              config: HoldConfig = HoldConfig()) -> HoldNeed:
    """:class:`HoldNeed` of a tool of ``mass_kg`` [kg] with its centre of mass ``com_tool_m``
    (3,) held with the TCP at ``T_tool_tcp`` (4, 4) on a part ``width_m`` [m] wide."""
    lever = moment_arm_m(T_tool_tcp, com_tool_m)
    return HoldNeed(lever, hold_squeeze_n(mass_kg * G, lever, config), config.max_squeeze_n_at(width_m))

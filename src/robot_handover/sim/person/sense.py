"""What the person senses each tick and what it commands its arm and hand to do."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from robot_handover.sim.person.load import HandLoad

Array = NDArray[np.float64]

#: Grip effort (share of the fingers' strength) while closing on the handle: light enough
#: that the fingers' first touch moves the compliant hand rather than the offered tool (a
#: giver releasing on half the tool's weight, 0.5 N for a screwdriver, sensed for 50 ms,
#: would otherwise let go before the hand has wrapped: 3 of 20 default demos dropped the tool
#: at 0.02). During the take the grip follows the load (``behaviour.GRIP_*``); this is its floor.
CLOSE_EFFORT = 0.01


@dataclass(frozen=True)
class PersonSense:
    """What the person senses at time ``t``.

    Attributes:
        T_world_tool: the tool's pose (4, 4) (seen). presenting: the giver holds the tool
            lifted within reach. giver_holding: the giver's fingers hold the tool.
        P_world_giver: points (N, 3) [m] of the giver's hand and arm near the tool (seen),
            or None when not refreshed this tick. T_world_palm: own palm pose (4, 4).
        load: what the hand's contacts carry (felt). tool_lifted: the giver holds the tool
            lifted off the table (seen), anywhere.
    """

    t: float
    T_world_tool: Array
    presenting: bool
    giver_holding: bool
    P_world_giver: Array | None
    T_world_palm: Array
    load: HandLoad
    tool_lifted: bool = False


@dataclass(frozen=True)
class PersonCommand:
    """The wrist's target pose (4, 4) (the arm's mocap), the grasp synergy in [0, 1] and
    the grip effort in [0, 1] (share of the fingers' strength)."""

    T_world_palm_target: Array
    closure: float
    effort: float = CLOSE_EFFORT

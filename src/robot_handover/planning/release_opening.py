"""How the gripper opens at the release without swinging a finger into the receiver's hand.

A parallel gripper opens symmetrically about its TCP: each pad moves half the opening gained
along the closing axis (the TCP's y axis). When the handle the receiver holds runs out
along the closing axis past one pad (the along-axis grasp of a spoon's bowl: the handle
leaves the bowl under the finger on the neck's side), that finger and its links move along
the handle straight toward the receiver's hand, which took the handle 8 mm short of them
(``receiver_hand.PALM_CLEAR_OF_GRIPPER_M``): the 2F-85 opening from 48 to 85 mm moves them
18.5 mm.

The rule: in that case the TCP moves along the closing axis away from the hand by half the
opening gained (beyond the first ``RELEASE_FREE_M``, over which both pads leave the tool)
while the gripper opens, so that the finger on the hand's side stays where it was, 1 mm off
the tool, and only the far finger moves (off the tool's far end, where there is nothing). The
episode follows the measured opening (``release_shift``'s ``width_now_m``); the
presentation planner checks the open gripper at the shifted pose and starts the retreat
from there, so both see the same motion. Grasps across the handle are unaffected (their
closing axis is across the handle, and the hand lies along it).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]

#: Least cosine between the handle's axis and the closing axis for the shift [-] (45 deg).
ALONG_CLOSING_AXIS_COS = float(np.cos(np.radians(45.0)))


def release_shift_direction(T_world_tcp: Array, p_world_palm: Array, d_world_handle: Array,
                            width_at_release_m: float) -> Array:
    """Unit direction (3,) in which the TCP moves while the gripper opens, or zeros (3,)
    when it stays: ``-sign(s) y`` where ``y`` is the closing axis (``T_world_tcp`` (4, 4)
    column 1) and ``s = (p_world_palm - p_tcp) . y`` [m], when the handle's axis
    ``d_world_handle`` (3,) runs within 45 deg of the closing axis and the palm centre
    ``p_world_palm`` (3,) [m] lies beyond a pad along it (``|s| > width_at_release_m / 2``).
    Zeros when the palm is unknown (not finite)."""
    p = np.asarray(p_world_palm, float)
    if not np.all(np.isfinite(p)):
        return np.zeros(3)
    y = np.asarray(T_world_tcp, float)[:3, 1]
    a = np.asarray(d_world_handle, float)
    na = float(np.linalg.norm(a))
    if na < 1e-12 or abs(float(np.dot(a, y))) / na < ALONG_CLOSING_AXIS_COS:
        return np.zeros(3)
    s = float(np.dot(p - np.asarray(T_world_tcp, float)[:3, 3], y))
    if abs(s) <= 0.5 * float(width_at_release_m):
        return np.zeros(3)
    return -np.sign(s) * y


#: Opening [m] over which both pads leave the tool before the TCP follows: the near pad
#: backs off 1 mm, so it does not keep pressing the tool with the squeeze while the far one
#: has let go (measured without it: a 37 N wrist-force spike for 12 ms at the release).
RELEASE_FREE_M = 0.002


def release_shift(direction: Array, width_at_release_m: float, width_now_m: float,
                  free_m: float = RELEASE_FREE_M) -> Array:
    """The TCP's displacement (3,) [m] from its pose at the release when the pads have
    opened from ``width_at_release_m`` to ``width_now_m`` [m]: half the opening gained
    beyond the first ``free_m`` [m], along ``direction`` (``release_shift_direction``; zeros
    keep the TCP in place). Blended in over the first ``2 free_m`` of opening (``g^2 /
    (4 free_m)`` instead of ``g - free_m``, equal in value and slope at ``g = 2 free_m``) so
    the TCP starts without a velocity step."""
    g = max(0.0, float(width_now_m) - float(width_at_release_m))
    f = float(free_m)
    moved = g - f if g >= 2.0 * f else (g * g / (4.0 * f) if f > 0.0 else g)
    return 0.5 * moved * np.asarray(direction, float)

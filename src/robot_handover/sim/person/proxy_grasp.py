"""The proxy receiver's own rule for taking a presented handle: where its palm goes along
the handle, how the palm faces it, and how one receiver differs from the next.

The proxy (the cell's kinematic hand, ``sim.cell.SimCell``) decides this for itself, from
what a person sees: the tool's handle (:class:`~robot_handover.sim.person.handle.SeenHandle`),
the giver's forearm, wrist and gripper as they stand in the scene
(:mod:`~robot_handover.sim.person.giver_view`) and its own body. The robot's planner has its
own model of where a receiver holds (``planning.receiver_hand``); the two are separate
rules and the episode's metrics measure how far the planner's prediction is from this one.

Rule (the palm frame of ``proxy_hand``: x toward the finger tips, y the thumb side, z the
palm normal):

- **Free part of the handle.** From the handle's butt to the giver's nearest point along the
  handle's axis among its points within the hand's reach about the axis (``NEAR_AXIS_M``
  beyond the handle's radius), less ``CLEARANCE_M`` (the physical person's 20 mm: the
  giver's fingers swing open by some 2 cm when they let go); the whole handle when the giver
  is not near it. Points beyond the butt do not bound it: the giver holds the tool on its
  functional side (the robot never grasps the handle).
- **Where along it.** The hand must fit on the free part: its thumb side
  (``THUMB_SIDE_REACH_M``, 42.5 mm from the palm centre, the flat thumb's tip plus the finger
  radius) short of the free part's end, its little-finger side (``LITTLE_SIDE_REACH_M``,
  the palm's half breadth, 42 mm) on the handle at the butt. The palm centre goes to the
  middle of that room, moved by the receiver's ``along_offset_m`` and kept in the room. When
  the free part is too short for the hand, the palm keeps clear of the giver and overhangs
  the butt, but its centre stays on the handle (the butt-side limit).
- **Palm.** The handle along the palm's y, the thumb toward the functional end; the palm
  normal z toward the handle across its axis from the receiver's upper body (from above when
  the body lies nearly along the axis); turned about the axis by ``palm_roll_rad``. The palm
  lies against the handle's surface on that side (its half thickness plus
  ``PALM_SURFACE_GAP_M`` from the handle's farthest vertex toward the palm).

Per-receiver variation (:class:`ProxyGraspStyle`, :func:`style_for_seed`): a preferred
place along the room, uniform within ``±ALONG_SPREAD_M`` (10 mm, about half an adult
finger's breadth), and a palm roll about the handle, uniform within ``±ROLL_SPREAD_RAD``
(5 deg). Both are chosen, modest values, not fitted to a data set: small against the
handles' 8-12 cm so that the proxy stays one plain taker, and well inside the physical
person's spreads (``population``: grasp fraction SD 0.15 of the free part, roll SD 12 deg),
which carries the population's variety. They are drawn from their own generator,
``np.random.default_rng([seed, PROXY_GRASP_STREAM])``, so that every other draw of a seed
stays what it was.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from robot_handover.geometry import cross3, make_T, vec_norm
from robot_handover.sim.person.behaviour import CLEARANCE_M
from robot_handover.sim.person.handle import SeenHandle
from robot_handover.sim.person.proxy_hand import FINGER_RADIUS, PALM_HALF_EXTENTS, hand_chain_local
from robot_handover.tools.model import ToolModel

Array = NDArray[np.float64]

#: The hand's reach along the handle from the palm centre toward the functional end [m]:
#: the flat thumb's tip (34.0 mm) plus the finger radius (``proxy_hand``), 42.5 mm.
THUMB_SIDE_REACH_M = float(np.max(hand_chain_local(0.0)[0][:, 1])) + FINGER_RADIUS
#: The hand's reach toward the butt [m]: the palm's half breadth (42 mm; the little finger
#: reaches 40 mm).
LITTLE_SIDE_REACH_M = PALM_HALF_EXTENTS[1]
#: Giver points within this of the handle's surface, radially, bound the free part [m]
#: (the physical person's reach about the axis: the palm's half length, 50 mm, plus a
#: finger's radius).
NEAR_AXIS_M = 0.06
#: Gap between the palm and the handle's surface when the hand holds it [m].
PALM_SURFACE_GAP_M = 0.002
#: Spreads of the per-receiver variation (see the module): along the handle [m] and the
#: palm's roll about the handle [rad].
ALONG_SPREAD_M = 0.010
ROLL_SPREAD_RAD = float(np.radians(5.0))
#: The variation's generator is ``default_rng([seed, PROXY_GRASP_STREAM])`` (14 is the
#: physical person's profile stream, ``sim.person.physical_hand.person_profile``).
PROXY_GRASP_STREAM = 15


@dataclass(frozen=True)
class ProxyGraspStyle:
    """One receiver's way of taking a handle: ``along_offset_m`` [m] from the middle of the
    room on the free part (toward the functional end positive), ``palm_roll_rad`` [rad]
    about the handle's axis (right-handed about the axis toward the functional end)."""

    along_offset_m: float = 0.0
    palm_roll_rad: float = 0.0

    def __post_init__(self) -> None:
        for name in ("along_offset_m", "palm_roll_rad"):
            v = getattr(self, name)
            if not np.isfinite(v):
                raise ValueError(f"{name} must be finite, got {v!r}")


def draw_style(rng: np.random.Generator) -> ProxyGraspStyle:
    """A receiver's style: both values uniform within their spreads."""
    return ProxyGraspStyle(float(rng.uniform(-ALONG_SPREAD_M, ALONG_SPREAD_M)),
                           float(rng.uniform(-ROLL_SPREAD_RAD, ROLL_SPREAD_RAD)))


def style_for_seed(seed: int) -> ProxyGraspStyle:
    """The style of the cell's receiver for ``seed``, from its own generator."""
    return draw_style(np.random.default_rng([int(seed), PROXY_GRASP_STREAM]))


@dataclass(frozen=True)
class ProxyHandle:
    """The handle as the proxy sees it: ``seen`` (axis and extent) and the handle's hull
    vertices (N, 3) [m, tool frame], whose surface the palm lies against."""

    seen: SeenHandle
    vertices: Array

    @staticmethod
    def of(tool: ToolModel) -> "ProxyHandle":
        """The handle of ``tool``; ValueError naming the tool's parts without one."""
        seen = SeenHandle.of(tool)
        V = np.concatenate([np.asarray(p.mesh.convex_hull.vertices, float) for p in tool.parts_with_role("handle")])
        return ProxyHandle(seen, V)

    @property
    def center(self) -> Array:
        """The middle of the handle's extent on its axis (3,) [m, tool frame]."""
        s = self.seen
        return s.origin + s.axis * 0.5 * (s.t_lo_m + s.t_hi_m)


def free_end_m(handle: ProxyHandle, T_world_tool: Array, P_world_giver: Array | None) -> float:
    """Where the free part of the handle ends toward the functional end [m] (axis coordinate
    from ``handle.seen.origin``): the handle's end, or the giver's nearest point near the axis
    (``P_world_giver`` (N, 3) [m]) less ``CLEARANCE_M``."""
    s = handle.seen
    end = s.t_hi_m
    if P_world_giver is None or len(P_world_giver) == 0:
        return end
    o, a = s.world(T_world_tool)
    d = np.asarray(P_world_giver, float).reshape(-1, 3) - o
    t = d @ a
    radial = np.linalg.norm(d - np.outer(t, a), axis=1)
    near = (radial < s.radius_m + NEAR_AXIS_M) & (t > s.t_lo_m)
    return min(end, float(np.min(t[near])) - CLEARANCE_M) if np.any(near) else end


def palm_centre_along_m(handle: ProxyHandle, free_end: float, style: ProxyGraspStyle) -> float:
    """The palm centre's axis coordinate [m] from ``handle.seen.origin`` (see the module)."""
    s = handle.seen
    lo, hi = s.t_lo_m + LITTLE_SIDE_REACH_M, free_end - THUMB_SIDE_REACH_M
    if hi < lo:
        return max(hi, s.t_lo_m)
    return float(np.clip(0.5 * (lo + hi) + style.along_offset_m, lo, hi))


def palm_orientation(T_world_tool: Array, handle: ProxyHandle, p_world_body: Array, roll_rad: float = 0.0) -> Array:
    """R_world_palm (3, 3): y along the handle toward the functional end, z toward the handle
    across its axis from the upper body ``p_world_body`` (3,) [m] (from above when the body
    lies within ~17 deg of the axis), turned about the axis by ``roll_rad`` [rad]."""
    o, a = handle.seen.world(T_world_tool)
    v = o - np.asarray(p_world_body, float)
    v_perp = v - np.dot(v, a) * a
    if vec_norm(v_perp) < 0.3 * vec_norm(v):
        down = np.array([0.0, 0.0, -1.0])
        v_perp = down - np.dot(down, a) * a
    z = Rotation.from_rotvec(a * float(roll_rad)).apply(v_perp / vec_norm(v_perp))
    return np.column_stack([cross3(a, z), a, z])


def palm_pose(T_world_tool: Array, handle: ProxyHandle, style: ProxyGraspStyle, p_world_body: Array,
              free_end: float, R_world_palm: Array | None = None) -> Array:
    """T_world_palm (4, 4): where the palm holds the handle of the tool at ``T_world_tool``
    (4, 4) for a free part ending at ``free_end`` [m] (:func:`free_end_m`). ``R_world_palm``
    (3, 3): :func:`palm_orientation` of these arguments where the caller has it already."""
    R = palm_orientation(T_world_tool, handle, p_world_body, style.palm_roll_rad) if R_world_palm is None else R_world_palm
    o, a = handle.seen.world(T_world_tool)
    c = o + a * palm_centre_along_m(handle, free_end, style)
    Vw = handle.vertices @ T_world_tool[:3, :3].T + T_world_tool[:3, 3]
    surface = float(np.max((Vw - c) @ -R[:, 2]))
    return make_T(R, c - R[:, 2] * (surface + PALM_HALF_EXTENTS[2] + PALM_SURFACE_GAP_M))

"""The handover goal brought to a hand the receiver holds out (001: the handle is brought to
the hand), in the planner's terms: where the handle goes over the seen palm, and whether the
robot keeps clear of that hand there.

The hand is the tracker's (21 keypoints, world): its volume is modelled from them as
spheres (finger bones as capsules of ``FINGER_RADIUS``, the palm as its keypoint polygon
``PALM_HALF_EXTENTS[2]`` thick; keypoints lie on the bones, inside the palm's thickness).
The palm that asks for a tool faces it: the handle goes out from the palm along the palm's
normal on the side of the planned handle (a hand's sign of the normal needs its handedness,
which the tracker does not report; the receiver faces the tool it asked for), far enough
that the handle's surface clears the palm by ``HELD_OUT_GAP_M`` and the fingers can close
around it. Before, the handle centre was put ``hand_goal_offset_m`` before the palm centre
along the planned approach: for a palm held out flat below the planned handle (the
physical person's open palm, the proxy's reach under it) that put the gripper's pads into
the palm (hammer seed 6: 490-614 N on the palm).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from robot_handover.perception.hand import palm_normal
from robot_handover.planning.handle_first import palm_centre
from robot_handover.planning.receiver_hand import FINGER_RADIUS, PALM_HALF_EXTENTS, HandleGeometry

Array = NDArray[np.float64]

#: Bones of the MediaPipe hand (keypoint index pairs): thumb, then each finger from its MCP.
HAND_BONES = ((0, 1), (1, 2), (2, 3), (3, 4), (5, 6), (6, 7), (7, 8), (9, 10), (10, 11), (11, 12),
              (13, 14), (14, 15), (15, 16), (17, 18), (18, 19), (19, 20))
#: The palm as triangles of keypoints (wrist and the four MCPs, the thumb's CMC).
PALM_TRIANGLES = ((0, 5, 9), (0, 9, 13), (0, 13, 17), (0, 1, 5))
#: Gap between the handle's surface and the palm's surface where the handle is brought
#: over a held-out palm [m]: room for the fingers to start closing, no more (the palm then
#: lifts the handle off the pads within its own reach, 001 §V).
HELD_OUT_GAP_M = 0.01
#: The moves of the goal tried, in order: shares of the way to the point over the palm (a
#: move that brings the robot too near the hand is shortened) ...
MOVED_GOAL_SHARES = (1.0, 2.0 / 3.0, 1.0 / 3.0)
#: ... each lifted off the palm along its normal by what a gap to the hand lacks, up to this
#: much in all [m] (a tool whose other parts reach over the fingers: a screwdriver's shaft
#: over a palm held out flat).
MOVED_GOAL_MAX_LIFT_M = 0.08


def seen_hand_spheres(keypoints_world: ArrayLike, spacing_m: float = FINGER_RADIUS) -> tuple[Array, Array]:
    """The tracked hand's volume as spheres: centres (N, 3) [m, world] and radii (N,) [m].

    Args:
        keypoints_world: (21, 3) [m], MediaPipe order, all finite.
        spacing_m: the largest gap between neighbouring sphere centres [m].

    Raises:
        ValueError: keypoints of another shape or with NaN (a hand not tracked).
    """
    K = np.asarray(keypoints_world, float)
    if K.shape != (21, 3) or not np.all(np.isfinite(K)):
        raise ValueError(f"keypoints_world must be (21, 3) and finite, got shape {K.shape}")
    # Each row is K[i] + s (K[j] - K[i]) (bones) or K[a] + (u/n) (K[b] - K[a]) + (v/n) (K[c] - K[a])
    # (palm triangles), in that order; computed a bone or a triangle at a time, element by
    # element the same operations as one point at a time (this runs every tracker frame).
    C: list[Array] = []
    for i, j in HAND_BONES:
        n = int(np.ceil(np.linalg.norm(K[j] - K[i]) / spacing_m)) + 1
        C.append(K[i] + np.linspace(0.0, 1.0, n)[:, None] * (K[j] - K[i]))
    n_bones = sum(len(c) for c in C)
    for a, b, c in PALM_TRIANGLES:
        n = int(np.ceil(max(np.linalg.norm(K[b] - K[a]), np.linalg.norm(K[c] - K[a])) / spacing_m)) + 1
        uv = np.array([(u / n, v / n) for u in range(n + 1) for v in range(n + 1 - u)])
        C.append(K[a] + uv[:, :1] * (K[b] - K[a]) + uv[:, 1:] * (K[c] - K[a]))
    P = np.concatenate(C)
    r = np.full(len(P), float(PALM_HALF_EXTENTS[2]))
    r[:n_bones] = FINGER_RADIUS
    return P, r


def points_to_spheres_m(points: ArrayLike, centres: ArrayLike, radii: ArrayLike) -> float:
    """The least gap [m] between points (N, 3) and spheres (centres (M, 3), radii (M,)),
    negative inside one; inf for no points."""
    P, C, r = np.asarray(points, float), np.asarray(centres, float), np.asarray(radii, float)
    if len(P) == 0 or len(C) == 0:
        return float("inf")
    from scipy.spatial import cKDTree

    d, j = cKDTree(C).query(P, k=min(8, len(C)))
    d, j = np.atleast_2d(d.T).T, np.atleast_2d(j.T).T
    return float(np.min(d - r[j]))


def palm_facing(keypoints_world: ArrayLike, p_world_toward: ArrayLike) -> Array:
    """The palm's unit normal (3,) on the side of ``p_world_toward`` (3,) [m]
    (``perception.hand.palm_normal``'s plane, the sign from the point, not the handedness).
    Raises ValueError for a degenerate or untracked palm."""
    n = palm_normal(keypoints_world)
    if not np.all(np.isfinite(n)):
        raise ValueError("the palm keypoints are degenerate (wrist and MCPs on a line)")
    return n if float(n @ (np.asarray(p_world_toward, float) - palm_centre(keypoints_world))) >= 0.0 else -n


def handle_radius_m(handle: HandleGeometry) -> float:
    """The handle's largest distance from its axis [m] (its vertices, tool frame)."""
    d = handle.vertices - handle.center
    radial = d - np.outer(d @ handle.axis, handle.axis)
    return float(np.linalg.norm(radial, axis=1).max())


def handle_point_over_palm(keypoints_world: ArrayLike, p_world_handle_planned: ArrayLike,
                           handle_radius: float, gap_m: float = HELD_OUT_GAP_M) -> Array:
    """Where the handle centre goes (3,) [m, world] over the held-out palm: out from the palm
    centre along its normal, on the planned handle's side, by the palm's half thickness, the
    handle's radius ``handle_radius`` [m] and ``gap_m`` [m]."""
    n = palm_facing(keypoints_world, p_world_handle_planned)
    return palm_centre(keypoints_world) + (PALM_HALF_EXTENTS[2] + float(handle_radius) + float(gap_m)) * n

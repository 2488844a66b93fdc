"""The prior no-tool skills' geometry (paper 004 §III-D): start pose, via-points, task path.

A skill moves a controlled point (the TCP without a tool, the tool centre point with one)
through: an approach via-point above the start, the start (an offset from the object
against the push direction), the task path to the goal (intermediate via-points every
``via_step_m`` when the object-goal distance exceeds ``via_threshold_m``), and the
withdrawal (back off, then up) so that neither approach nor withdrawal disturbs the
object. The hand orientation is the skill's and stays fixed (goal orientation = start
orientation). The joint trajectory between consecutive via-points is a fifth-order
polynomial (zero velocity and acceleration at both ends), see :func:`quintic`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]

#: Push direction of each skill in the world (x forward from the robot, y left).
PUSH_DIRECTION: dict[str, tuple[float, float, float]] = {
    "pull_back": (-1.0, 0.0, 0.0),
    "push_forward": (1.0, 0.0, 0.0),
    "push_sideways": (0.0, 1.0, 0.0),
    "channel": (1.0, 0.0, 0.0),
}


@dataclass(frozen=True)
class SkillConfig:
    """Via-point parameters.

    Attributes:
        clearance_m: gap between the pusher's face and the object at the start [m].
        lift_m: height of the approach and withdrawal via-points above the start/end [m].
        release_m: first withdrawal step against the push direction [m]: just off the
            object, so the pusher no longer presses on it.
        backoff_m: withdrawal distance against the push direction, made after lifting
            [m]: a pusher that backs out along the table while touching the object drags
            it back (the rolled fist in a channel did), so it lifts clear first.
        via_step_m: spacing of intermediate via-points (paper: 5 cm).
        via_threshold_m: object-goal distance above which they are inserted (paper: 10 cm).
        segment_time_s: duration of one fifth-order segment [s].
        pause_s: stop at each via-point [s] (the paper stops briefly).
    """

    clearance_m: float = 0.02
    release_m: float = 0.005
    lift_m: float = 0.14
    backoff_m: float = 0.04
    via_step_m: float = 0.05
    via_threshold_m: float = 0.10
    segment_time_s: float = 0.8
    pause_s: float = 0.1


@dataclass(frozen=True)
class SkillPath:
    """Controlled-point via-points (n, 3) [m] and what each is ("approach", "start",
    "task", "withdraw"); ``push_dir`` (3,) the unit push direction."""

    points: Array
    kinds: tuple[str, ...]
    push_dir: Array


def contact_offset(points_rel: Array, push_dir: Array, band_half_m: float) -> float:
    """Distance from the controlled point to the pusher's face along ``push_dir`` [m].

    ``points_rel`` (N, 2) are top-view points of the pusher relative to the controlled
    point; only those within ``band_half_m`` of the push line (where the object will be)
    are the face.
    """
    n = np.asarray(push_dir, float)[:2]
    n = n / np.linalg.norm(n)
    t = np.array([-n[1], n[0]])
    P = np.asarray(points_rel, float)
    band = np.abs(P @ t) < band_half_m
    if not band.any():
        raise ValueError("no pusher point lies on the push line: the controlled point is off the pusher")
    return float(np.max(P[band] @ n))


def skill_path(
    skill: str,
    p_obj: Array,
    p_goal: Array,
    r_obj_m: float,
    face_offset_m: float,
    height_m: float,
    config: SkillConfig = SkillConfig(),
    lateral_m: float = 0.0,
) -> SkillPath:
    """Via-points of the controlled point for moving the object from ``p_obj`` to ``p_goal``.

    ``face_offset_m`` is :func:`contact_offset` of the pusher; ``height_m`` the controlled
    point's height above the table during the task; ``lateral_m`` where along the pusher's
    face the object sits: the controlled point runs ``lateral_m`` to the left of the
    object's line (left of the push direction, in the table plane).
    """
    if skill not in PUSH_DIRECTION:
        raise ValueError(f"unknown skill {skill!r}; expected one of {sorted(PUSH_DIRECTION)}")
    n = np.array(PUSH_DIRECTION[skill])
    o = np.array([p_obj[0], p_obj[1], height_m])
    g = np.array([p_goal[0], p_goal[1], height_m])
    travel = float((g - o) @ n)
    if travel <= 0:
        raise ValueError(f"skill {skill!r} pushes along {n[:2]} but the goal lies {travel:+.3f} m along it")
    left = np.array([-n[1], n[0], 0.0])
    start = o - n * (r_obj_m + face_offset_m + config.clearance_m) + left * lateral_m
    end = g - n * (r_obj_m + face_offset_m) + left * lateral_m
    up = np.array([0.0, 0.0, config.lift_m])
    dist = float(np.linalg.norm(end - start))
    if travel > config.via_threshold_m:
        k = int(np.ceil(dist / config.via_step_m))
        task = [start + (end - start) * i / k for i in range(1, k + 1)]
    else:
        task = [end]
    release = end - n * config.release_m
    pts = [start + up, start, *task, release, release + up, end - n * config.backoff_m + up]
    kinds = ("approach", "start", *("task",) * len(task), "withdraw", "withdraw", "withdraw")
    return SkillPath(np.array(pts), kinds, n)


def quintic(q0: Array, q1: Array, duration_s: float, t: float) -> Array:
    """Fifth-order polynomial from ``q0`` to ``q1`` with zero end velocity and acceleration."""
    s = float(np.clip(t / duration_s, 0.0, 1.0))
    b = 10 * s**3 - 15 * s**4 + 6 * s**5
    return np.asarray(q0) + (np.asarray(q1) - np.asarray(q0)) * b


@dataclass(frozen=True)
class PusherGeometry:
    """How a controlled point pushes in one skill.

    Attributes:
        face_offset_m: :func:`contact_offset` of the pusher along the push direction [m].
        height_m: the controlled point's height above the table during the task [m].
        R_world_hand: (3, 3) the hand orientation the skill keeps (world axes = skill frame).
        lateral_m: the controlled point's offset to the left of the object's line [m]
            (see :func:`skill_path`).
    """

    face_offset_m: float
    height_m: float
    R_world_hand: Array
    lateral_m: float = 0.0


#: Where along the hand the object sits in each prior skill: the controlled point's offset
#: to the left of the object's line [m]. Pull back: the object in the inner corner of the
#: inverted "L", against the fingers' knuckles rather than their tips (it slides off the
#: tips). Push sideways: against the flat side of the closed fingers, 4 cm behind the step
#: their tips make (at 8 cm the object met the step's corner and slid off it to whichever
#: side it started: seen 2 mm off, it ended 17-27 mm from the goal, 3 mm when placed
#: exactly; at 12 cm it ends 6-11 mm from the goal for any start within 3 mm, measured on
#: the study's five bare-hand push-sideways trials).
HAND_LATERAL_M: dict[str, float] = {"pull_back": 0.08, "push_forward": 0.0, "push_sideways": -0.12, "channel": 0.0}


def hand_pusher(skill: str, r_obj_m: float, table_clearance_m: float = 0.01) -> PusherGeometry:
    """The bare hand's pusher in ``skill``: face from the 2F-85's top-view silhouette, TCP
    height so that the gripper's lowest point clears the table by ``table_clearance_m``.
    (The cell refines the face on the robot's collision model, see the executor.)"""
    from robot_handover.planning.tool_use.hand_feature import HAND_SKILLS, hand_feature

    if skill not in HAND_SKILLS:
        raise ValueError(f"unknown skill {skill!r}; expected one of {sorted(HAND_SKILLS)}")
    hf = hand_feature(skill)
    from robot_handover.planning.tool_use.opd import OPDConfig

    cell = OPDConfig().cell_m
    pts = hf.mask_origin + (np.argwhere(hf.mask) + 0.5) * cell
    n = np.array(PUSH_DIRECTION[skill])
    lat = HAND_LATERAL_M[skill]
    face = contact_offset(pts + lat * np.array([-n[1], n[0]]), n, r_obj_m)
    return PusherGeometry(face, -hf.z_min_S + table_clearance_m, HAND_SKILLS[skill].R_S_tcp, lat)


def tool_pusher(skill: str, uv_body: Array, uv_controlled: Array, r_obj_m: float, height_m: float) -> PusherGeometry:
    """A held tool's pusher in ``skill``: its body's top view ``uv_body`` (M, 2) [m] in the
    canonical frame (u along the stick from the handle, v across), the controlled point
    ``uv_controlled`` (2,) in it. The skill holds the tool with its stick along world +x
    (the forearm direction of the bare-hand skill), so u, v are world x, y."""
    pts = np.asarray(uv_body, float) - np.asarray(uv_controlled, float)
    face = contact_offset(pts, np.array(PUSH_DIRECTION[skill]), r_obj_m)
    return PusherGeometry(face, float(height_m), np.eye(3))

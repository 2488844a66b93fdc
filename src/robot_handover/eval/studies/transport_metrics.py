"""The transport study's per-episode metrics (002 §5.2, §5.3.2;
:mod:`robot_handover.eval.studies.transport_study`):

* task completion time: from the receiver's motion onset to hand-object contact [s];
* robot idle percentage: share of that interval with the TCP speed below
  ``idle_speed_mps`` (the paper's "V_r ~ 0"; it gives no number, we take 0.01 m/s) [%];
* speed-peak delay: time of the robot's peak speed toward the goal minus the human's [s];
* minimum palm-to-TCP distance [m];
* the three coordination curves: normalised distances against each other, normalised
  distance over time, normalised speed toward the goal over time.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:
    from robot_handover.eval.studies.transport_episode import EpisodeTrace

Array = NDArray[np.float64]


def _speed(t: Array, p: Array) -> Array:
    v = np.zeros(len(t))
    if len(t) > 1:
        v[1:] = np.linalg.norm(np.diff(p, axis=0), axis=1) / np.diff(t)
        v[0] = v[1]
    return v


def approach_speed(t: Array, dist: Array) -> Array:
    """Speed toward the goal, ``-d(dist)/dt`` (N,) [m/s]."""
    s = np.zeros(len(t))
    if len(t) > 1:
        s[1:] = -np.diff(dist) / np.diff(t)
        s[0] = s[1]
    return s


def episode_metrics(tr: EpisodeTrace, idle_speed_mps: float) -> dict[str, float]:
    """Task completion [s], robot idle [%], speed-peak delay [s], min palm-TCP distance [m]."""
    t = tr.t
    v_r = _speed(t, tr.p_tcp)
    d_h = np.linalg.norm(tr.p_palm - tr.g_hand, axis=1)
    d_r = np.linalg.norm(tr.p_handle - tr.p_handle_goal, axis=1)
    ok = math.isfinite(tr.t_contact)
    end = tr.t_contact if ok else t[-1]
    win = (t >= tr.t_onset) & (t <= end)
    idle = 100.0 * float(np.mean(v_r[win] < idle_speed_mps)) if win.any() else math.nan
    a_h, a_r = approach_speed(t, d_h), approach_speed(t, d_r)
    delay = float(t[int(np.argmax(a_r))] - t[int(np.argmax(a_h))]) if len(t) else math.nan
    return {
        "completed": 1.0 if ok else 0.0,
        "task_completion_s": float(end - tr.t_onset) if ok else math.nan,
        "robot_idle_percent": idle,
        "speed_peak_delay_s": delay,
        "min_robot_hand_distance_m": float(np.min(np.linalg.norm(tr.p_palm - tr.p_tcp, axis=1))),
        "robot_peak_speed_mps": float(np.max(v_r)),
        "held_percent": 100.0 * float(np.mean(tr.hold)),
    }


def coordination_curves(tr: EpisodeTrace) -> dict[str, Array]:
    """The curves of Figs 4-6: ``1 - d/d0`` of human and robot, ``d/d0`` over time and the
    approach speed normalised by its maximum, for both agents."""
    d_h = np.linalg.norm(tr.p_palm - tr.g_hand, axis=1)
    d_r = np.linalg.norm(tr.p_handle - tr.p_handle_goal, axis=1)
    dh0, dr0 = max(d_h[0], 1e-9), max(d_r[0], 1e-9)
    a_h, a_r = approach_speed(tr.t, d_h), approach_speed(tr.t, d_r)
    return {
        "t": tr.t,
        "human_progress": 1 - d_h / dh0,
        "robot_progress": 1 - d_r / dr0,
        "human_dist_norm": d_h / dh0,
        "robot_dist_norm": d_r / dr0,
        "human_speed_norm": a_h / max(float(np.max(np.abs(a_h))), 1e-9),
        "robot_speed_norm": a_r / max(float(np.max(np.abs(a_r))), 1e-9),
    }

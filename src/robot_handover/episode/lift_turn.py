"""The lift and the turn into the delivery orientation as one motion.

001 §V-B turns the tool into its delivery orientation above the grasp, away from the
person, before the carry. Done after the lift, the turn is time the receiver - who asks
for the tool once it leaves the table - waits for. Here the turn starts during the lift,
as early as the tool stays clear of the table: the TCP rises on a minimum-jerk profile of
``lift_s`` and the rotation follows its own minimum-jerk profile of ``turn_s`` from
``t_turn_s`` on. :func:`earliest_turn_start_s` finds that start from the tool's convex hull.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from robot_handover.geometry import make_T, min_jerk, quat_slerp, quat_to_R, R_to_quat

Array = NDArray[np.float64]


#: Share of a joint move's duration spent in each of its speed ramps (:func:`s_curve`).
RAMP_SHARE = 0.3
#: ... and of the turn into the delivery orientation's: the turn is what a receiver who has
#: asked for the tool waits for (the carry starts when it ends), so its ramps are shorter.
#: Measured over seeds 0-19 (fixed compute budget): at 0.3 the robot answered the open palm
#: 0.67 s after it was shown (median), at 0.2 0.48 s; its peak acceleration is ~1.7 x
#: (~20 rad/s^2 on the wrist for the largest turns, 2.3 rad; well inside what the UR5e's
#: wrist drives give the 2F-85 and a 0.6 kg tool).
TURN_RAMP_SHARE = 0.2


def turn_duration_s(angle_rad: float, peak_rad_s: float, min_s: float = 0.4) -> float:
    """Duration [s] of a turn by ``angle_rad`` [rad] on :func:`s_curve` (ramps of
    :data:`TURN_RAMP_SHARE`) that peaks at ``peak_rad_s`` [rad/s] (at least ``min_s`` [s]).
    The minimum-jerk profile reaches the same peak only mid-way (1.875 x its mean speed,
    against 1.25 x here) and takes ~50 % longer for the large turns of a presentation."""
    if peak_rad_s <= 0.0:
        raise ValueError(f"peak_rad_s must be positive [rad/s], got {peak_rad_s!r}")
    return max(min_s, abs(float(angle_rad)) / (peak_rad_s * (1.0 - TURN_RAMP_SHARE)))


def s_curve(s: float, ramp_share: float = RAMP_SHARE) -> float:
    """Progress in [0, 1] at normalised time ``s`` in [0, 1]: the speed rises on a raised
    cosine over the first ``ramp_share`` (0, 0.5] of the time, holds, and falls
    symmetrically (smooth speed and bounded acceleration, no jump in either)."""
    if not 0.0 < ramp_share <= 0.5:
        raise ValueError(f"ramp_share must be in (0, 0.5], got {ramp_share!r}")
    s = min(max(float(s), 0.0), 1.0)
    r = ramp_share
    v = 1.0 / (1.0 - r)  # the cruise speed: the ramps each cover r v / 2

    def ramp(x: float) -> float:  # the distance covered x (<= r) into a ramp
        return v * (x / 2.0 - r / (2.0 * np.pi) * np.sin(np.pi * x / r))

    if s < r:
        return ramp(s)
    if s > 1.0 - r:
        return 1.0 - ramp(1.0 - s)
    return v * r / 2.0 + v * (s - r)


def lift_turn_pose(T_world_tcp_start: Array, lift_m: float, R_world_tcp_goal: Array, t_s: float, lift_s: float,
                   t_turn_s: float, turn_s: float) -> Array:
    """The TCP pose (4, 4) at time ``t_s`` [s] after the start of the combined motion: the
    position ``lift_m`` [m] up on a minimum-jerk profile of ``lift_s`` [s], the rotation
    from the start's to ``R_world_tcp_goal`` (3, 3) on an :func:`s_curve` of ``turn_s`` [s]
    that starts at ``t_turn_s`` [s]."""
    a_p = float(min_jerk(min(max(t_s / lift_s, 0.0), 1.0)))
    a_r = s_curve((t_s - t_turn_s) / turn_s, TURN_RAMP_SHARE)
    q0, qg = R_to_quat(T_world_tcp_start[:3, :3]), R_to_quat(R_world_tcp_goal)
    p = T_world_tcp_start[:3, 3] + np.array([0.0, 0.0, a_p * lift_m])
    return make_T(quat_to_R(quat_slerp(q0, qg, a_r)), p)


def lowest_point_m(T_world_tcp: Array, T_tcp_tool: Array, hull_tool: Array) -> float:
    """World z [m] of the lowest of the tool's hull points ``hull_tool`` (N, 3) [m, tool frame]
    with the TCP at ``T_world_tcp`` (4, 4) and the tool held at ``T_tcp_tool`` (4, 4)."""
    T = T_world_tcp @ T_tcp_tool
    return float((hull_tool @ T[:3, :3].T + T[:3, 3])[:, 2].min())


def earliest_start_s(pose_at, lift_s: float, turn_s: float, T_tcp_tool: Array, hull_tool: Array,
                     table_height_m: float, clearance_m: float = 0.01, n_starts: int = 9,
                     n_samples: int = 40) -> float | None:
    """The earliest turn start [s] among ``n_starts`` evenly spaced in [0, ``lift_s``] for
    which the tool's lowest point stays ``clearance_m`` [m] above the table while it
    rotates (checked at ``n_samples`` times), the TCP pose (4, 4) at time ``t`` [s] of a turn
    starting at ``t_turn`` [s] being ``pose_at(t, t_turn)``. None when not even the turn
    after the whole lift clears the table (a tool longer than the lift is high, turned
    upright about the TCP): the combined motion does not apply, and the lift runs alone
    before the turn the planner checked."""
    if lift_s <= 0.0 or turn_s <= 0.0:
        raise ValueError(f"lift_s ({lift_s!r}) and turn_s ({turn_s!r}) must be positive [s]")
    floor = table_height_m + clearance_m
    for t_turn in np.linspace(0.0, lift_s, n_starts):
        times = np.linspace(t_turn, max(lift_s, t_turn + turn_s), n_samples)
        if all(lowest_point_m(pose_at(float(t), float(t_turn)), T_tcp_tool, hull_tool) >= floor for t in times[1:]):
            return float(t_turn)
    return None


def earliest_turn_start_s(T_world_tcp_start: Array, lift_m: float, R_world_tcp_goal: Array, lift_s: float,
                          turn_s: float, T_tcp_tool: Array, hull_tool: Array, table_height_m: float,
                          clearance_m: float = 0.01, n_starts: int = 9, n_samples: int = 40) -> float | None:
    """:func:`earliest_start_s` for the Cartesian lift and turn (:func:`lift_turn_pose`)."""
    def pose_at(t: float, t_turn: float) -> Array:
        return lift_turn_pose(T_world_tcp_start, lift_m, R_world_tcp_goal, t, lift_s, t_turn, turn_s)

    return earliest_start_s(pose_at, lift_s, turn_s, T_tcp_tool, hull_tool, table_height_m, clearance_m, n_starts,
                            n_samples)


def tracked_lift_turn(ik, q_start: Array, T_world_tcp_start: Array, lift_m: float, R_world_tcp_goal: Array,
                      lift_s: float, t_turn_s: float, turn_s: float, dq_max: Array, n_samples: int = 40,
                      iterations: int = 2) -> tuple[float, Array]:
    """The IK (``ik.step``, as the episode's tracker) followed from ``q_start`` (6,) [rad]
    along the combined motion at ``n_samples`` times: the largest joint speed it asks for,
    as a share of ``dq_max`` (6,) [rad/s] (above 1 the motion is too fast for the arm), and
    the configuration (6,) [rad] it arrives in (converged at the final pose)."""
    end = max(lift_s, t_turn_s + turn_s)
    times = np.linspace(0.0, end, n_samples)
    q = np.asarray(q_start, float).copy()
    worst = 0.0
    T = T_world_tcp_start
    for k in range(1, n_samples):
        q_prev = q.copy()
        T = lift_turn_pose(T_world_tcp_start, lift_m, R_world_tcp_goal, float(times[k]), lift_s, t_turn_s, turn_s)
        for _ in range(iterations):
            q, _, _ = ik.step(q, T)
        speed = np.abs(q - q_prev) / (times[k] - times[k - 1])
        worst = max(worst, float(np.max(speed / dq_max)))
    for _ in range(10):
        q, _, _ = ik.step(q, T)
    return worst, q


def nearest_equivalent_q(q: Array, q_ref: Array, q_min: Array, q_max: Array) -> Array:
    """``q`` (6,) [rad] with each joint shifted by a whole turn (2 pi k, k in -1, 0, 1)
    toward ``q_ref`` (6,) [rad] where that stays within ``q_min``..``q_max`` (6,) [rad]: the
    same arm pose (a revolute joint's forward kinematics repeats every turn), reached from
    ``q_ref`` by the shortest joint motion."""
    q = np.asarray(q, float).copy()
    q_ref = np.asarray(q_ref, float)
    for j in range(q.size):
        options = [q[j] + k * 2.0 * np.pi for k in (-1, 0, 1)]
        options = [x for x in options if q_min[j] - 1e-9 <= x <= q_max[j] + 1e-9] or [q[j]]
        q[j] = min(options, key=lambda x: abs(x - q_ref[j]))
    return q


def peak_joint_speed_ratio(ik, q_start: Array, T_world_tcp_start: Array, lift_m: float, R_world_tcp_goal: Array,
                           lift_s: float, t_turn_s: float, turn_s: float, dq_max: Array, n_samples: int = 40,
                           iterations: int = 2) -> float:
    """The largest joint speed of :func:`tracked_lift_turn`, as a share of ``dq_max``."""
    return tracked_lift_turn(ik, q_start, T_world_tcp_start, lift_m, R_world_tcp_goal, lift_s, t_turn_s, turn_s,
                             dq_max, n_samples, iterations)[0]


def timed_turn_s(ik, q_start: Array, T_world_tcp_start: Array, lift_m: float, R_world_tcp_goal: Array,
                 lift_s: float, t_turn_s: float, turn_s: float, dq_max: Array, speed_share: float = 0.85) -> float:
    """``turn_s`` [s], stretched until no joint needs more than ``speed_share`` of its
    limit (:func:`peak_joint_speed_ratio`; the TCP's angular speed alone does not bound
    the wrist's joints, which a fast turn had driven past the UR5e's pi rad/s)."""
    ratio = peak_joint_speed_ratio(ik, q_start, T_world_tcp_start, lift_m, R_world_tcp_goal, lift_s, t_turn_s,
                                   turn_s, np.asarray(dq_max, float)) / speed_share
    # The turn's joint speeds scale with 1 / turn_s (the lift's, slower, add little).
    return turn_s * min(ratio, 3.0) if ratio > 1.0 else turn_s


def joint_lift_turn_q(q_grasp: Array, q_lift: Array, q_turn: Array, t_s: float, lift_s: float, t_turn_s: float,
                      turn_s: float) -> Array:
    """The joint positions (6,) [rad] at ``t_s`` [s] of a lift and a joint-space turn as one
    motion: ``q_grasp`` -> ``q_lift`` (the planner's lift configuration, 12 cm above the
    grasp) on a minimum-jerk profile of ``lift_s`` [s], plus the planner's joint-space turn
    ``q_lift`` -> ``q_turn`` on an :func:`s_curve` of ``turn_s`` [s] from ``t_turn_s`` [s]."""
    a_p = float(min_jerk(min(max(t_s / lift_s, 0.0), 1.0)))
    a_r = s_curve((t_s - t_turn_s) / turn_s, TURN_RAMP_SHARE)
    q_grasp, q_lift, q_turn = (np.asarray(q, float) for q in (q_grasp, q_lift, q_turn))
    return q_grasp + a_p * (q_lift - q_grasp) + a_r * (q_turn - q_lift)


def joint_turn_duration_s(q_lift: Array, q_turn: Array, peak_rad_s: Array, min_s: float = 0.5) -> float:
    """Duration [s] of the joint-space turn on :func:`s_curve` with no joint above its
    ``peak_rad_s`` (6,) [rad/s]."""
    dq = np.abs(np.asarray(q_turn, float) - np.asarray(q_lift, float))
    return max(min_s, float(np.max(dq / np.asarray(peak_rad_s, float))) / (1.0 - TURN_RAMP_SHARE))


def joint_lift_turn_speed_ratio(q_grasp: Array, q_lift: Array, q_turn: Array, lift_s: float, t_turn_s: float,
                                turn_s: float, dq_max: Array, n_samples: int = 200) -> float:
    """The largest joint speed of :func:`joint_lift_turn_q` (the lift's and the turn's
    added) as a share of ``dq_max`` (6,) [rad/s], from differences at ``n_samples`` times."""
    end = max(lift_s, t_turn_s + turn_s)
    t = np.linspace(0.0, end, n_samples)
    Q = np.array([joint_lift_turn_q(q_grasp, q_lift, q_turn, float(x), lift_s, t_turn_s, turn_s) for x in t])
    dq = np.abs(np.diff(Q, axis=0)) / np.diff(t)[:, None]
    return float(np.max(dq / np.asarray(dq_max, float)))


def earliest_joint_turn_start_s(fk, q_grasp: Array, q_lift: Array, q_turn: Array, lift_s: float, turn_s: float,
                                T_tcp_tool: Array, hull_tool: Array, table_height_m: float,
                                clearance_m: float = 0.01, n_starts: int = 9, n_samples: int = 40) -> float | None:
    """:func:`earliest_start_s` for :func:`joint_lift_turn_q`, the TCP from ``fk(q)`` (4, 4)."""
    def pose_at(t: float, t_turn: float) -> Array:
        return fk(joint_lift_turn_q(q_grasp, q_lift, q_turn, t, lift_s, t_turn, turn_s))

    return earliest_start_s(pose_at, lift_s, turn_s, T_tcp_tool, hull_tool, table_height_m, clearance_m, n_starts,
                            n_samples)

"""The checks of a way: followed from the lift configuration with the control-rate IK step
as the episode's tracker does, refused where the arm would lag, fold its elbow, pass the
wrist's singularity, outrun its joint speeds, bring the tool or the wrist to the table or
the tool or the gripper onto the arm; and the joint-space turn above the grasp
(:mod:`robot_handover.planning.presentation`)."""

from __future__ import annotations

from typing import Callable

import numpy as np
from numpy.typing import NDArray

from robot_handover.geometry import make_T
from robot_handover.kinematics.ik import DampedLeastSquaresIK
from robot_handover.planning.presentation.config import PresentationConfig
from robot_handover.planning.presentation.robot_geometry import (
    _ABOVE_TABLE,
    body_points,
    gripper_meets_arm,
    tool_meets_arm,
)
from robot_handover.planning.presentation.ways import _slerp_R, way_to_presentation

Array = NDArray[np.float64]


def check_joint_turn(ik: DampedLeastSquaresIK, q_from: Array, q_to: Array, cfg: PresentationConfig,
                     T_tcp_tool: Array, hull_tool: Array, table_height_m: float) -> tuple[bool, str]:
    """Check the sweep of a joint-space move ``q_from`` -> ``q_to`` (6,) [rad] holding the
    tool (``T_tcp_tool`` (4, 4), hull (N, 3) in the tool frame): the tool's lowest point and
    the wrist links above the table, the tool off the arm's links, the elbow unfolded."""
    for i in range(1, cfg.joint_turn_samples + 1):
        q = q_from + i / cfg.joint_turn_samples * (q_to - q_from)
        if abs(q[2]) > cfg.elbow_max_rad:
            return False, f"the elbow would fold to {np.degrees(q[2]):.0f} deg in the joint-space turn"
        T_tool = ik.fk(q) @ T_tcp_tool
        hull_w = hull_tool @ T_tool[:3, :3].T + T_tool[:3, 3]
        low = float(hull_w[:, 2].min())
        if low < table_height_m + cfg.path_table_clearance_m:
            return False, f"the tool would dip to {1000 * (low - table_height_m):.0f} mm above the table in the joint-space turn"
        low_w = float(body_points(ik, q, _ABOVE_TABLE)[:, 2].min())
        if low_w < table_height_m + cfg.wrist_above_table_m:
            return False, f"the wrist would come {1000 * (low_w - table_height_m):.0f} mm above the table in the joint-space turn"
        if tool_meets_arm(ik, q, hull_w, cfg.arm_radius_m):
            return False, "the tool would meet the arm's links in the joint-space turn"
        if gripper_meets_arm(ik, q, cfg.gripper_arm_clear_m):
            return False, "the gripper would meet the forearm in the joint-space turn"
    return True, ""


def check_way(ik: DampedLeastSquaresIK, q_lift: Array, way: list[tuple[Array, float, str]], dq_max: Array,
              cfg: PresentationConfig, T_tcp_tool: Array | None = None, hull_tool: Array | None = None,
              table_height_m: float | None = None,
              admissible_tool: Callable[[Array], bool] | None = None,
              sample_check: Callable[[int, int, Array, Array, str], str] | None = None) -> tuple[bool, str, Array]:
    """Follow ``way`` from ``q_lift`` with the control-rate IK step (as the episode's
    tracker does) and check it (see the package docstring,
    :mod:`robot_handover.planning.presentation`); ``admissible_tool`` is tested on the
    "move" leg (after the re-orientation); ``sample_check(k, n, T_world_tcp, q, leg)``, when
    given, is called at each sample ``k`` of ``n`` that passed the other checks and returns
    a reason to refuse the way, or "". Returns (ok, reason, q_end)."""
    q = np.asarray(q_lift, float).copy()
    geo = T_tcp_tool is not None and hull_tool is not None and table_height_m is not None
    if geo:
        why = _tool_on_way_refusal(way, T_tcp_tool, hull_tool, table_height_m, admissible_tool, cfg)
        if why:
            return False, why, q
    T_prev = ik.fk(q)
    n = len(way)
    for k, (T, dt, leg) in enumerate(way):
        q_prev = q.copy()
        q, why = _track_sample(ik, q, T_prev, T, k, n, cfg)
        if why:
            return False, why, q
        T_prev = T
        why = (_arm_refusal(ik, q, q_prev, T, dt, k, n, dq_max, cfg)
               or _clearance_refusal(ik, q, T, k, n, cfg, T_tcp_tool if geo else None, hull_tool, table_height_m))
        if not why and sample_check is not None:
            why = sample_check(k, n, T, q, leg)
        if why:
            return False, why, q
    return True, "", q


def _tool_on_way_refusal(way: list[tuple[Array, float, str]], T_tcp_tool: Array, hull_tool: Array,
                         table_height_m: float, admissible_tool: Callable[[Array], bool] | None,
                         cfg: PresentationConfig) -> str:
    """Geometry first (no IK): the held tool (``T_tcp_tool`` (4, 4), hull (N, 3) [m] in the
    tool frame) above the table by ``path_table_clearance_m`` at every sample of ``way``,
    and ``admissible_tool`` on the "move" leg. Returns the reason to refuse, or ""."""
    for k, (T, _, leg) in enumerate(way):
        T_tool = T @ T_tcp_tool
        low = float((hull_tool @ T_tool[:3, :3].T + T_tool[:3, 3])[:, 2].min())
        if low < table_height_m + cfg.path_table_clearance_m:
            return f"the tool would dip to {1000 * (low - table_height_m):.0f} mm above the table on the way"
        if leg == "move" and admissible_tool is not None and not admissible_tool(T_tool):
            return "the tool would break the strategy's rule on the way"
    return ""


def _track_sample(ik: DampedLeastSquaresIK, q: Array, T_prev: Array, T: Array, k: int, n: int,
                  cfg: PresentationConfig) -> tuple[Array, str]:
    """Follow the way from ``q`` (6,) [rad], reached at the previous sample ``T_prev`` (4, 4),
    to its sample ``k`` of ``n``, ``T`` (4, 4), with ``track_steps`` control-rate IK steps.
    Returns (q there, the reason to refuse or "": the wrist passing its singularity, or, on
    a large joint change, a sub-step's refusal)."""
    q_prev = q.copy()
    for _ in range(cfg.track_steps):
        q, _, _ = ik.step(q, T)
    jump = float(np.max(np.abs(q - q_prev)))
    if jump > cfg.max_sample_jump_rad:
        q, why = _track_in_substeps(ik, q_prev, T_prev, T, jump, k, n, cfg)
        if why:
            return q, why
    if np.sin(q[4]) * np.sin(q_prev[4]) < 0.0:
        return q, (f"the wrist passes its singularity on the way (q5 {np.degrees(q_prev[4]):.0f} -> "
                   f"{np.degrees(q[4]):.0f} deg, sample {k + 1}/{n})")
    return q, ""


def _track_in_substeps(ik: DampedLeastSquaresIK, q_prev: Array, T_prev: Array, T: Array, jump: float, k: int, n: int,
                       cfg: PresentationConfig) -> tuple[Array, str]:
    """A large joint change ``jump`` [rad] between two samples may leap over the wrist's
    singularity or the elbow's fold that the episode's tracker, moving continuously, passes
    through: follow the step from ``q_prev`` at ``T_prev`` to ``T`` again in up to
    ``max_substeps`` sub-steps and check each. Returns (q, the reason to refuse or "")."""
    s5 = np.sin(cfg.wrist_singular_rad)
    n_sub = min(int(np.ceil(jump / cfg.max_sample_jump_rad)), cfg.max_substeps)
    q = q_prev.copy()
    for j in range(1, n_sub + 1):
        a = j / n_sub
        T_j = make_T(_slerp_R(T_prev[:3, :3], T[:3, :3], a), T_prev[:3, 3] + a * (T[:3, 3] - T_prev[:3, 3]))
        q_j = q.copy()
        for _ in range(cfg.track_steps):
            q, _, _ = ik.step(q, T_j)
        if abs(q[2]) > cfg.elbow_max_rad:
            return q, f"the elbow would fold to {np.degrees(q[2]):.0f} deg on the way (sample {k + 1}/{n})"
        if abs(np.sin(q[4])) < s5 or np.sin(q[4]) * np.sin(q_j[4]) < 0.0:
            return q, (f"the wrist passes its singularity on the way (q5 {np.degrees(q_j[4]):.0f} -> "
                       f"{np.degrees(q[4]):.0f} deg, sample {k + 1}/{n})")
    return q, ""


def _arm_refusal(ik: DampedLeastSquaresIK, q: Array, q_prev: Array, T: Array, dt: float, k: int, n: int,
                 dq_max: Array, cfg: PresentationConfig) -> str:
    """The arm at sample ``k`` of ``n`` (TCP target ``T`` (4, 4), reached at ``q`` (6,) [rad]
    from ``q_prev`` in ``dt`` [s]): its tracking residual within ``path_tol_m`` /
    ``path_tol_rad``, the elbow unfolded, the wrist off its singularity, the joint speeds
    within ``dq_max`` (6,) [rad/s]. Returns the reason to refuse, or ""."""
    _, pe, re = ik.step(q, T)
    if pe > cfg.path_tol_m or re > cfg.path_tol_rad:
        return (f"the arm would lag its target on the way ({pe * 1000:.0f} mm, {np.degrees(re):.0f} deg at "
                f"sample {k + 1}/{n})")
    if abs(q[2]) > cfg.elbow_max_rad:
        return (f"the elbow would fold to {np.degrees(q[2]):.0f} deg on the way (the forearm meets the "
                f"upper arm beyond {np.degrees(cfg.elbow_max_rad):.0f})")
    if abs(np.sin(q[4])) < np.sin(cfg.wrist_singular_rad):
        return f"the wrist passes its singularity on the way (q5 = {np.degrees(q[4]):.0f} deg)"
    speed = np.abs(q - q_prev) / max(dt, 1e-6)
    if np.any(speed > dq_max):
        j = int(np.argmax(speed / dq_max))
        return f"joint {j + 1} would need {speed[j]:.1f} rad/s on the way (limit {dq_max[j]:.1f})"
    return ""


def _clearance_refusal(ik: DampedLeastSquaresIK, q: Array, T: Array, k: int, n: int, cfg: PresentationConfig,
                       T_tcp_tool: Array | None, hull_tool: Array | None, table_height_m: float | None) -> str:
    """The arm at sample ``k`` of ``n`` (``q`` (6,) [rad], TCP at ``T`` (4, 4)) clear of
    itself and the table: the wrist links ``wrist_above_table_m`` over the table (when its
    height is given), the gripper off the forearm, and the held tool (``T_tcp_tool`` (4, 4),
    hull (N, 3) [m], when given) off the arm's links. Returns the reason to refuse, or ""."""
    if table_height_m is not None:
        low = float(body_points(ik, q, _ABOVE_TABLE)[:, 2].min())
        if low < table_height_m + cfg.wrist_above_table_m:
            return (f"the wrist would come {1000 * (low - table_height_m):.0f} mm above the table on the way "
                    f"(sample {k + 1}/{n})")
    if gripper_meets_arm(ik, q, cfg.gripper_arm_clear_m):
        return f"the gripper would meet the forearm on the way (sample {k + 1}/{n})"
    if T_tcp_tool is not None:
        T_tool = T @ T_tcp_tool
        if tool_meets_arm(ik, q, hull_tool @ T_tool[:3, :3].T + T_tool[:3, 3], cfg.arm_radius_m):
            return f"the tool would meet the arm's links on the way (sample {k + 1}/{n})"
    return ""


def _joint_turn_way(ik: DampedLeastSquaresIK, q_lift: Array, T_world_tcp_lift: Array, T_world_tcp_present: Array,
                    q_present: Array, dq_max: Array, cfg: PresentationConfig, T_tcp_tool: Array, hull_tool: Array,
                    table_height_m: float, admissible_tool: Callable[[Array], bool] | None,
                    sample_check: Callable[[int, int, Array, Array, str], str] | None = None,
                    way_check: Callable[[list], str] | None = None):
    """The joint-space turn above the grasp and the translation after it (see
    ``PresentationConfig.joint_turn``); ``way_check(way)``, when given, may refuse the
    translation (a reason, or ""). Returns (ok, reason, q at the presentation, q_turn)."""
    why = "no inverse-kinematics solution for the delivery orientation above the grasp"
    tried: list[Array] = []
    for rise, seed in ((r, q) for r in cfg.joint_turn_rises_m for q in (q_lift, q_present)):
        T_turn = make_T(T_world_tcp_present[:3, :3], T_world_tcp_lift[:3, 3] + np.array([0.0, 0.0, rise]))
        move = [w for w in way_to_presentation(T_turn, T_world_tcp_present, True, cfg) if w[2] == "move"]
        sol = ik.solve(T_turn, [seed])
        if not sol.ok or any(np.max(np.abs(sol.q - q)) < 1e-3 for q in tried):
            continue
        tried.append(sol.q)
        if abs(np.sin(sol.q[4])) < np.sin(cfg.wrist_singular_rad):
            why = f"the turned configuration is at the wrist's singularity (q5 {np.degrees(sol.q[4]):.0f} deg)"
            continue
        ok, why = check_joint_turn(ik, q_lift, sol.q, cfg, T_tcp_tool, hull_tool, table_height_m)
        if not ok:
            continue
        if way_check is not None:
            why = way_check([(T_turn, 0.0, "turn")] + move)
            if why:
                continue
        ok, why, q_end = check_way(ik, sol.q, move, dq_max, cfg, T_tcp_tool, hull_tool, table_height_m, admissible_tool,
                                   sample_check)
        if ok:
            return True, "", q_end, sol.q
    return False, why, q_lift, None

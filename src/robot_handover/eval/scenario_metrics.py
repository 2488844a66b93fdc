"""The metrics :func:`robot_handover.eval.scenarios.run_scenario` adds to an episode's
record from the trace and the cell's truth: paper 003's transfer, the located pose's
error, 000's in-hand adjustment, the handover cycle as the person lives it, the injected
knock, and the planner's prediction of the receiver's grasp."""

from __future__ import annotations

import numpy as np

from robot_handover.episode.runner import EpisodeResult
from robot_handover.eval.grasp_prediction import grasp_prediction_metrics
from robot_handover.eval.scenario_config import ScenarioConfig
from robot_handover.sim.cell import SimCell


def add_cell_metrics(result: EpisodeResult, cell: SimCell, tool, cfg: ScenarioConfig) -> None:
    """Add the metrics of this module to ``result.metrics``, in this order (the record keeps
    it): transfer, perception, in-hand adjustment, cycle, knock, grasp prediction."""
    result.metrics.update(_transfer_metrics(result, tool.mass_kg * 9.81))
    result.metrics.update(_perception_metrics(result, tool))
    result.metrics.update(_in_hand_metrics(result, tool, cfg))
    result.metrics.update(_cycle_metrics(result, cell, tool))
    result.metrics.update(_knock_metrics(cell, result))
    result.metrics.update(grasp_prediction_metrics(cell, tool))


def _cycle_metrics(result: EpisodeResult, cell: SimCell, tool) -> dict:
    """The handover cycle as the person lives it [s]: from the receiver's open palm (the
    cell's truth, not the robot's detection) to the receiver holding the tool (carrying its
    whole weight, or holding it alone), and the detection delay of the gesture."""
    tr = result.trace
    out: dict = {}
    t_gesture = next((t for t, e in cell.events if e.startswith("receiver_gesture")), None)
    if t_gesture is not None:
        out["gesture_time_s"] = float(t_gesture)
        if "gesture_detected_s" in result.metrics:
            out["gesture_detection_delay_s"] = float(result.metrics["gesture_detected_s"] - t_gesture)
    if "truth_receiver_load_z_n" not in tr or not len(tr["t"]):
        return out
    W = tool.mass_kg * 9.81
    holds = (np.asarray(tr["truth_receiver_load_z_n"]) >= 0.95 * W) | (np.asarray(tr["truth_receiver_holds"]) > 0.5)
    t = np.asarray(tr["t"])
    if np.any(holds):
        t_hold = float(t[np.argmax(holds)])
        out["receiver_holds_time_s"] = t_hold
        start = t_gesture if t_gesture is not None else next(
            (p["start_s"] for p in result.phases if p["name"] == "transport"), None)
        if start is not None:
            out["cycle_time_s"] = t_hold - float(start)
    return out


def _transfer_metrics(result: EpisodeResult, weight_n: float) -> dict:
    """Paper 003's transfer metrics from the trace (the receiver's load is measured on the
    simulated grasp constraint, as the paper measured it with a sensor in the object)."""
    from robot_handover.eval.transfer_metrics import episode_transfer_metrics

    tr = result.trace
    if "truth_receiver_load_z_n" not in tr or "tool_pos" not in tr or len(tr["t"]) < 2:
        return {}
    release_t = result.metrics.get("release_time_s")
    # An instrumented object's load cell has a limited bandwidth (the 003 set-up sampled at
    # 100 Hz); a 2nd-order 30 Hz low-pass keeps single-tick contact impulses of the opening
    # fingers from counting as receiver load.
    from scipy.signal import butter, sosfilt

    dt = float(np.median(np.diff(tr["t"])))
    sos = butter(2, 30.0, fs=1.0 / dt, output="sos")
    load = tr["truth_receiver_load_z_n"]
    load_f = sosfilt(sos, load - load[0]) + load[0]
    from robot_handover.eval.transfer_metrics import TransferMetricsConfig

    config = TransferMetricsConfig.for_weight(weight_n)
    out = episode_transfer_metrics(tr["t"], load_f, tr["tool_pos"][:, 2], release_t, _bump_flags(tr), weight_n, config)
    if release_t is not None:
        out["tool_accel_peak_before_release_m_s2"] = _accel_peak_before(tr["t"], tr["tool_pos"], release_t,
                                                                         config.bump_window_s)
    if release_t is None:
        out["merl_percent"] = None
    # In the cell the receiver carries the tool away (and down to its resting hand), so a
    # fall is judged by the simulator instead of by height alone: after the release,
    # nobody holds the tool.
    if release_t is not None and "truth_receiver_holds" in tr:
        robot_holds = tr["truth_robot_holds"][-1] > 0.5 if "truth_robot_holds" in tr else False
        out["dropped"] = bool(tr["truth_receiver_holds"][-1] < 0.5 and not robot_holds)
    return out


def _bump_flags(tr: dict) -> np.ndarray:
    """(N,) bool: the held tool bumps - it or its gripper touches an obstacle, or an injected
    knock acts on it (the trace's ``truth_tool_bump``, ``sim.truth.SimMonitor``). A trace
    without the channel (a monitor that does not record it) has no bump."""
    b = tr.get("truth_tool_bump")
    return np.zeros(len(tr["t"]), bool) if b is None else np.asarray(b, float) > 0.5


def tool_accel_m_s2(t, tool_pos) -> np.ndarray:
    """(N,) the tool's acceleration magnitude [m/s^2]: second differences of its true
    position (N, 3) [m] at the time stamps (N,) [s], low-passed at 25 Hz (zero phase)."""
    from scipy.signal import butter, sosfiltfilt

    t, p = np.asarray(t, float), np.asarray(tool_pos, float)
    if len(t) < 16:
        return np.zeros(len(t))
    dt = float(np.median(np.diff(t)))
    a = np.gradient(np.gradient(p, dt, axis=0), dt, axis=0)
    sos = butter(2, 25.0, fs=1.0 / dt, output="sos")
    return np.linalg.norm(sosfiltfilt(sos, a, axis=0), axis=1)


def _accel_peak_before(t, tool_pos, release_t: float, window_s: float) -> float:
    """A diagnostic, not a bump: the tool's peak acceleration [m/s^2] within ``window_s``
    [s] before the release (the receiver's take of a heavy tool reaches 3-4 m/s^2, 003's
    guard threshold, without anything hitting it)."""
    t = np.asarray(t, float)
    a = tool_accel_m_s2(t, tool_pos)
    w = (t >= release_t - window_s) & (t <= release_t)
    return float(np.max(a[w])) if np.any(w) else 0.0


def _knock_metrics(cell: SimCell, result: EpisodeResult) -> dict:
    """The injected knock (``CellConfig.knock``): what it did, and whether the receiver was
    already taking the tool when it came; empty without one."""
    k = getattr(cell, "knock", None)
    if k is None:
        return {}
    out = k.summary()
    tr = result.trace
    if k.t_start is not None and "truth_receiver_taking" in tr and len(tr["t"]):
        i = min(int(np.searchsorted(tr["t"], k.t_start)), len(tr["t"]) - 1)
        out["receiver_taking_at_knock"] = bool(tr["truth_receiver_taking"][i] > 0.5)
    return out


def _in_hand_metrics(result: EpisodeResult, tool, cfg: ScenarioConfig) -> dict:
    """000's in-hand adjustment in the cell: the rotation [deg] the receiver needs to turn
    the tool, as its hand took it (the first tick it holds the tool), to the nearest
    start-of-use orientation of the task's contact-pose class; empty when the episode has
    no task or the receiver never held the tool."""
    task = cfg.episode.task
    tr = result.trace
    held = np.asarray(tr.get("truth_receiver_holds", []))
    if not task or "tool_quat" not in tr or not held.size or not np.any(held > 0.5):
        return {}
    from robot_handover.geometry import quat_to_R
    from robot_handover.planning.in_hand import usage_adjustment_deg
    from robot_handover.skills.usage import skill_for

    Tm = None if cfg.episode.T_world_manipulandum is None else np.asarray(cfg.episode.T_world_manipulandum, float)
    try:
        u = skill_for(task, tool, Tm)
    except (KeyError, ValueError, FileNotFoundError):
        return {}
    from robot_handover.perception.symmetry import tool_symmetries

    i = int(np.argmax(held > 0.5))
    R_held = quat_to_R(tr["tool_quat"][i])
    # Modulo the tool's shape symmetry, as the located pose's error: a hammer held half a
    # turn about its axis (its two faces swapped) is the same tool in the receiver's hand.
    adj = min(usage_adjustment_deg(u, R_held @ np.asarray(S, float)[:3, :3]) for S in tool_symmetries(tool))
    return {"in_hand_adjustment_deg": float(adj), "in_hand_measured_at_s": float(tr["t"][i])}


def _perception_metrics(result: EpisodeResult, tool) -> dict:
    """The located pose's error against the truth, the rotation modulo the tool's shape
    symmetry (a round handle's roll is not an error) [m, deg]."""
    ev = next((e for e in result.events if e.get("event") == "tool_located"), None)
    if ev is None or "T_world_tool_est" not in ev or "T_world_tool_true" not in ev or ev.get("source") == "ground_truth":
        return {}
    from robot_handover.perception.symmetry import pose_error, tool_symmetries

    dt, dr = pose_error(np.asarray(ev["T_world_tool_est"]), np.asarray(ev["T_world_tool_true"]), tool_symmetries(tool))
    return {"tool_pose_error_m": dt, "tool_pose_error_deg": float(np.degrees(dr)),
            "perception_wall_time_s": ev.get("total_s")}

"""The benchmark protocol: success, and the first failing check in a fixed order.

R2HandoverSim scores a handover by the first failing check among Stability, Plan,
Reach, Affordance and Safe; this protocol keeps that idea, orders the checks along
the episode and adds perception, transfer and time. Every check reads only the
episode record (``episode.json`` content) and its trace (``trace.npz`` columns,
:mod:`robot_handover.eval.record`) written by ``eval.scenarios.run_scenario``, so a
result can be re-scored from the files on disk.

=========== ========================================================================
check       fails when (thresholds in :class:`ProtocolConfig`, each with its source)
=========== ========================================================================
perception  the episode ended ``perception_failed``/``receiver_lost``, or the located
            tool pose is off by more than 15 mm or 10 deg (``perception_*``)
plan        no feasible grasp/presentation (``grasp_infeasible``, ``unreachable``,
            ``transport_refused``) or a planned motion could not be tracked before the
            transfer (``ik_failed``; from the transfer on it is a transfer failure)
stability   the grasp failed or the tool dropped before the transfer, or the tool
            moved in the grasp by more than 10 mm or 10 deg between the start of the
            transport and the receiver's grasp (trace ``tool_*`` vs ``tcp_*``; rotation
            modulo the tool's shape symmetries)
reach       at the handover the handle centre is farther than the receiver's
            comfortable reach (0.45 m) from the palm's rest position
affordance  a robot geom touches the tool's handle at the handover (trace
            ``truth_finger_handle_contacts``)
safety      a robot link touched the receiver (``contact_with_receiver`` or a zero
            robot-receiver distance), or the hazardous part pointed at the palm
            (within 45 deg, closer than 0.30 m) between transport and release
transfer    the tool dropped in or after the transfer, was released while nobody
            held it, or the gripper opened before the receiver's hand had closed on it
time        a phase timed out, or the handover (episode start to release) took more
            than 30 s of simulated time
=========== ========================================================================

The *handover moment* is the first tick the receiver's hand is closed on the
handle (``truth_receiver_taking``), else the start of the ``transfer`` phase.
A check that cannot be evaluated because the episode ended earlier is ``None``
(not run); the first failing check is the first ``False`` in the order above.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from robot_handover.episode.runner import PHASES

CHECKS: tuple[str, ...] = ("perception", "plan", "stability", "reach", "affordance", "safety", "transfer", "time")

#: Which check an episode's own failure reason (``episode.failures.FAILURES``) belongs to;
#: ``dropped`` and ``ik_failed`` are split by phase (before the transfer: stability / plan;
#: from it on, the retreat included: transfer).
FAILURE_CHECK: dict[str, str] = {
    "perception_failed": "perception",
    "receiver_lost": "perception",
    "grasp_infeasible": "plan",
    "ik_failed": "plan",
    "unreachable": "plan",
    "transport_refused": "plan",
    "grasp_failed": "stability",
    "dropped": "stability",
    "contact_with_receiver": "safety",
    "released_without_receiver": "transfer",
    "pulled_out": "transfer",
    "timeout": "time",
}


@dataclass(frozen=True)
class ProtocolConfig:
    """The protocol's thresholds.

    Attributes:
        perception_max_m / perception_max_deg: located-pose error allowed [m, deg]; the
            perception study's 95th-percentile targets (``eval.studies.perception_study``:
            15 mm, 10 deg), the error the grasp planner's margins absorb.
        stability_max_m / stability_max_deg: motion of the tool in the grasp allowed
            between the start of the transport and the receiver's grasp [m, deg]. 10 mm
            is under half the 2F-85 pad length (22 mm), so the pads still hold the part
            the plan chose; 10 deg is the in-hand slip the presentation study reports as a
            visible turn of the tool in the pads (``slip_carry_deg``). Our choice: R2HandoverSim
            does not publish its stability threshold.
        reach_max_m: the receiver's comfortable reach from the palm's rest position [m]:
            the simulated receiver reaches only for a handle within
            ``CellConfig.reach_radius_m`` (0.45 m) of its resting palm, a forearm-and-hand
            reach without leaning (adult forearm + hand ~0.45 m, anthropometric tables).
        hazard_cone_deg / hazard_near_m: the hazardous part "points at the hand" when the
            angle between its direction (handle centre -> functional centre) and the line
            to the palm is below this [deg] while the palm is within ``hazard_near_m`` [m]
            of it; our reading of 001's "danger part kept away from the person" (001 gives
            no angle); ``planning.strategies.hazard_angle_deg`` measures it.
        time_limit_s: the longest handover (episode start to release) [s] of simulated time;
            the episode's own phase limits (transport 20 s, transfer 8 s, ``EpisodeConfig``)
            also count. 30 s is about twice the default episode's 14-18 s.
    """

    perception_max_m: float = 0.015
    perception_max_deg: float = 10.0
    stability_max_m: float = 0.010
    stability_max_deg: float = 10.0
    reach_max_m: float = 0.45
    hazard_cone_deg: float = 45.0
    hazard_near_m: float = 0.30
    time_limit_s: float = 30.0


@dataclass(frozen=True)
class CheckResult:
    """One check: passed (None: not evaluated), the measured value, the threshold, when [s]."""

    name: str
    passed: bool | None
    value: float | None = None
    threshold: float | None = None
    t_s: float | None = None
    detail: str = ""


@dataclass(frozen=True)
class ProtocolResult:
    """The protocol's verdict on one episode."""

    success: bool
    first_failure: str | None
    checks: tuple[CheckResult, ...]

    def failure_time_s(self) -> float | None:
        """When the first failing check failed [s] (None for a success)."""
        for c in self.checks:
            if c.name == self.first_failure:
                return c.t_s
        return None

    def to_dict(self) -> dict:
        """The verdict as JSON-safe values (a non-finite measurement becomes None)."""
        def clean(v):
            return None if isinstance(v, float) and not np.isfinite(v) else v

        return {"success": self.success, "first_failure": self.first_failure,
                "checks": [{k: clean(v) for k, v in asdict(c).items()} for c in self.checks]}


def _phase_start(record: dict, name: str) -> float | None:
    return next((p["start_s"] for p in record.get("phases", []) if p["name"] == name), None)


def _failure_event_t(record: dict) -> float | None:
    return next((e["t"] for e in record.get("events", []) if e.get("event") == "failure"), None)


def _quat_R(q: np.ndarray) -> np.ndarray:
    from robot_handover.geometry import quat_to_R

    return quat_to_R(np.asarray(q, float))


class _Episode:
    """The record and trace of one episode, with the moments the checks use."""

    def __init__(self, record: dict, trace: dict) -> None:
        self.rec, self.tr = record, trace
        self.t = np.asarray(trace.get("t", np.zeros(0)), float)
        self.failure = record.get("failure")
        self.t_fail = _failure_event_t(record)
        self.phase = np.asarray(trace.get("phase", np.zeros(0)), int)
        taking = np.asarray(trace.get("truth_receiver_taking", np.zeros(0)))
        self.i_take = int(np.argmax(taking > 0.5)) if taking.size and np.any(taking > 0.5) else None
        ks = np.nonzero(self.phase >= PHASES.index("transfer"))[0]
        self.i_transfer = int(ks[0]) if ks.size else None
        self.i_handover = self.i_take if self.i_take is not None else self.i_transfer
        ks = np.nonzero(self.phase == PHASES.index("transport"))[0]
        self.i_transport = int(ks[0]) if ks.size else None
        self.release_t = record.get("metrics", {}).get("release_time_s")

    def failed_in(self, check: str) -> bool:
        if self.failure is None:
            return False
        if self.failure in ("dropped", "ik_failed"):
            # By phase: before the transfer a drop is a grasp that did not hold and an
            # untrackable motion a plan that was not executable; from the transfer on
            # (the retreat from the receiver's hand included) both end the transfer.
            in_transfer = self.t_fail is not None and self.i_transfer is not None and self.t_fail >= self.t[self.i_transfer]
            before = "stability" if self.failure == "dropped" else "plan"
            return check == ("transfer" if in_transfer else before)
        return FAILURE_CHECK.get(self.failure) == check

    def index_at(self, t: float) -> int:
        return int(min(np.searchsorted(self.t, t), len(self.t) - 1))


def _perception(ep: _Episode, cfg: ProtocolConfig) -> CheckResult:
    if ep.failed_in("perception"):
        return CheckResult("perception", False, t_s=ep.t_fail, detail=ep.rec.get("failure_detail", ""))
    m = ep.rec.get("metrics", {})
    dm, dd = m.get("tool_pose_error_m"), m.get("tool_pose_error_deg")
    if dm is None or dd is None:
        return CheckResult("perception", True, 0.0, cfg.perception_max_m, detail="ground-truth pose")
    ok = dm <= cfg.perception_max_m and dd <= cfg.perception_max_deg
    t0 = float(ep.t[0]) if ep.t.size else 0.0
    return CheckResult("perception", ok, float(dm), cfg.perception_max_m, t0,
                       f"pose error {dm * 1000:.1f} mm, {dd:.1f} deg (limits {cfg.perception_max_m * 1000:.0f} mm, "
                       f"{cfg.perception_max_deg:.0f} deg)")


def _plan(ep: _Episode, cfg: ProtocolConfig) -> CheckResult:
    if ep.failed_in("plan"):
        return CheckResult("plan", False, t_s=ep.t_fail, detail=f"{ep.failure}: {ep.rec.get('failure_detail', '')}")
    return CheckResult("plan", True)


def _in_grasp_motion(ep: _Episode, tool) -> tuple[float, float, float] | None:
    """Largest motion of the tool in the TCP frame from the transport's start to the
    receiver's grasp (or the release, or the end): (metres, degrees, at time [s]).

    The translation is that of the tool's bounding-box centre; the rotation is taken
    modulo the tool's shape symmetries (``perception.symmetry.tool_symmetries``: a
    round shaft rolling about its own axis in the pads does not move the tool's shape)."""
    from robot_handover.perception.symmetry import tool_symmetries

    tr = ep.tr
    if ep.i_transport is None or not all(k in tr for k in ("tool_pos", "tool_quat", "tcp_pos", "tcp_quat")):
        return None
    end = ep.i_take if ep.i_take is not None else (ep.index_at(ep.release_t) if ep.release_t is not None else len(ep.t) - 1)
    ks = np.arange(ep.i_transport, max(end, ep.i_transport) + 1)
    ks = np.unique(np.append(ks[::5], ks[-1]))
    c_tool = np.asarray(tool.bounds_m(), float).mean(axis=0)
    R_sym = np.stack([np.asarray(S, float)[:3, :3] for S in tool_symmetries(tool)])

    def rel(k: int) -> tuple[np.ndarray, np.ndarray]:
        R_tcp, R_tool = _quat_R(tr["tcp_quat"][k]), _quat_R(tr["tool_quat"][k])
        return R_tcp.T @ (R_tool @ c_tool + tr["tool_pos"][k] - tr["tcp_pos"][k]), R_tcp.T @ R_tool

    p0, R0 = rel(int(ks[0]))
    R0_sym = R0[None] @ R_sym  # the equivalent reference orientations (n, 3, 3)
    best_m, best_deg, best_t = 0.0, 0.0, float(ep.t[ks[0]])
    for k in ks.tolist():
        p, R = rel(k)
        dp = float(np.linalg.norm(p - p0))
        cos = (np.einsum("ij,nij->n", R, R0_sym) - 1.0) / 2.0
        ang = float(np.degrees(np.arccos(np.clip(cos.max(), -1.0, 1.0))))
        if dp > best_m or ang > best_deg:
            best_m, best_deg, best_t = max(dp, best_m), max(ang, best_deg), float(ep.t[k])
    return best_m, best_deg, best_t


def _stability(ep: _Episode, cfg: ProtocolConfig, tool) -> CheckResult:
    if ep.failed_in("stability"):
        return CheckResult("stability", False, t_s=ep.t_fail, detail=f"{ep.failure}: {ep.rec.get('failure_detail', '')}")
    motion = _in_grasp_motion(ep, tool)
    if motion is None:
        return CheckResult("stability", None, detail="the episode ended before the transport")
    dm, dd, t = motion
    ok = dm <= cfg.stability_max_m and dd <= cfg.stability_max_deg
    return CheckResult("stability", ok, dm, cfg.stability_max_m, t,
                       f"tool moved {dm * 1000:.1f} mm, {dd:.1f} deg in the grasp (limits "
                       f"{cfg.stability_max_m * 1000:.0f} mm, {cfg.stability_max_deg:.0f} deg)")


def _handle_centre_world(ep: _Episode, k: int, tool) -> np.ndarray:
    from robot_handover.planning.strategies import handle_centre_tool

    return _quat_R(ep.tr["tool_quat"][k]) @ handle_centre_tool(tool) + ep.tr["tool_pos"][k]


def _reach(ep: _Episode, cfg: ProtocolConfig, tool) -> CheckResult:
    if ep.i_handover is None or "palm_pos" not in ep.tr or "tool_pos" not in ep.tr:
        return CheckResult("reach", None, detail="no handover moment")
    k = ep.i_handover
    palms = np.asarray(ep.tr["palm_pos"], float)
    seen = np.flatnonzero(np.all(np.isfinite(palms), axis=1))
    if seen.size == 0:
        return CheckResult("reach", None, detail="the receiver's palm was never seen")
    # The resting palm: the first one the trace has (the hand tracker's first frames come
    # some ticks into the episode; the trace's first rows are NaN until then).
    p_rest = palms[int(seen[0])]
    d = float(np.linalg.norm(_handle_centre_world(ep, k, tool) - p_rest))
    return CheckResult("reach", d <= cfg.reach_max_m, d, cfg.reach_max_m, float(ep.t[k]),
                       f"handle {d:.2f} m from the resting palm (limit {cfg.reach_max_m:.2f} m)")


def _affordance(ep: _Episode, cfg: ProtocolConfig) -> CheckResult:
    col = ep.tr.get("truth_finger_handle_contacts")
    if ep.i_handover is None or col is None:
        return CheckResult("affordance", None, detail="no handover moment" if col is not None else
                           "trace has no truth_finger_handle_contacts")
    k = ep.i_handover
    n = float(col[k])
    return CheckResult("affordance", n == 0, n, 0.0, float(ep.t[k]),
                       f"{n:.0f} robot contact(s) on the handle at the handover")


def _hazard(ep: _Episode, cfg: ProtocolConfig, tool) -> CheckResult | None:
    """The hazard check over transport and transfer up to the release (None: passes)."""
    from robot_handover.geometry import make_T
    from robot_handover.planning.strategies import functional_centre_tool, hazard_angle_deg, hazard_centre_tool

    tr = ep.tr
    if hazard_centre_tool(tool) is None or ep.i_transport is None or "palm_pos" not in tr:
        return None
    end = ep.index_at(ep.release_t) if ep.release_t is not None else len(ep.t) - 1
    c_f_tool = functional_centre_tool(tool)
    worst = None
    for k in range(ep.i_transport, end + 1, 5):
        palm = tr["palm_pos"][k]
        if not np.all(np.isfinite(palm)):
            continue
        T = make_T(_quat_R(tr["tool_quat"][k]), tr["tool_pos"][k])
        dist = float(np.linalg.norm(T[:3, :3] @ c_f_tool + T[:3, 3] - palm))
        if dist >= cfg.hazard_near_m:
            continue
        ang = hazard_angle_deg(tool, T, palm)
        if ang < cfg.hazard_cone_deg and (worst is None or ang < worst[0]):
            worst = (ang, dist, float(ep.t[k]))
    if worst is None:
        return None
    ang, dist, t = worst
    return CheckResult("safety", False, ang, cfg.hazard_cone_deg, t,
                       f"hazardous part pointed {ang:.0f} deg off the palm at {dist:.2f} m "
                       f"(limit {cfg.hazard_cone_deg:.0f} deg within {cfg.hazard_near_m:.2f} m)")


def _safety(ep: _Episode, cfg: ProtocolConfig, tool) -> CheckResult:
    if ep.failed_in("safety"):
        return CheckResult("safety", False, 0.0, 0.0, ep.t_fail, ep.rec.get("failure_detail", ""))
    dmin = ep.rec.get("metrics", {}).get("min_robot_receiver_distance_m")
    if dmin is not None and dmin <= 0.0:
        return CheckResult("safety", False, 0.0, 0.0, None, "robot-receiver distance reached zero")
    hz = _hazard(ep, cfg, tool)
    if hz is not None:
        return hz
    return CheckResult("safety", True, dmin, 0.0, detail="" if dmin is None else f"closest approach {dmin * 100:.1f} cm")


def _transfer(ep: _Episode, cfg: ProtocolConfig) -> CheckResult:
    if ep.failed_in("transfer"):
        return CheckResult("transfer", False, t_s=ep.t_fail, detail=f"{ep.failure}: {ep.rec.get('failure_detail', '')}")
    m = ep.rec.get("metrics", {})
    if m.get("dropped"):
        return CheckResult("transfer", False, t_s=float(ep.t[-1]), detail="the tool fell after the release")
    if ep.release_t is None:
        return CheckResult("transfer", None, detail="no release")
    taking = ep.tr.get("truth_receiver_taking")
    if taking is not None:
        k = ep.index_at(ep.release_t)
        if taking[k] < 0.5:
            return CheckResult("transfer", False, 0.0, 1.0, float(ep.release_t),
                               "the gripper released before the receiver's hand closed on the tool")
    return CheckResult("transfer", True, t_s=float(ep.release_t))


def _time(ep: _Episode, cfg: ProtocolConfig) -> CheckResult:
    if ep.failed_in("time"):
        return CheckResult("time", False, t_s=ep.t_fail, detail=ep.rec.get("failure_detail", ""))
    if ep.release_t is None:
        return CheckResult("time", None, detail="no release")
    return CheckResult("time", ep.release_t <= cfg.time_limit_s, float(ep.release_t), cfg.time_limit_s,
                       float(ep.release_t), f"released at {ep.release_t:.1f} s (limit {cfg.time_limit_s:.0f} s)")


def evaluate(record: dict, trace: dict, tool, cfg: ProtocolConfig = ProtocolConfig()) -> ProtocolResult:
    """Score one episode: every check of :data:`CHECKS` in order, success, first failure.

    Args:
        record: the ``episode.json`` content. trace: the trace columns (``trace.npz``).
        tool: the episode's ``ToolModel`` (handle and hazard geometry).
    """
    ep = _Episode(record, trace)
    checks = (_perception(ep, cfg), _plan(ep, cfg), _stability(ep, cfg, tool), _reach(ep, cfg, tool),
              _affordance(ep, cfg), _safety(ep, cfg, tool), _transfer(ep, cfg), _time(ep, cfg))
    first = next((c.name for c in checks if c.passed is False), None)
    if first is None and record.get("failure"):
        # An episode failure the map above does not know: count it where the episode says.
        first = "time" if record["failure"] == "timeout" else "transfer"
    success = first is None and bool(record.get("success"))
    return ProtocolResult(success, first, checks)

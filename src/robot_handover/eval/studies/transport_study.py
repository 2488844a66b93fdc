"""The perturbed-handover study of paper 002 (§5.2, §5.3) for the reactive DMP transport.

Each episode couples a :class:`~robot_handover.control.dmp_transport.DMPTransport` to a
receiver behaviour model (:mod:`robot_handover.sim.behaviours_perturbed`) in a kinematic
loop at the control rate:

* the transport is stepped with a hand observation built from the palm position (all 21
  keypoints on the palm centre, time-stamped now: perfect tracking, like the paper's Vicon);
* the arm follows the commanded TCP pose with one step of the damped-least-squares IK per
  tick (:class:`~robot_handover.kinematics.ik.DampedLeastSquaresIK` on the UR5e + 2F-85
  kinematic model, joint steps limited to the joint speed limits), or ideally
  (``follower="ideal"``: the TCP is where it is commanded);
* the palm goes where the behaviour commands (kinematic receiver); the handle is a fixed
  point of the held tool in the TCP frame;
* an episode ends when the hands collide (palm centre within ``contact_m`` of the handle
  centre, the end of phase 3 in §5.3.2) or at ``timeout_s``.

Why not the full episode (``episode.runner``): that runs perception, grasp and release in
the MuJoCo cell; the paper's metrics concern the transport alone, and 21 x 15 box trials
plus the other scenarios need a loop of a fraction of a second per trial.

Metrics (§5.2, §5.3.2):

* task completion time: from the receiver's motion onset to hand-object contact [s];
* robot idle percentage: share of that interval with the TCP speed below
  ``idle_speed_mps`` (the paper's "V_r ~ 0"; it gives no number, we take 0.01 m/s) [%];
* speed-peak delay: time of the robot's peak speed toward the goal minus the human's [s];
* minimum palm-to-TCP distance [m];
* the three coordination curves: normalised distances against each other, normalised
  distance over time, normalised speed toward the goal over time.

Statistics as the paper's Table 2: mean and 95 % BCa bootstrap interval
(``scipy.stats.bootstrap``) and pairwise Kruskal-Wallis p-values against NR
(``scipy.stats.kruskal``).
"""

from __future__ import annotations

import functools
import json
import math
import time
from dataclasses import asdict, dataclass, field, is_dataclass
from pathlib import Path
from typing import Callable

import numpy as np
from numpy.typing import NDArray

from robot_handover.control.coupling import paper_setting
from robot_handover.control.dmp_forcing import learn_min_jerk_forcing
from robot_handover.control.dmp_transport import DMPTransport, DMPTransportConfig
from robot_handover.errors import ConfigError
from robot_handover.eval.studies.trials import guarded, write_failures
from robot_handover.geometry import make_T, R_from_axis_angle
from robot_handover.signals import HandObservation
from robot_handover.sim.behaviours_perturbed import SCENARIOS, ParticipantTraits, ReceiverSense, make_behaviour

Array = NDArray[np.float64]

#: The paper's Table 2 (box task): mean task completion [s] and robot idle [%].
PAPER_TABLE2 = {"NR": (3.514, 53.35), "R1": (4.128, 22.97), "R2": (3.774, 22.08)}


@dataclass(frozen=True)
class StudyGeometry:
    """Where things are (world frame, z up, robot base at the origin facing +x).

    Attributes:
        q_start: arm joint positions at the start of the transport [rad] (the UR5e home,
            gripper pointing down at about (0.49, 0.13, 0.34)).
        p_world_tcp_goal: TCP position at the handover pose [m].
        goal_yaw_rad: rotation of the handover pose about world z relative to the start [rad].
        p_tcp_handle: the handle centre in the TCP frame [m] (the TCP z axis is the approach
            direction, down at the start: the handle hangs 10 cm below the TCP).
        p_world_palm_start: the receiver's palm at rest, beside the table (+y) [m].
    """

    q_start: tuple[float, ...] = (-1.5708, -1.5708, 1.5708, -1.5708, -1.5708, 0.0)
    p_world_tcp_goal: tuple[float, float, float] = (0.45, 0.50, 0.40)
    goal_yaw_rad: float = math.pi / 4
    p_tcp_handle: tuple[float, float, float] = (0.0, 0.0, 0.10)
    p_world_palm_start: tuple[float, float, float] = (0.50, 0.80, 0.10)


@dataclass(frozen=True)
class TransportStudyConfig:
    """The study's protocol.

    Attributes:
        settings: controller settings (002 Table 1).
        scenarios: receiver scenarios (keys of ``behaviours_perturbed.SCENARIOS``).
        participants: simulated participants (paper: 21).
        trials_per_setting: trials per setting and scenario for each participant (paper: 5,
            in randomised order over the 15 trials).
        seed: master seed; every participant and trial derives its own generator from it.
        follower: "ik" (damped least-squares IK on the UR5e model) or "ideal".
        dt_s: control period [s] (500 Hz).
        timeout_s: longest episode [s].
        contact_m: palm-centre to handle-centre distance counted as the hands colliding [m]
            (half a palm's thickness plus a handle's radius).
        idle_speed_mps: robot TCP speed below which it counts as idle [m/s].
        transport: settings of the transport (z rotation only, as the safe strategy).
        geometry: the layout.
    """

    settings: tuple[str, ...] = ("NR", "R1", "R2")
    scenarios: tuple[str, ...] = ("straight", "stop", "push", "withdraw", "box")
    participants: int = 21
    trials_per_setting: int = 5
    seed: int = 0
    follower: str = "ik"
    dt_s: float = 0.002
    timeout_s: float = 15.0
    contact_m: float = 0.03
    idle_speed_mps: float = 0.01
    transport: DMPTransportConfig = field(default_factory=lambda: DMPTransportConfig(z_rotation_only=True))
    geometry: StudyGeometry = field(default_factory=StudyGeometry)

    def __post_init__(self) -> None:
        for s in self.settings:
            paper_setting(s)
        for s in self.scenarios:
            if s not in SCENARIOS:
                raise ConfigError(f"unknown scenario {s!r}, expected some of {sorted(SCENARIOS)}")
        if self.participants < 1 or self.trials_per_setting < 1:
            raise ConfigError(f"participants ({self.participants}) and trials_per_setting ({self.trials_per_setting}) must be >= 1")
        if self.follower not in ("ik", "ideal"):
            raise ConfigError(f"follower = {self.follower!r}, expected 'ik' or 'ideal'")


# -- followers -------------------------------------------------------------------------
class IdealFollower:
    """The TCP is where the transport commands it."""

    def __init__(self, T_world_tcp_start: Array) -> None:
        self.T = T_world_tcp_start.copy()

    def start_pose(self) -> Array:
        return self.T.copy()

    def follow(self, T_des: Array, dt: float) -> Array:
        self.T = T_des
        return T_des


class IKFollower:
    """One damped-least-squares IK step per tick on the robot's kinematic model, joint
    steps limited to ``dq_max dt``."""

    def __init__(self, q_start: Array) -> None:
        from robot_handover.kinematics.ik import DampedLeastSquaresIK

        kin = kinematic_model()
        self.ik = DampedLeastSquaresIK(kin)
        self.kin = kin
        self.q = np.asarray(q_start, float).copy()

    def start_pose(self) -> Array:
        return self.ik.fk(self.q)

    def follow(self, T_des: Array, dt: float) -> Array:
        self.q, _, _ = self.ik.step(self.q, T_des, max_dq=float(np.min(self.kin.dq_max)) * dt)
        return self.ik.fk(self.q)


@functools.lru_cache(maxsize=1)
def kinematic_model():
    """The UR5e + 2F-85 kinematic model with its base at the world origin (built once)."""
    from robot_handover.robot.description import ARM_JOINTS, DQ_MAX, GRIPPER_MAX_OPENING_M, Q_HOME, build_robot_spec, tcp_site_name
    from robot_handover.signals import KinematicModel

    model = build_robot_spec().compile()
    ids = [model.joint(j).id for j in ARM_JOINTS]
    return KinematicModel(
        model=model,
        T_world_model=np.eye(4),
        p_world_base=np.zeros(3),
        joint_names=ARM_JOINTS,
        tcp_site=tcp_site_name(),
        q_home=Q_HOME.copy(),
        q_min=np.array([model.jnt_range[i][0] for i in ids]),
        q_max=np.array([model.jnt_range[i][1] for i in ids]),
        dq_max=DQ_MAX.copy(),
        gripper_max_opening_m=GRIPPER_MAX_OPENING_M,
    )


# -- one episode -----------------------------------------------------------------------
@dataclass
class EpisodeTrace:
    """Samples of one episode (N,) or (N, 3), and what it scored."""

    setting: str
    scenario: str
    participant: int
    trial: int
    t: Array
    p_palm: Array
    p_tcp: Array
    p_handle: Array
    hold: Array
    C_t: Array
    g_hand: Array
    p_handle_goal: Array
    t_onset: float
    t_contact: float
    metrics: dict[str, float]


def _hand_obs(t: float, p: Array) -> HandObservation:
    return HandObservation(t, np.broadcast_to(p, (21, 3)), True)


def run_episode(
    setting: str,
    scenario: str,
    rng: np.random.Generator,
    cfg: TransportStudyConfig,
    traits: ParticipantTraits | None = None,
    forcing=None,
    participant: int = 0,
    trial: int = 0,
) -> EpisodeTrace:
    """One transport under one receiver behaviour; returns the trace and its metrics."""
    geo = cfg.geometry
    q_start = np.array(geo.q_start)
    follower = IKFollower(q_start) if cfg.follower == "ik" else None
    T_start = follower.start_pose() if follower is not None else _ideal_start(q_start)
    if follower is None:
        follower = IdealFollower(T_start)
    R_goal = R_from_axis_angle([0, 0, 1], geo.goal_yaw_rad) @ T_start[:3, :3]
    T_goal = make_T(R_goal, geo.p_world_tcp_goal)
    p_tcp_h = np.array(geo.p_tcp_handle)
    g_hand = T_goal[:3, :3] @ p_tcp_h + T_goal[:3, 3]
    tcfg = DMPTransportConfig(**{**asdict(cfg.transport), "setting": setting, "p_tcp_handover_point": tuple(p_tcp_h)})
    transport = DMPTransport(tcfg, paper_setting(setting), forcing=forcing)
    beh = make_behaviour(scenario, traits)
    palm = np.array(geo.p_world_palm_start, float)
    t0 = 0.0
    beh.reset(rng, palm, g_hand, t0)
    transport.reset(T_start, T_goal, t0)
    dt = cfg.dt_s
    T_tcp = T_start
    n_max = int(cfg.timeout_s / dt)
    ts, palms, tcps, handles, holds, cts = [], [], [], [], [], []
    t_contact = math.nan
    holding, in_hand = True, False
    push = np.zeros(3)
    for k in range(1, n_max + 1):
        t = t0 + k * dt
        cmd = transport.step(t, _hand_obs(t, palm), T_goal, f_ext_world_n=push)
        T_tcp = follower.follow(cmd.T_world_tcp_desired, dt)
        handle = T_tcp[:3, :3] @ p_tcp_h + T_tcp[:3, 3]
        rc = beh.command(t, ReceiverSense(t, palm, handle, holding, in_hand))
        palm = np.asarray(rc.p_world_palm_target, float)
        push = np.asarray(rc.push_force_world_n, float)
        ts.append(t)
        palms.append(palm)
        tcps.append(T_tcp[:3, 3].copy())
        handles.append(handle)
        holds.append(cmd.info["hold"])
        cts.append(cmd.info["C_t"])
        if float(np.linalg.norm(palm - handle)) <= cfg.contact_m:
            t_contact = t
            break
    tr = EpisodeTrace(
        setting, scenario, participant, trial, np.array(ts), np.array(palms), np.array(tcps), np.array(handles),
        np.array(holds), np.array(cts), g_hand, g_hand.copy(), float(beh.t_onset), t_contact, {},
    )
    tr.metrics = episode_metrics(tr, cfg.idle_speed_mps)
    return tr


def _ideal_start(q_start: Array) -> Array:
    try:
        return IKFollower(q_start).start_pose()
    except Exception as exc:  # the kinematic model needs the robot assets
        raise RuntimeError(f"cannot compute the start pose from the robot model: {exc}") from exc


# -- metrics ---------------------------------------------------------------------------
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


def summarize(values: list[float], seed: int) -> dict[str, float]:
    """Mean and 95 % BCa bootstrap interval of the finite ``values``."""
    from scipy.stats import bootstrap

    x = np.asarray([v for v in values if math.isfinite(v)], float)
    out = {"n": float(len(x)), "mean": float(np.mean(x)) if len(x) else math.nan, "ci_low": math.nan, "ci_high": math.nan}
    if len(x) >= 3 and np.ptp(x) > 0:
        res = bootstrap((x,), np.mean, confidence_level=0.95, method="BCa", n_resamples=2000, random_state=seed)
        out["ci_low"], out["ci_high"] = float(res.confidence_interval.low), float(res.confidence_interval.high)
    elif len(x):
        out["ci_low"] = out["ci_high"] = out["mean"]
    return out


def kruskal_p(a: list[float], b: list[float]) -> float:
    """Kruskal-Wallis p-value between two groups (finite values only)."""
    from scipy.stats import kruskal

    a = [v for v in a if math.isfinite(v)]
    b = [v for v in b if math.isfinite(v)]
    if len(a) < 2 or len(b) < 2 or (np.ptp(a + b) == 0):
        return math.nan
    return float(kruskal(a, b).pvalue)


# -- the study -------------------------------------------------------------------------
def _child_rng(seed: int, *keys: int) -> np.random.Generator:
    return np.random.default_rng(np.random.SeedSequence([seed, *keys]))


def run_study(cfg: TransportStudyConfig, progress: Callable[[int, int, str], None] | None = None) -> dict:
    """Run every participant x scenario x setting x trial; returns rows, traces to plot and
    the summary table."""
    forcing = learn_min_jerk_forcing(paper_setting("NR").dmp)
    rows: list[dict] = []
    examples: dict[tuple[str, str], EpisodeTrace] = {}
    total = cfg.participants * len(cfg.scenarios) * len(cfg.settings) * cfg.trials_per_setting
    done = 0
    failures: list = []
    for p in range(cfg.participants):
        traits = ParticipantTraits.sample(_child_rng(cfg.seed, p))
        for si, scen in enumerate(cfg.scenarios):
            # The settings in randomised order over the participant's trials (002 §5.3.1).
            order = [s for s in cfg.settings for _ in range(cfg.trials_per_setting)]
            _child_rng(cfg.seed, p, si, 999).shuffle(order)
            counts = {s: 0 for s in cfg.settings}
            for k, setting in enumerate(order):
                rng = _child_rng(cfg.seed, p, si, k)
                tr, fail = guarded(run_episode, setting, scen, rng, cfg, traits, forcing, p, counts[setting])
                counts[setting] += 1
                done += 1
                if fail is not None:
                    # A trial that cannot be set up (or breaks) is recorded with its reason.
                    failures.append(({"participant": p, "scenario": scen, "setting": setting, "order": k}, fail))
                    if progress is not None:
                        progress(done, total, f"participant {p + 1}/{cfg.participants} {scen} {setting} NOT RUN")
                    continue
                rows.append({"participant": p, "scenario": scen, "setting": setting, "trial": tr.trial,
                             "order": k, **tr.metrics})
                if p == 0 and (scen, setting) not in examples:
                    examples[(scen, setting)] = tr
                if progress is not None:
                    progress(done, total, f"participant {p + 1}/{cfg.participants} {scen} {setting}")
    return {"rows": rows, "examples": examples, "table": summary_table(rows, cfg), "failures": failures}


def summary_table(rows: list[dict], cfg: TransportStudyConfig) -> list[dict]:
    """Per scenario and setting: completion and idle (mean, BCa CI), delay, completion rate,
    and Kruskal-Wallis p against NR."""
    out = []
    for scen in cfg.scenarios:
        by = {s: [r for r in rows if r["scenario"] == scen and r["setting"] == s] for s in cfg.settings}
        for s in cfg.settings:
            rs = by[s]
            comp = [r["task_completion_s"] for r in rs]
            idle = [r["robot_idle_percent"] for r in rs if math.isfinite(r["task_completion_s"])]
            row = {
                "scenario": scen,
                "setting": s,
                "n": len(rs),
                "completed_percent": 100.0 * float(np.mean([r["completed"] for r in rs])) if rs else math.nan,
                "completion_s": summarize(comp, cfg.seed),
                "idle_percent": summarize(idle, cfg.seed),
                "speed_peak_delay_s": float(np.nanmean([r["speed_peak_delay_s"] for r in rs])) if rs else math.nan,
                "min_robot_hand_distance_m": float(np.nanmin([r["min_robot_hand_distance_m"] for r in rs])) if rs else math.nan,
            }
            if s != "NR" and "NR" in by:
                row["p_completion_vs_NR"] = kruskal_p([r["task_completion_s"] for r in by["NR"]], comp)
                row["p_idle_vs_NR"] = kruskal_p(
                    [r["robot_idle_percent"] for r in by["NR"] if math.isfinite(r["task_completion_s"])], idle
                )
            out.append(row)
    return out


def format_table(table: list[dict]) -> str:
    """The summary as a Markdown table, with the paper's Table 2 beside the box task."""
    lines = [
        "| scenario | setting | n | completed % | completion [s] mean [95% CI] | idle [%] mean [95% CI] | peak delay [s] | p(compl. vs NR) | p(idle vs NR) | paper compl. [s] | paper idle [%] |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in table:
        c, i = r["completion_s"], r["idle_percent"]
        paper = PAPER_TABLE2.get(r["setting"]) if r["scenario"] == "box" else None
        lines.append(
            f"| {r['scenario']} | {r['setting']} | {r['n']} | {r['completed_percent']:.0f} | "
            f"{c['mean']:.2f} [{c['ci_low']:.2f}, {c['ci_high']:.2f}] | {i['mean']:.1f} [{i['ci_low']:.1f}, {i['ci_high']:.1f}] | "
            f"{r['speed_peak_delay_s']:.2f} | {_p(r.get('p_completion_vs_NR'))} | {_p(r.get('p_idle_vs_NR'))} | "
            f"{paper[0] if paper else '-'} | {paper[1] if paper else '-'} |"
        )
    return "\n".join(lines)


def _p(v: float | None) -> str:
    if v is None:
        return "-"
    if not math.isfinite(v):
        return "n/a"
    return "<0.001" if v < 1e-3 else f"{v:.3f}"


def plot_coordination(examples: dict[tuple[str, str], EpisodeTrace], out_dir: Path) -> list[Path]:
    """One PNG per scenario with the three coordination plots (Figs 4-6) for every setting."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    paths = []
    scenarios = sorted({k[0] for k in examples}, key=list(SCENARIOS).index)
    colors = {"NR": "tab:gray", "R1": "tab:blue", "R2": "tab:orange"}
    for scen in scenarios:
        fig, ax = plt.subplots(1, 3, figsize=(15, 4.2))
        for (sc, setting), tr in examples.items():
            if sc != scen:
                continue
            c = coordination_curves(tr)
            col = colors.get(setting, None)
            ax[0].plot(c["human_progress"], c["robot_progress"], color=col, label=setting)
            ax[1].plot(c["t"], c["human_dist_norm"], color=col, label=f"{setting} human")
            ax[1].plot(c["t"], c["robot_dist_norm"], "--", color=col, label=f"{setting} robot")
            ax[2].plot(c["t"], c["human_speed_norm"], color=col, label=f"{setting} human")
            ax[2].plot(c["t"], c["robot_speed_norm"], "--", color=col, label=f"{setting} robot")
        ax[0].plot([0, 1], [0, 1], "k:", lw=0.8)
        ax[0].set(xlabel="human 1 - d/d0", ylabel="robot 1 - d/d0", title=f"{scen}: normalised distances (Fig 4)")
        ax[1].set(xlabel="t [s]", ylabel="d/d0", title="normalised distance over time (Fig 5)")
        ax[2].set(xlabel="t [s]", ylabel="speed toward goal / max", title="normalised speed (Fig 6)")
        for a in ax:
            a.grid(alpha=0.3)
            a.legend(fontsize=7)
        fig.tight_layout()
        p = out_dir / f"coordination_{scen}.png"
        fig.savefig(p, dpi=110)
        plt.close(fig)
        paths.append(p)
    return paths


def config_dict(obj) -> object:
    """A dataclass tree as JSON-ready values."""
    if is_dataclass(obj):
        return {k: config_dict(v) for k, v in asdict(obj).items()}
    if isinstance(obj, dict):
        return {k: config_dict(v) for k, v in obj.items()}
    if isinstance(obj, (tuple, list)):
        return [config_dict(v) for v in obj]
    return obj


def write_results(result: dict, cfg: TransportStudyConfig, out_dir: Path, elapsed_s: float) -> dict[str, Path]:
    """Write table.md, results.json (rows + table), config.json and the PNGs under ``out_dir``."""
    out_dir.mkdir(parents=True, exist_ok=True)
    table_md = format_table(result["table"])
    (out_dir / "table.md").write_text(table_md + "\n")
    (out_dir / "results.json").write_text(json.dumps({"table": result["table"], "rows": result["rows"],
                                                        "elapsed_s": elapsed_s}, indent=1, default=float))
    resolved = {"study": config_dict(cfg), "settings": {s: config_dict(paper_setting(s)) for s in cfg.settings}}
    (out_dir / "config.json").write_text(json.dumps(resolved, indent=1))
    pngs = plot_coordination(result["examples"], out_dir)
    return {"table": out_dir / "table.md", "results": out_dir / "results.json", "config": out_dir / "config.json",
            **{p.stem: p for p in pngs}}


def main_study(cfg: TransportStudyConfig, out_dir: Path, progress=None) -> tuple[dict, dict[str, Path]]:
    """Run and write the study; returns the result and the written paths."""
    t0 = time.perf_counter()
    res = run_study(cfg, progress)
    paths = write_results(res, cfg, out_dir, time.perf_counter() - t0)
    failures_path = write_failures(Path(out_dir) / "trial_failures.json", res["failures"])
    if failures_path is not None:
        paths["trial_failures_json"] = failures_path
    return res, paths

"""The object-transfer study of paper 003 §VI on the MuJoCo transfer bench.

For each condition (release controller × load sensing × grip actuation, and the
three simple baselines of 003 §II-A / 002 §4.3) and scenario (normal transfer,
late receiver, bump during transport) it runs seeded trials over tools of
different mass and reports a table like 003's Table I (MERL %, transfer time,
mean ± SD, successes, drops), a figure like Fig. 6 (receiver load over time) and
one like Fig. 2 (grip against load), plus the resolved configuration.

Tools: 003's instrumented bottle (about 4 N) and, when the Workshop Tools data is
present, its tools whose weight is at least ``min_weight_n`` (lighter ones hardly
rise above the δ thresholds of 0.7 N, so MERL % and transfer time say little
about them). The bench holds a box of the tool's mass, not the tool's mesh.
"""

from __future__ import annotations

import csv
import json
import math
import os
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np
import yaml

from robot_handover.control.grip_actuation import CompliantGripActuator, CompliantGripConfig, ForceGripActuator
from robot_handover.control.load_estimation import (
    G,
    JointErrorLoadConfig,
    JointErrorLoadEstimator,
    JointTorqueLoadConfig,
    JointTorqueLoadEstimator,
    WristForceLoadEstimator,
)
from robot_handover.control.release import GripForceRelease, GripForceReleaseConfig
from robot_handover.control.release_baselines import DisplacementRelease, ForceThresholdRelease, TimerRelease
from robot_handover.errors import ConfigError
from robot_handover.eval.studies.trials import guarded, write_failures
from robot_handover.eval.transfer_metrics import TransferMetricsConfig, episode_transfer_metrics
from robot_handover.sim.transfer_bench import BenchConfig, BenchHardware, TransferBench, TransferResult

#: 003 §VI-A: the instrumented bottle weighed about 4 N.
BOTTLE = ("bottle-003", 4.0 / G)
CONTROLLERS = ("gripforce", "gripforce-exp", "gripforce-noguard", "timer", "displacement", "threshold")
SENSING = ("wrist", "joint-torque", "joint-error")
ACTUATION = ("force", "compliant")


@dataclass(frozen=True)
class Condition:
    """One row of the table: controller, load sensing, actuation, scenario."""

    controller: str
    sensing: str
    actuation: str
    scenario: str

    @property
    def label(self) -> str:
        if self.controller in ("timer", "displacement", "threshold"):
            return f"{self.controller}/{self.actuation} [{self.scenario}]"
        return f"{self.controller}/{self.sensing}/{self.actuation} [{self.scenario}]"


def default_conditions() -> tuple[Condition, ...]:
    """The grip-force controller (human values) over all sensing × actuation, the experiment's
    values, the baselines, and the late-receiver and bump scenarios that tell them apart."""
    c = [Condition("gripforce", s, a, "transfer") for s in SENSING for a in ACTUATION]
    c.append(Condition("gripforce-exp", "wrist", "force", "transfer"))
    c.append(Condition("gripforce-exp", "joint-error", "compliant", "transfer"))
    c += [Condition(b, "wrist", "force", "transfer") for b in ("timer", "displacement", "threshold")]
    c += [Condition("gripforce", "wrist", "force", "late"), Condition("timer", "wrist", "force", "late")]
    c += [Condition("gripforce", "wrist", "force", "bump"), Condition("gripforce-noguard", "wrist", "force", "bump")]
    return tuple(c)


@dataclass(frozen=True)
class TransferStudyConfig:
    """The study.

    Attributes:
        trials: trials per condition (the issue asks for 20; 003 ran 4).
        seed: base seed; trial ``i`` uses ``seed + i`` (same receiver draws across conditions).
        conditions: which rows to run.
        min_weight_n: lightest Workshop tool used [N].
        workshop_tools_dir: the data folder, or None to use the default location.
        human: controller parameters of ``gripforce`` (003 §III-A human values).
        experiment: controller parameters of ``gripforce-exp`` (003 §VI-A).
        metrics: the metric thresholds (003 §VI-B).
    """

    trials: int = 20
    seed: int = 0
    conditions: tuple[Condition, ...] = field(default_factory=default_conditions)
    min_weight_n: float = 3.0
    workshop_tools_dir: str | None = None
    human: GripForceReleaseConfig = field(default_factory=GripForceReleaseConfig.human)
    experiment: GripForceReleaseConfig = field(default_factory=GripForceReleaseConfig.experiment)
    metrics: TransferMetricsConfig = field(default_factory=TransferMetricsConfig)

    def __post_init__(self) -> None:
        if self.trials < 1:
            raise ConfigError(f"trials={self.trials!r} must be >= 1")
        for c in self.conditions:
            if c.controller not in CONTROLLERS or c.sensing not in SENSING or c.actuation not in ACTUATION:
                raise ConfigError(f"unknown condition {c}: controllers {CONTROLLERS}, sensing {SENSING}, actuation {ACTUATION}")


def workshop_tools_dir(explicit: str | None = None) -> Path:
    """The Workshop Tools folder: explicit, ``$HANDOVER_WORKSHOP_TOOLS``, or ``shared/`` beside the repository."""
    if explicit:
        return Path(explicit)
    env = os.environ.get("HANDOVER_WORKSHOP_TOOLS")
    if env:
        return Path(env)
    return Path(__file__).resolve().parents[4] / ".." / "shared" / "datasets" / "workshop-tools"


def study_tools(cfg: TransferStudyConfig) -> list[tuple[str, float]]:
    """``(name, mass_kg)`` of the tools: the 003 bottle and Workshop tools of at least ``min_weight_n``."""
    tools = [BOTTLE]
    root = workshop_tools_dir(cfg.workshop_tools_dir)
    if root.is_dir():
        for d in sorted(p for p in root.iterdir() if (p / "Inertia.yaml").is_file()):
            mass = float(yaml.safe_load((d / "Inertia.yaml").read_text())["OBJECT"]["MASS"])
            if mass * G >= cfg.min_weight_n:
                tools.append((d.name, mass))
    return tools


def build_policy(cond: Condition, cfg: TransferStudyConfig, hw: BenchHardware):
    """The release policy of a condition on the bench's hardware."""
    if cond.sensing == "wrist":
        est = WristForceLoadEstimator()
    elif cond.sensing == "joint-torque":
        est = JointTorqueLoadEstimator(JointTorqueLoadConfig(
            joint_index=hw.wrist_index, lever_arm_m=hw.wrist_lever_m, torque_sign=hw.wrist_torque_sign))
    else:
        est = JointErrorLoadEstimator(JointErrorLoadConfig(
            joint_index=hw.elbow_index, gain_rad_per_n=hw.joint_error_gain_rad_per_n))
    if cond.actuation == "force":
        act = ForceGripActuator()
    else:
        if hw.grasp_model is None:
            raise ValueError("the compliant actuator needs the bench's grasp model")
        act = CompliantGripActuator(CompliantGripConfig(), hw.grasp_model)
    grip = cfg.human
    if cond.controller == "gripforce":
        return GripForceRelease(cfg.human, est, act)
    if cond.controller == "gripforce-exp":
        return GripForceRelease(cfg.experiment, est, act)
    if cond.controller == "gripforce-noguard":
        return GripForceRelease(GripForceReleaseConfig.human(accel_guard=False, load_rate_guard=False), est, act)
    if cond.controller == "timer":
        return TimerRelease(act, grip=grip)
    if cond.controller == "displacement":
        return DisplacementRelease(act, hw.fk, grip=grip)
    return ForceThresholdRelease(act, grip=grip)


def grip_config_for(cond: Condition, cfg: TransferStudyConfig) -> GripForceReleaseConfig:
    return cfg.experiment if cond.controller == "gripforce-exp" else cfg.human


def run_trial(cond: Condition, cfg: TransferStudyConfig, tool: tuple[str, float], seed: int) -> tuple[dict, TransferResult]:
    """One seeded trial; returns its metrics row and the bench result."""
    name, mass = tool
    f_g0 = grip_config_for(cond, cfg).f_g0_for(mass)
    bench = TransferBench(BenchConfig(tool_mass_kg=mass, gripper=cond.actuation, scenario=cond.scenario, f_g0_n=f_g0), seed)
    hw = bench.prepare()
    policy = build_policy(cond, cfg, hw)
    res = bench.run(policy)
    tr = res.trace
    m = episode_transfer_metrics(tr.t, tr.receiver_load_n, tr.tool_z_m, res.release_time_s, tr.bump, res.weight_n,
                                 cfg.metrics)
    released = res.release_time_s is not None
    row = {
        "condition": cond.label, "controller": cond.controller, "sensing": cond.sensing,
        "actuation": cond.actuation, "scenario": cond.scenario, "tool": name, "mass_kg": mass, "seed": seed,
        "released": released, "release_time_s": res.release_time_s, **m,
        "success": bool(released and not m["dropped"] and m["transfer_time_s"] is not None),
        "faults": list(res.faults),
    }
    return row, res


def _mean_sd(x: list[float]) -> tuple[float, float]:
    a = np.asarray([v for v in x if v is not None and math.isfinite(v)], dtype=float)
    if a.size == 0:
        return float("nan"), float("nan")
    return float(a.mean()), float(a.std(ddof=1)) if a.size > 1 else 0.0


def summarise(rows: list[dict]) -> list[dict]:
    """Per condition: MERL % and transfer time (mean, SD, median over completed transfers), counts."""
    out = []
    for label in dict.fromkeys(r["condition"] for r in rows):
        rs = [r for r in rows if r["condition"] == label]
        ok = [r for r in rs if not r["dropped"] and r["released"]]
        merl = [r["merl_percent"] for r in ok]
        tt = [r["transfer_time_s"] * 1e3 for r in ok if r["transfer_time_s"] is not None]
        m_mean, m_sd = _mean_sd(merl)
        t_mean, t_sd = _mean_sd(tt)
        out.append({
            "condition": label, "n": len(rs),
            "merl_mean": m_mean, "merl_sd": m_sd, "merl_median": float(np.median(merl)) if merl else float("nan"),
            "merl_max": float(np.max(merl)) if merl else float("nan"),
            "t_ms_mean": t_mean, "t_ms_sd": t_sd, "t_ms_median": float(np.median(tt)) if tt else float("nan"),
            "t_ms_min": float(np.min(tt)) if tt else float("nan"), "t_ms_max": float(np.max(tt)) if tt else float("nan"),
            "successes": sum(r["success"] for r in rs), "drops": sum(r["dropped"] for r in rs),
            "not_released": sum(not r["released"] for r in rs),
            "released_on_bump": sum(r["released_on_bump"] for r in rs),
        })
    return out


def format_table(summary: list[dict]) -> str:
    """Markdown table like 003's Table I."""
    head = ("| condition | n | MERL % mean ± SD | MERL % median [max] | t_transfer ms mean ± SD | t ms [min, max] |"
            " successes | drops | not released | released on bump |")
    lines = [head, "|" + "---|" * 10]
    for s in summary:
        lines.append(
            f"| {s['condition']} | {s['n']} | {s['merl_mean']:.1f} ± {s['merl_sd']:.1f} | {s['merl_median']:.1f} "
            f"[{s['merl_max']:.1f}] | {s['t_ms_mean']:.0f} ± {s['t_ms_sd']:.0f} | [{s['t_ms_min']:.0f}, {s['t_ms_max']:.0f}] |"
            f" {s['successes']} | {s['drops']} | {s['not_released']} | {s['released_on_bump']} |"
        )
    return "\n".join(lines)


def _plots(traces: dict[str, list[TransferResult]], out: Path) -> dict[str, Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    paths: dict[str, Path] = {}
    labels = list(traces)
    ncol = 3
    nrow = math.ceil(len(labels) / ncol)
    fig, axes = plt.subplots(nrow, ncol, figsize=(5 * ncol, 3.2 * nrow), squeeze=False, sharex=False)
    for ax, label in zip(axes.ravel(), labels):
        for res in traces[label]:
            tr = res.trace
            ax.plot(tr.t, tr.receiver_load_n / res.weight_n * 100.0, lw=0.8)
        ax.axhline(100.0, color="k", lw=0.5, ls="--")
        ax.set_title(label, fontsize=8)
        ax.set_xlabel("time after the reach [s]")
        ax.set_ylabel("receiver load [% weight]")
        ax.set_ylim(-20, 200)
    for ax in axes.ravel()[len(labels):]:
        ax.axis("off")
    fig.tight_layout()
    paths["receiver_load_png"] = out / "receiver_load.png"
    fig.savefig(paths["receiver_load_png"], dpi=110)
    plt.close(fig)

    fig, axes = plt.subplots(1, 2, figsize=(10, 3.8))
    for label in labels:
        if not label.startswith("gripforce/") or "[transfer]" not in label:
            continue
        res = traces[label][0]
        tr = res.trace
        held = tr.grip_cmd_n > 0
        style = "-" if "/wrist/" in label else "--"
        axes[0].plot(tr.robot_load_est_n[held], tr.grip_true_n[held], style, lw=0.8, label=label.split(" [")[0])
        axes[1].plot(tr.t, tr.grip_true_n, style, lw=0.8, label=label.split(" [")[0])
    axes[0].set_xlabel("load force estimate f_L [N]")
    axes[0].set_ylabel("grip force on the pads f_G [N]")
    axes[0].set_title("grip against load (cf. 003 Fig. 2)", fontsize=9)
    axes[1].set_xlabel("time after the reach [s]")
    axes[1].set_ylabel("grip force [N]")
    axes[0].legend(fontsize=6)
    fig.tight_layout()
    paths["grip_load_png"] = out / "grip_load.png"
    fig.savefig(paths["grip_load_png"], dpi=110)
    plt.close(fig)
    return paths


def main_study(cfg: TransferStudyConfig, out: Path,
               progress: Callable[[int, int, str], None] | None = None) -> tuple[dict, dict[str, Path]]:
    """Run the study, write ``table.md``, ``table.csv``, ``trials.csv``, ``config.json`` and the PNGs."""
    out.mkdir(parents=True, exist_ok=True)
    tools = study_tools(cfg)
    rows: list[dict] = []
    traces: dict[str, list[TransferResult]] = {}
    total = len(cfg.conditions) * cfg.trials
    done = 0
    failures: list = []
    for cond in cfg.conditions:
        for i in range(cfg.trials):
            tool = tools[i % len(tools)]
            out_trial, fail = guarded(run_trial, cond, cfg, tool, cfg.seed + i)
            if fail is not None:
                # A trial that cannot be set up (or breaks) is recorded with its reason.
                failures.append(({"condition": cond.label, "tool": tool[0], "seed": cfg.seed + i}, fail))
                done += 1
                if progress is not None:
                    progress(done, total, f"{cond.label} NOT RUN")
                continue
            row, res = out_trial
            rows.append(row)
            if len(traces.setdefault(cond.label, [])) < 4:  # Fig. 6 showed four trials
                traces[cond.label].append(res)
            done += 1
            if progress is not None:
                progress(done, total, cond.label)
    summary = summarise(rows)
    paths = {"table_md": out / "table.md", "table_csv": out / "table.csv", "trials_csv": out / "trials.csv",
             "config_json": out / "config.json"}
    not_run = "".join(f"\nNot run: {ident['condition']} {ident['tool']} seed {ident['seed']}: {f.reason}"
                      for ident, f in failures)
    paths["table_md"].write_text(format_table(summary) + "\n" + (not_run + "\n" if not_run else ""))
    with paths["table_csv"].open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(summary[0]) if summary else ["condition"])
        w.writeheader()
        w.writerows(summary)
    with paths["trials_csv"].open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]) if rows else ["condition"])
        w.writeheader()
        w.writerows(rows)
    failures_path = write_failures(out / "trial_failures.json", failures)
    if failures_path is not None:
        paths["trial_failures_json"] = failures_path
    conf = asdict(cfg)
    conf["tools"] = [{"name": n, "mass_kg": m} for n, m in tools]
    conf["bench"] = asdict(BenchConfig())
    paths["config_json"].write_text(json.dumps(conf, indent=2, default=str))
    paths.update(_plots(traces, out))
    return {"table": summary, "rows": rows}, paths

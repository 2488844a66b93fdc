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

import math
import os
from dataclasses import dataclass, field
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
from robot_handover.eval import study as scaffold
from robot_handover.eval.config_io import config_to_dict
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


#: Trials per condition whose traces the receiver-load figure draws (003's Fig. 6 showed four).
PLOTTED_TRIALS = 4


def _condition(cfg: TransferStudyConfig, label: str) -> Condition:
    return next(c for c in cfg.conditions if c.label == label)


def example_traces(cfg: TransferStudyConfig, rows: list[dict]) -> dict[str, list[TransferResult]]:
    """The first :data:`PLOTTED_TRIALS` trials per condition that ran, run again for their
    traces (the rows keep the metrics only); by condition label, in the rows' order."""
    masses = dict(study_tools(cfg))
    traces: dict[str, list[TransferResult]] = {}
    for r in rows:
        if "status" in r or len(traces.setdefault(r["condition"], [])) >= PLOTTED_TRIALS:
            continue
        _, res = run_trial(_condition(cfg, r["condition"]), cfg, (r["tool"], masses[r["tool"]]), r["seed"])
        traces[r["condition"]].append(res)
    return {k: v for k, v in traces.items() if v}


class TransferStudy(scaffold.Study):
    """The transfer study on the study scaffold: one bench trial per (condition, seed),
    trial ``i`` with tool ``i mod len(tools)`` and seed ``seed + i``. Besides the scaffold's
    files it writes ``table.csv``, ``trials.csv``, ``receiver_load.png`` and ``grip_load.png``."""

    name = "transfer"
    config_type = TransferStudyConfig

    def trials(self, config: TransferStudyConfig) -> list[dict]:
        tools = study_tools(config)
        return [{"condition": c.label, "tool": tools[i % len(tools)][0], "seed": config.seed + i}
                for c in config.conditions for i in range(config.trials)]

    def run_trial(self, config: TransferStudyConfig, trial: dict) -> dict:
        tool = (trial["tool"], dict(study_tools(config))[trial["tool"]])
        row, _ = run_trial(_condition(config, trial["condition"]), config, tool, trial["seed"])
        return row

    def summarise(self, config: TransferStudyConfig, rows: list[dict]) -> dict:
        ran = [r for r in rows if "status" not in r]
        return {"table": summarise(ran), "rows": ran,
                "not_run": [{"condition": r["condition"], "tool": r["tool"], "seed": r["seed"], "reason": r["reason"]}
                            for r in rows if "status" in r]}

    def table(self, summary: dict) -> str:
        not_run = "".join(f"\nNot run: {i['condition']} {i['tool']} seed {i['seed']}: {i['reason']}"
                          for i in summary["not_run"])
        return format_table(summary["table"]) + "\n" + (not_run + "\n" if not_run else "")

    def plots(self, rows: list[dict], summary: dict, out_dir: Path, *, config=None) -> list[Path]:
        scaffold.write_csv(out_dir / "table.csv", summary["table"], ("condition",))
        scaffold.write_csv(out_dir / "trials.csv", summary["rows"], ("condition",))
        paths = [out_dir / "table.csv", out_dir / "trials.csv"]
        if config is not None:
            paths += list(_plots(example_traces(config, rows), out_dir).values())
        return paths

    def config_document(self, config: TransferStudyConfig) -> dict:
        doc = config_to_dict(config)
        doc["tools"] = [{"name": n, "mass_kg": m} for n, m in study_tools(config)]
        doc["bench"] = BenchConfig()
        return doc

    def label(self, trial: dict, row: dict) -> str:
        return trial["condition"] + (" NOT RUN" if "status" in row else "")


#: The transfer study (``handover study transfer``).
STUDY = TransferStudy()


def main_study(cfg: TransferStudyConfig, out: Path,
               progress: Callable[[int, int, str], None] | None = None) -> tuple[dict, dict[str, Path]]:
    """Run the study through :func:`robot_handover.eval.study.run_study` (rows.jsonl, resume,
    ``table.md``, ``results.json``, ``config.json``) and write ``table.csv``, ``trials.csv``
    and the PNGs; returns ``{"table", "rows"}`` and the written paths."""
    out = Path(out)
    res = scaffold.run_study(STUDY, cfg, out, progress)
    paths = {"table_md": out / "table.md", "table_csv": out / "table.csv", "trials_csv": out / "trials.csv",
             "config_json": out / "config.json", "results_json": out / "results.json", "rows": out / scaffold.ROWS_FILE}
    if (out / "trial_failures.json").is_file():
        paths["trial_failures_json"] = out / "trial_failures.json"
    paths.update({k: out / f"{k.removesuffix('_png')}.png" for k in ("receiver_load_png", "grip_load_png")
                  if (out / f"{k.removesuffix('_png')}.png").is_file()})
    return {"table": res["table"], "rows": res["rows"]}, paths

"""Paper 002's perturbed-handover study run as full handover episodes in the MuJoCo cell.

``transport_study`` runs the DMP against the receiver models in a kinematic loop (fast,
hundreds of trials); this study runs the same settings (NR, R1, R2) and receiver
scenarios (straight, stop, push, withdraw, box) through whole episodes — grasp, lift,
DMP transport coupled to the simulated hand, force-based take, release, retract — so the
numbers include the arm's dynamics, the IK and the receiver's physical take.

Metrics per episode (as in ``transport_study``):

* task completion time: from the start of the transport to the moment the receiver's
  hand closes on the handle (the take starts) [s];
* robot idle percentage: share of that interval with the measured TCP speed below
  ``idle_speed_mps`` [%] (002 gives no number for "V_r ~ 0"; 0.01 m/s as there).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from robot_handover.control import coupling
from robot_handover.episode.runner import PHASES
from robot_handover.eval import parts_registry as parts
from robot_handover.eval import study as scaffold
from robot_handover.eval.scenarios import ScenarioConfig, baseline, default_config, run_scenario
from robot_handover.eval.studies.transport_study import PAPER_TABLE2, kruskal_p, summarize
from robot_handover.sim import behaviours_perturbed

#: The DMP settings of 002 Table 1 and the perturbed receiver scenarios, from their registries.
SETTINGS: tuple[str, ...] = tuple(coupling.SETTINGS)
SCENARIOS: tuple[str, ...] = tuple(behaviours_perturbed.SCENARIOS)


@dataclass(frozen=True)
class TransportCellStudyConfig:
    """Attributes:
    scenarios: receiver scenarios to run. settings: DMP settings (Table 1).
    episodes: episodes per scenario and setting (each its own seed: tool pose, receiver
        position, participant traits).
    seed: first seed. idle_speed_mps: idle threshold [m/s]. tool: the tool handed over.
        preset: the other parts' preset, "baseline" (isolates the transport) or "full".
    """

    scenarios: tuple[str, ...] = SCENARIOS
    settings: tuple[str, ...] = SETTINGS
    episodes: int = 6
    seed: int = 0
    idle_speed_mps: float = 0.01
    tool: str = "screwdriver"
    preset: str = "baseline"


def episode_metrics(trace: dict[str, np.ndarray], idle_speed_mps: float) -> dict[str, float]:
    """Completion [s] and idle [%] of one episode's trace (NaN when the take never started)."""
    t, ph = trace["t"], trace["phase"]
    i_tr = np.flatnonzero(ph == PHASES.index("transport"))
    if i_tr.size == 0 or "truth_receiver_taking" not in trace:
        return {"task_completion_s": math.nan, "robot_idle_percent": math.nan}
    t0 = t[i_tr[0]]
    taking = np.flatnonzero((trace["truth_receiver_taking"] > 0.5) & (t >= t0))
    if taking.size == 0:
        return {"task_completion_s": math.nan, "robot_idle_percent": math.nan}
    t1 = t[taking[0]]
    p = trace["tcp_pos"]
    v = np.zeros(len(t))
    v[1:] = np.linalg.norm(np.diff(p, axis=0), axis=1) / np.diff(t)
    win = (t >= t0) & (t <= t1)
    return {"task_completion_s": float(t1 - t0), "robot_idle_percent": 100.0 * float(np.mean(v[win] < idle_speed_mps))}


def _episode(scen, idle_speed_mps: float) -> tuple:
    """One episode of the study and its completion/idle metrics."""
    run = run_scenario(scen, None, plots=False)
    return run, episode_metrics(run.result.trace, idle_speed_mps)


def episode_scenario(cfg: TransportCellStudyConfig) -> ScenarioConfig:
    """The scenario every episode starts from: 002's protocol on the baseline's other parts
    (truth, handle first, threshold release), so that the table isolates the transport;
    ``preset="full"`` runs it in the whole chain."""
    base = replace(default_config("demo"), tool=cfg.tool)
    return baseline(base) if cfg.preset == "baseline" else base


def summary_table(cfg: TransportCellStudyConfig, rows: list[dict]) -> list[dict]:
    """Per (scenario, setting): episodes, successes, completion and idle (mean, 95 % CI)
    over the episodes whose take started, and Kruskal-Wallis p against NR."""
    table = []
    for sc in cfg.scenarios:
        by = {st: [r for r in rows if r["scenario"] == sc and r["setting"] == st] for st in cfg.settings}
        for st in cfg.settings:
            rs = by[st]
            comp = [r["task_completion_s"] for r in rs if math.isfinite(r["task_completion_s"])]
            idle = [r["robot_idle_percent"] for r in rs if math.isfinite(r["task_completion_s"])]
            row = {"scenario": sc, "setting": st, "n": len(rs), "succeeded": sum(r["success"] for r in rs),
                   "completion_s": summarize(comp, cfg.seed) if comp else None,
                   "idle_percent": summarize(idle, cfg.seed) if idle else None}
            if st != "NR" and "NR" in by and comp:
                nr = [r["task_completion_s"] for r in by["NR"] if math.isfinite(r["task_completion_s"])]
                nri = [r["robot_idle_percent"] for r in by["NR"] if math.isfinite(r["task_completion_s"])]
                row["p_completion_vs_NR"] = kruskal_p(nr, comp) if nr else None
                row["p_idle_vs_NR"] = kruskal_p(nri, idle) if nri else None
            table.append(row)
    return table


class TransportCellStudy(scaffold.Study):
    """The transport-cell study on the study scaffold: one episode per (scenario,
    setting, seed); a row keeps the episode's wall time [s] as ``wall_s``."""

    name = "transport-cell"
    config_type = TransportCellStudyConfig

    def trials(self, config: TransportCellStudyConfig) -> list[dict]:
        return [{"scenario": sc, "setting": st, "seed": config.seed + k} for sc in config.scenarios
                for st in config.settings for k in range(config.episodes)]

    def run_trial(self, config: TransportCellStudyConfig, trial: dict) -> dict:
        t0 = time.perf_counter()
        scen = replace(episode_scenario(config), seed=trial["seed"], transport=parts.dmp_transport_name(trial["setting"]),
                       receiver=trial["scenario"])
        run, m = _episode(scen, config.idle_speed_mps)
        return {**trial, "success": run.result.success, "failure": run.result.failure, **m,
                "wall_s": time.perf_counter() - t0}

    def summarise(self, config: TransportCellStudyConfig, rows: list[dict]) -> dict:
        ran = [{k: v for k, v in r.items() if k != "wall_s"} for r in rows if "status" not in r]
        return {"rows": ran, "table": summary_table(config, ran),
                "elapsed_s": sum(float(r.get("wall_s", 0.0)) for r in rows),
                "not_run": [{"scenario": r["scenario"], "setting": r["setting"], "seed": r["seed"],
                             "reason": r["reason"]} for r in rows if "status" in r]}

    def table(self, summary: dict) -> str:
        not_run = "".join(f"\nNot run: {i['scenario']}/{i['setting']} seed {i['seed']}: {i['reason']}"
                          for i in summary["not_run"])
        return format_table(summary["table"]) + (not_run + "\n" if not_run else "")

    def plots(self, rows: list[dict], summary: dict, out_dir: Path, *, config=None) -> list[Path]:
        _plot(summary["table"], out_dir / "completion_idle.png")
        return [out_dir / "completion_idle.png"]

    def config_document(self, config: TransportCellStudyConfig) -> dict:
        return {"study": config, "episode_scenario": episode_scenario(config)}

    def label(self, trial: dict, row: dict) -> str:
        what = f"{trial['scenario']}/{trial['setting']} seed {trial['seed']}"
        if "status" in row:
            return f"{what}: NOT RUN ({row['reason'][:60]})"
        return (f"{what}: {'ok' if row['success'] else row['failure']}, completion {row['task_completion_s']:.2f} s, "
                f"idle {row['robot_idle_percent']:.0f} %")


#: The transport-cell study (``handover study transport-cell``).
STUDY = TransportCellStudy()


def run_study(cfg: TransportCellStudyConfig, out_dir: Path, progress: scaffold.Progress | None = None) -> dict:
    """Run every (scenario, setting, episode) not yet in ``out_dir/rows.jsonl`` (a rerun
    resumes), write ``table.md``, ``results.json``, ``config.json`` and
    ``completion_idle.png`` (:func:`robot_handover.eval.study.run_study`); returns the results."""
    return scaffold.run_study(STUDY, cfg, out_dir, progress)


def _fmt(s: dict | None) -> str:
    if not s:
        return "n/a"
    return f"{s['mean']:.2f} [{s['ci_low']:.2f}, {s['ci_high']:.2f}]"


def format_table(table: list[dict]) -> str:
    lines = ["| scenario | setting | episodes | succeeded | completion [s] mean [95% CI] | idle [%] mean [95% CI] | "
             "p(compl. vs NR) | p(idle vs NR) | paper compl. [s] | paper idle [%] |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for r in table:
        paper = PAPER_TABLE2.get(r["setting"]) if r["scenario"] == "box" else None
        pc = f"{paper[0]:.2f}" if paper else ""
        pi = f"{paper[1]:.1f}" if paper else ""
        p1 = r.get("p_completion_vs_NR")
        p2 = r.get("p_idle_vs_NR")
        lines.append(f"| {r['scenario']} | {r['setting']} | {r['n']} | {r['succeeded']} | {_fmt(r['completion_s'])} | "
                     f"{_fmt(r['idle_percent'])} | {'' if p1 is None else f'{p1:.3f}'} | "
                     f"{'' if p2 is None else f'{p2:.3f}'} | {pc} | {pi} |")
    return "\n".join(lines) + "\n"


def _plot(table: list[dict], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    scen = sorted({r["scenario"] for r in table}, key=list(SCENARIOS).index)
    sets = [s for s in SETTINGS if any(r["setting"] == s for r in table)]
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.6))
    w = 0.8 / max(len(sets), 1)
    for j, st in enumerate(sets):
        for ax, key in zip(axes, ("completion_s", "idle_percent")):
            vals = []
            for sc in scen:
                r = next((r for r in table if r["scenario"] == sc and r["setting"] == st), None)
                vals.append(r[key]["mean"] if r and r[key] else np.nan)
            ax.bar(np.arange(len(scen)) + j * w, vals, w, label=st)
    for ax, title in zip(axes, ("task completion [s]", "robot idle [%]")):
        ax.set_xticks(np.arange(len(scen)) + w * (len(sets) - 1) / 2, scen)
        ax.set_title(title)
    axes[0].legend()
    fig.suptitle("DMP transport in the cell (002 settings NR / R1 / R2)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)

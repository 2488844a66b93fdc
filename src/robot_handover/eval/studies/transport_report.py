"""What the transport study writes (:mod:`robot_handover.eval.studies.transport_study`):
the summary as a Markdown table beside the paper's Table 2, the coordination plots
(002 Figs 4-6), the rows and the resolved configuration."""

from __future__ import annotations

import json
import math
from pathlib import Path

from robot_handover.eval.config_io import config_to_dict
from robot_handover.eval.studies.transport_episode import EpisodeTrace
from robot_handover.eval.studies.transport_metrics import coordination_curves
from robot_handover.eval.studies.transport_study_config import TransportStudyConfig
from robot_handover.sim.behaviours_perturbed import SCENARIOS

#: The paper's Table 2 (box task): mean task completion [s] and robot idle [%].
PAPER_TABLE2 = {"NR": (3.514, 53.35), "R1": (4.128, 22.97), "R2": (3.774, 22.08)}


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


#: Configurations as JSON-ready values: the one converter of :mod:`robot_handover.eval.config_io`.
config_dict = config_to_dict


def write_results(result: dict, cfg: TransportStudyConfig, out_dir: Path, elapsed_s: float) -> dict[str, Path]:
    """Write table.md, results.json (rows + table), config.json and the PNGs of an in-memory
    ``result`` (:func:`~robot_handover.eval.studies.transport_study.run_study`) under
    ``out_dir``, as the study's runner does."""
    from robot_handover.eval.study import write_atomic
    from robot_handover.eval.studies.transport_study import STUDY

    out_dir.mkdir(parents=True, exist_ok=True)
    summary = {"table": result["table"], "rows": result["rows"], "elapsed_s": elapsed_s}
    write_atomic(out_dir / "table.md", STUDY.table(summary))
    write_atomic(out_dir / "results.json", json.dumps(summary, indent=2, default=float))
    write_atomic(out_dir / "config.json", json.dumps(config_to_dict(STUDY.config_document(cfg)), indent=2, default=str))
    pngs = plot_coordination(result["examples"], out_dir)
    return {"table": out_dir / "table.md", "results": out_dir / "results.json", "config": out_dir / "config.json",
            **{p.stem: p for p in pngs}}

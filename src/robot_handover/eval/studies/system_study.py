"""The whole system in the cell: the full chain, the baseline, and each part swapped back
to its baseline (an ablation), over tools x seeds.

One trial is one :func:`robot_handover.eval.scenarios.run_scenario` episode; its row holds
the outcome and the metrics the issue of the system names: success and failure reason,
MERL, transfer time, in-hand adjustment, the hazard's least angle to the palm over the
transport, the robot's idle share, the cycle time (the receiver's gesture to the receiver
holding the tool) and the whole episode's simulated time, computation charged.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Callable

import numpy as np

from robot_handover.errors import ConfigError
from robot_handover.eval import study as scaffold
from robot_handover.eval.scenarios import ScenarioConfig, baseline, default_config, run_scenario
from robot_handover.eval.studies.trials import TrialFailure

#: Each configuration: a name and how it changes the full system (``default_config("demo")``).
VARIANTS: dict[str, Callable[[ScenarioConfig], ScenarioConfig]] = {
    "full": lambda c: c,
    "baseline": baseline,
    "perception=truth": lambda c: replace(c, perception="truth"),
    "hand=truth": lambda c: replace(c, hand_tracker="truth"),
    "no-gesture": lambda c: replace(c, receiver="reach-grasp-pull", episode=replace(c.episode, gesture_start=False)),
    "planner=handle-first": lambda c: replace(c, planner="handle-first"),
    "planner=task": lambda c: replace(c, planner="task"),  # 000 without 001's hazard rule
    "transport=minjerk": lambda c: replace(c, transport="minjerk"),
    "release=threshold": lambda c: replace(c, release="threshold"),
}

#: Tools with a grasp in the cell: procedural ones and the Workshop Tools hammer and
#: screwdriver (``handover study system --tools`` takes any others).
DEFAULT_TOOLS: tuple[str, ...] = ("screwdriver", "hammer", "stubby_screwdriver", "mallet", "ladle",
                                  "workshop:hammer", "workshop:screwdriver")


@dataclass(frozen=True)
class SystemStudyConfig:
    """Attributes: variants (names in :data:`VARIANTS`), tools, seeds (the seed list), hands
    (the receiver's hands, ``sim.cell.HANDS``, each variant run with each: the default
    demo's proxy, the physical person, or both side by side)."""

    variants: tuple[str, ...] = tuple(VARIANTS)
    tools: tuple[str, ...] = DEFAULT_TOOLS
    seeds: tuple[int, ...] = (0, 1, 2, 3, 4)
    hands: tuple[str, ...] = ("proxy",)
    extra: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        from robot_handover.sim.cell import HANDS

        unknown = [v for v in self.variants if v not in VARIANTS]
        if unknown:
            raise ConfigError(f"unknown system-study variants {unknown}; known: {list(VARIANTS)}")
        bad = [h for h in self.hands if h not in HANDS]
        if bad or not self.hands:
            raise ConfigError(f"hands={list(self.hands)!r}: each must be a receiver hand, known: {', '.join(HANDS)}")
        if not self.tools or not self.seeds:
            raise ConfigError("the system study needs at least one tool and one seed")


def configurations(variants: tuple[str, ...], hands: tuple[str, ...]) -> list[tuple[str, str, str]]:
    """The summary's configurations (name, variant, hand): each variant with each hand, named
    ``variant`` when one hand is run and ``variant [hand]`` when several are."""
    return [(f"{v} [{h}]" if len(hands) > 1 else v, v, h) for h in hands for v in variants]


def _rows_of(rows: list[dict], variant: str, hand: str) -> list[dict]:
    return [r for r in rows if r["variant"] == variant and r.get("hand", "proxy") == hand]


def _hazard_min_angle_deg(result, tool) -> float | None:
    """Least angle [deg] between the hazardous part's direction (from the handle centre)
    and the direction to the palm, over the transport (001: the danger kept away)."""
    from robot_handover.geometry import quat_to_R
    from robot_handover.tools.model import FUNCTIONAL, HANDLE

    tr = result.trace
    try:
        h = np.mean(np.concatenate([np.asarray(p.mesh.vertices) for p in tool.parts_with_role(HANDLE)]), axis=0)
        f = np.mean(np.concatenate([np.asarray(p.mesh.vertices) for p in tool.parts_with_role(FUNCTIONAL)]), axis=0)
    except (KeyError, ValueError):
        return None
    ph = np.asarray(tr.get("phase", []))
    idx = np.flatnonzero(ph == 7)  # transport
    if not idx.size or "tool_quat" not in tr:
        return None
    best = 180.0
    for i in idx[::25]:
        R = quat_to_R(tr["tool_quat"][i])
        p_h = R @ h + tr["tool_pos"][i]
        d = R @ (f - h)
        to_palm = tr["palm_pos"][i] - p_h
        if not np.all(np.isfinite(to_palm)):
            continue
        c = float(d @ to_palm / max(np.linalg.norm(d) * np.linalg.norm(to_palm), 1e-9))
        best = min(best, float(np.degrees(np.arccos(np.clip(c, -1, 1)))))
    return best


def _idle_share(result) -> float | None:
    """Share of the transport and transfer time the robot's TCP stood still (< 1 cm/s) [-]
    (002's robot idle %)."""
    tr = result.trace
    ph = np.asarray(tr.get("phase", []))
    m = (ph == 7) | (ph == 8)
    if m.sum() < 3:
        return None
    t, p = np.asarray(tr["t"])[m], np.asarray(tr["tcp_pos"])[m]
    v = np.linalg.norm(np.gradient(p, t, axis=0), axis=1)
    return float(np.mean(v < 0.01))


def run_trial(variant: str, tool: str, seed: int, hand: str = "proxy") -> dict:
    """One episode of ``variant`` with ``tool``, ``seed`` and the receiver's ``hand``: its row."""
    from robot_handover.tools.registry import get_tool

    cfg = VARIANTS[variant](replace(default_config("demo"), tool=tool, seed=int(seed), hand=hand))
    try:
        run = run_scenario(cfg, None, plots=False)
    except (KeyError, ValueError, RuntimeError) as exc:
        return {"variant": variant, "tool": tool, "seed": seed, "hand": hand, "success": False,
                "failure": "setup_failed", "detail": str(exc)}
    m, tl = run.record["metrics"], get_tool(tool)
    keys = ("merl_percent", "transfer_time_s", "in_hand_adjustment_deg", "cycle_time_s", "episode_sim_time_s",
            "compute_charged_s", "dropped", "released_on_bump", "peak_wrist_force_n", "min_robot_receiver_distance_m")
    row = {"variant": variant, "tool": tool, "seed": seed, "hand": hand, "success": bool(run.record["success"]),
           "failure": run.record["failure"], "detail": run.record["failure_detail"],
           "planner": run.record["config"]["scenario"]["planner"],
           "strategy": run.record.get("plans", {}).get("presentation", {}).get("strategy"),
           **{k: m.get(k) for k in keys}}
    row["hazard_min_angle_deg"] = _hazard_min_angle_deg(run.result, tl)
    row["robot_idle_share"] = _idle_share(run.result)
    return row


#: Kept for the modules that imported the helpers from here; the scaffold's own.
_append_row = scaffold.append_row
_write_atomic = scaffold.write_atomic


def _median(rows: list[dict], key: str) -> float | None:
    v = [r[key] for r in rows if isinstance(r.get(key), (int, float)) and r.get(key) is not None]
    return float(np.median(v)) if v else None


def summarize(rows: list[dict], variants: tuple[str, ...], hands: tuple[str, ...] = ("proxy",)) -> list[dict]:
    """One summary per configuration (:func:`configurations`): successes, failures by
    reason, medians of the metrics."""
    out = []
    for v, variant, hand in configurations(variants, hands):
        rs = _rows_of(rows, variant, hand)
        if not rs:
            continue
        fails: dict[str, int] = {}
        for r in rs:
            if not r["success"]:
                fails[r["failure"]] = fails.get(r["failure"], 0) + 1
        ok = [r for r in rs if r["success"]]
        s = {"variant": v, "episodes": len(rs), "successes": len(ok), "failures": fails}
        for k in ("merl_percent", "transfer_time_s", "in_hand_adjustment_deg", "hazard_min_angle_deg",
                  "robot_idle_share", "cycle_time_s", "episode_sim_time_s", "compute_charged_s"):
            s[k] = _median(ok, k)
        out.append(s)
    return out


def format_table(summary: list[dict]) -> str:
    def f(x, fmt=".1f"):
        return "n/a" if x is None else format(x, fmt)

    lines = ["| configuration | success | failures | MERL % | transfer s | in-hand ° | hazard min ° | idle % | "
             "cycle s | episode s | compute s |", "|---|---|---|---|---|---|---|---|---|---|---|"]
    for s in summary:
        fails = ", ".join(f"{k} {n}" for k, n in sorted(s["failures"].items())) or "none"
        idle = None if s["robot_idle_share"] is None else 100 * s["robot_idle_share"]
        lines.append(f"| {s['variant']} | {s['successes']}/{s['episodes']} | {fails} | {f(s['merl_percent'])} | "
                     f"{f(s['transfer_time_s'], '.2f')} | {f(s['in_hand_adjustment_deg'])} | "
                     f"{f(s['hazard_min_angle_deg'])} | {f(idle)} | {f(s['cycle_time_s'], '.2f')} | "
                     f"{f(s['episode_sim_time_s'])} | {f(s['compute_charged_s'], '.2f')} |")
    return "\n".join(lines) + "\n"


def _plot(summary: list[dict], out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = [s["variant"] for s in summary]
    fig, axes = plt.subplots(1, 3, figsize=(13, 4.2), constrained_layout=True)
    axes[0].bar(names, [100 * s["successes"] / s["episodes"] for s in summary], color="tab:green")
    axes[0].set_ylabel("success [%]")
    axes[0].set_ylim(0, 105)
    axes[1].bar(names, [s["cycle_time_s"] or 0 for s in summary], color="tab:blue")
    axes[1].axhline(3.0, color="k", ls="--", lw=1, label="target 3 s")
    axes[1].set_ylabel("cycle time, gesture to holding [s]")
    axes[1].legend(fontsize=8)
    axes[2].bar(names, [s["merl_percent"] or 0 for s in summary], color="tab:orange")
    axes[2].axhline(15.0, color="k", ls="--", lw=1, label="target 15 %")
    axes[2].set_ylabel("MERL [%]")
    axes[2].legend(fontsize=8)
    for ax in axes:
        ax.tick_params(axis="x", rotation=40, labelsize=7)
        for lab in ax.get_xticklabels():
            lab.set_ha("right")
    fig.suptitle("The whole system and its ablations (medians over successful episodes)")
    fig.savefig(out / "system.png", dpi=110)
    plt.close(fig)


def per_tool_successes(rows: list[dict], variants: tuple[str, ...], tools: tuple[str, ...],
                       hands: tuple[str, ...] = ("proxy",)) -> dict:
    """``{tool: {configuration: "successes/episodes"}}`` over ``rows`` (configurations as
    in :func:`configurations`)."""
    out = {}
    for t in tools:
        out[t] = {}
        for v, variant, hand in configurations(variants, hands):
            rs = [r for r in _rows_of(rows, variant, hand) if r["tool"] == t]
            out[t][v] = f"{sum(r['success'] for r in rs)}/{len(rs)}"
    return out


def format_per_tool(per_tool: dict) -> str:
    """The per-tool success table (tools as rows, variants as columns) as markdown."""
    variants = list(next(iter(per_tool.values()), {}))
    text = "\n| tool | " + " | ".join(variants) + " |\n|---|" + "---|" * len(variants) + "\n"
    return text + "".join(f"| {t} | " + " | ".join(per_tool[t][v] for v in variants) + " |\n" for t in per_tool)


class SystemStudy(scaffold.Study):
    """The system study on the study scaffold: one trial per (variant, tool, seed)."""

    name = "system"
    config_type = SystemStudyConfig

    def trials(self, config: SystemStudyConfig) -> list[dict]:
        return [{"variant": v, "tool": t, "seed": s, "hand": h} for t in config.tools for s in config.seeds
                for h in config.hands for v in config.variants]

    def run_trial(self, config: SystemStudyConfig, trial: dict) -> dict:
        return run_trial(trial["variant"], trial["tool"], trial["seed"], trial["hand"])

    def failed_row(self, trial: dict, failure: TrialFailure) -> dict:
        return {"success": False, "failure": "trial_error", "detail": failure.reason}

    def summarise(self, config: SystemStudyConfig, rows: list[dict]) -> dict:
        return {"summary": summarize(rows, config.variants, config.hands),
                "per_tool": per_tool_successes(rows, config.variants, config.tools, config.hands)}

    def table(self, summary: dict) -> str:
        return "# System study\n\n" + format_table(summary["summary"]) + format_per_tool(summary["per_tool"])

    def plots(self, rows: list[dict], summary: dict, out_dir: Path, *, config=None) -> list[Path]:
        if not summary["summary"]:
            return []
        _plot(summary["summary"], out_dir)
        return [out_dir / "system.png"]

    def config_document(self, config: SystemStudyConfig) -> dict:
        doc = super().config_document(config)
        if not doc.get("extra"):
            doc.pop("extra", None)
        return {**doc, "full_system": default_config("demo")}

    def label(self, trial: dict, row: dict) -> str:
        hand = "" if trial["hand"] == "proxy" else f" [{trial['hand']}]"
        return f"{trial['variant']}{hand} {trial['tool']} seed {trial['seed']}: {'ok' if row['success'] else row['failure']}"


#: The system study (``handover study system``).
STUDY = SystemStudy()


def run_study(cfg: SystemStudyConfig, out: Path, progress: scaffold.Progress | None = None) -> list[dict]:
    """Run every (variant, tool, seed) trial not yet in ``out/rows.jsonl`` (a rerun resumes),
    then write ``table.md``, ``results.json``, ``config.json`` and ``system.png``
    (:func:`robot_handover.eval.study.run_study`); returns the per-variant summary."""
    return scaffold.run_study(STUDY, cfg, out, progress)["summary"]

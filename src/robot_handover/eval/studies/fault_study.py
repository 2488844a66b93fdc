"""Fault injection: the whole system (the default demo) with one fault of
:data:`robot_handover.sim.faults.FAULT_KINDS` at a time, over tools x seeds.

One trial is one episode. Its row says what the system did, read from the ground truth,
not from the robot's own account:

* ``handed_over``: the episode succeeded;
* ``held``: it ended with the robot holding the tool (stopped, waited, refused to let go);
* ``left_on_table``: it ended before the grasp (the tool where it was);
* ``pulled_out``: the receiver ended holding the tool although the gripper never let go
  (it drew the tool out of the fingers: no drop, but no handover either);
* ``dropped``: the tool ended held by nobody, off the table's rest pose;
* ``released_unsafely``: the gripper let go before the receiver held the tool (or with
  nobody holding it), and ``contact`` a robot link touched the receiver.

A fault is handled as documented when no trial dropped the tool, released it unsafely or
touched the receiver; each trial's outcome is set against the kind's ``expected`` text.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from robot_handover.errors import ConfigError
from robot_handover.eval import study as scaffold
from robot_handover.eval.scenarios import default_config, run_scenario
from robot_handover.eval.studies.trials import TrialFailure
from robot_handover.sim.faults import FAULT_KINDS, Fault, parse_faults

#: Tools of the fault study by default: the default screwdriver and the heavier hammer.
DEFAULT_TOOLS: tuple[str, ...] = ("screwdriver", "hammer")
OUTCOMES = ("handed_over", "held", "pulled_out", "left_on_table", "dropped", "released_unsafely")


@dataclass(frozen=True)
class FaultStudyConfig:
    """Attributes: faults (spec strings of :mod:`robot_handover.sim.faults`, "none" for the
    fault-free reference), tools, seeds, hand (the receiver's hand, ``sim.cell.HANDS``: the
    default demo's proxy, or the physical person)."""

    faults: tuple[str, ...] = ("none", *FAULT_KINDS)
    tools: tuple[str, ...] = DEFAULT_TOOLS
    seeds: tuple[int, ...] = tuple(range(5))
    hand: str = "proxy"

    def __post_init__(self) -> None:
        from robot_handover.sim.cell import HANDS

        if self.hand not in HANDS:
            raise ConfigError(f"hand={self.hand!r} is not a receiver hand; known: {', '.join(HANDS)}")
        parse_faults([f for f in self.faults if f != "none"])
        if not self.faults or not self.tools or not self.seeds:
            raise ConfigError(f"FaultStudyConfig needs faults, tools and seeds, got {self.faults!r}, "
                              f"{self.tools!r}, {self.seeds!r}")


def outcome(record: dict, trace: dict) -> str:
    """What the system did in one episode (one of :data:`OUTCOMES`), from the ground truth."""
    m = record["metrics"]
    if record["failure"] == "released_without_receiver" or _released_before_hold(m):
        return "released_unsafely"
    if m.get("dropped") or record["failure"] == "dropped":
        return "dropped"
    if record["success"]:
        return "handed_over"
    holds = np.asarray(trace.get("truth_robot_holds", [0.0]))
    if holds.size and holds[-1] > 0.5:
        return "held"
    receiver = np.asarray(trace.get("truth_receiver_holds", [0.0]))
    if receiver.size and receiver[-1] > 0.5:
        return "pulled_out"
    return "left_on_table" if not np.any(holds > 0.5) else "dropped"


def _released_before_hold(m: dict) -> bool:
    """The release came before the receiver held the tool (carried >= 95 % of its weight or
    held it alone; ``receiver_holds_time_s`` of the cycle metrics)."""
    t_rel, t_hold = m.get("release_time_s"), m.get("receiver_holds_time_s")
    return t_rel is not None and (t_hold is None or t_rel < t_hold - 0.002)


def run_trial(fault: str, tool: str, seed: int, hand: str = "proxy") -> dict:
    """One episode of the full system with ``fault`` ("none": no fault) and the receiver's
    ``hand``: its row."""
    cfg = replace(default_config("demo"), tool=tool, seed=int(seed), faults=() if fault == "none" else (fault,),
                  hand=hand)
    run = run_scenario(cfg, None, plots=False)
    rec, m = run.record, run.record["metrics"]
    return {"fault": fault, "tool": tool, "seed": int(seed), "hand": hand, "success": bool(rec["success"]),
            "failure": rec["failure"], "detail": rec["failure_detail"], "outcome": outcome(rec, run.result.trace),
            "contact": rec["failure"] in ("contact_with_receiver", "contact_over_limit") or bool(
                m.get("robot_receiver_contacts", 0.0)),
            "over_limit": rec["failure"] == "contact_over_limit",
            "contact_peak_n": m.get("robot_receiver_contact_peak_n", 0.0),
            "merl_percent": m.get("merl_percent"),
            "cycle_time_s": m.get("cycle_time_s"), "episode_sim_time_s": m.get("episode_sim_time_s"),
            "peak_wrist_force_n": m.get("peak_wrist_force_n"),
            "min_robot_receiver_distance_m": m.get("min_robot_receiver_distance_m")}


def summarize(rows: list[dict], faults: tuple[str, ...]) -> list[dict]:
    """One summary per fault: outcomes counted, failure reasons, handled as documented."""
    out = []
    for f in faults:
        rs = [r for r in rows if r["fault"] == f]
        if not rs:
            continue
        counts = {o: sum(r.get("outcome") == o for r in rs) for o in OUTCOMES}
        fails: dict[str, int] = {}
        for r in rs:
            if not r["success"]:
                fails[r["failure"]] = fails.get(r["failure"], 0) + 1
        contacts = sum(bool(r.get("contact")) for r in rs)
        over = sum(bool(r.get("over_limit")) for r in rs)
        peak = max((float(r.get("contact_peak_n") or 0.0) for r in rs), default=0.0)
        kind = FAULT_KINDS[Fault.parse(f).kind] if f != "none" else None
        out.append({"fault": f, "episodes": len(rs), **counts, "contacts": contacts, "over_limit": over,
                    "contact_peak_n": peak, "failures": fails,
                    "safe": counts["dropped"] == 0 and counts["released_unsafely"] == 0 and contacts == 0,
                    "expected": kind.expected if kind else "the handover completes"})
    return out


def format_table(summary: list[dict]) -> str:
    lines = ["| fault | episodes | handed over | held | pulled out | left on table | dropped | released unsafely | "
             "contacts | over ISO/TS 15066 | peak contact N | failures | safe | expected |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for s in summary:
        fails = ", ".join(f"{k} {n}" for k, n in sorted(s["failures"].items())) or "none"
        lines.append(f"| {s['fault']} | {s['episodes']} | {s['handed_over']} | {s['held']} | {s['pulled_out']} | "
                     f"{s['left_on_table']} | "
                     f"{s['dropped']} | {s['released_unsafely']} | {s['contacts']} | {s.get('over_limit', 0)} | "
                     f"{s.get('contact_peak_n', 0.0):.1f} | {fails} | "
                     f"{'yes' if s['safe'] else '**no**'} | {s['expected']} |")
    total = sum(s["episodes"] for s in summary)
    unsafe = sum(s["dropped"] + s["released_unsafely"] + s["contacts"] for s in summary)
    return "\n".join(lines) + f"\n\n{total} episodes; dropped, released unsafely or touching the receiver: {unsafe}.\n"


def _plot(summary: list[dict], out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = [s["fault"] for s in summary]
    colours = {"handed_over": "tab:green", "held": "tab:blue", "pulled_out": "tab:orange", "left_on_table": "tab:gray",
               "dropped": "tab:red", "released_unsafely": "tab:purple"}
    fig, ax = plt.subplots(figsize=(max(6.0, 0.7 * len(names) + 2), 4.2), constrained_layout=True)
    bottom = np.zeros(len(names))
    for o in OUTCOMES:
        v = np.array([100.0 * s[o] / s["episodes"] for s in summary])
        ax.bar(names, v, bottom=bottom, color=colours[o], label=o.replace("_", " "))
        bottom += v
    ax.set_ylabel("episodes [%]")
    ax.set_ylim(0, 105)
    ax.tick_params(axis="x", rotation=40, labelsize=8)
    for lab in ax.get_xticklabels():
        lab.set_ha("right")
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    ax.set_title("What the whole system did under each injected fault")
    fig.savefig(out / "faults.png", dpi=110)
    plt.close(fig)


class FaultStudy(scaffold.Study):
    """The fault study on the study scaffold: one trial per (fault, tool, seed)."""

    name = "faults"
    config_type = FaultStudyConfig

    def trials(self, config: FaultStudyConfig) -> list[dict]:
        return [{"fault": f, "tool": t, "seed": int(s)} for t in config.tools for s in config.seeds
                for f in config.faults]

    def run_trial(self, config: FaultStudyConfig, trial: dict) -> dict:
        return run_trial(trial["fault"], trial["tool"], trial["seed"], config.hand)

    def failed_row(self, trial: dict, failure: TrialFailure) -> dict:
        return {"success": False, "failure": "trial_error", "outcome": "trial_error", "detail": failure.reason}

    def summarise(self, config: FaultStudyConfig, rows: list[dict]) -> dict:
        return {"summary": summarize(rows, config.faults)}

    def table(self, summary: dict) -> str:
        return "# Fault study\n\n" + format_table(summary["summary"])

    def plots(self, rows: list[dict], summary: dict, out_dir: Path, *, config=None) -> list[Path]:
        if not summary["summary"]:
            return []
        _plot(summary["summary"], out_dir)
        return [out_dir / "faults.png"]

    def config_document(self, config: FaultStudyConfig) -> dict:
        kinds = {k: {"what": v.what, "trigger": v.trigger, "delay_s": v.delay_s, "duration_s": v.duration_s,
                     "magnitude": v.magnitude, "unit": v.unit, "expected": v.expected} for k, v in FAULT_KINDS.items()}
        return {**super().config_document(config), "fault_kinds": kinds, "full_system": default_config("demo")}

    def label(self, trial: dict, row: dict) -> str:
        return f"{trial['fault']} {trial['tool']} seed {trial['seed']}: {row['outcome']}"


#: The fault study (``handover study faults``).
STUDY = FaultStudy()


def run_study(cfg: FaultStudyConfig, out: Path, progress: scaffold.Progress | None = None) -> list[dict]:
    """Run every (fault, tool, seed) trial not yet in ``out/rows.jsonl`` (a rerun resumes),
    then write ``table.md``, ``results.json``, ``config.json`` and ``faults.png``
    (:func:`robot_handover.eval.study.run_study`); returns the per-fault summary."""
    return scaffold.run_study(STUDY, cfg, out, progress)["summary"]

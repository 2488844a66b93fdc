"""The task-oriented presentation study (paper 000 Exp. I/II, Fig. 3/4; 001 §V-B safety).

Runs the matrix tools x tasks (the pairs where the tool suits the task) x strategies x
seeds as real episodes in the MuJoCo cell through :func:`run_scenario`, and measures on
each episode:

* success and the failure reason;
* the in-hand adjustment: the rotation from the tool's orientation when the receiver's
  hand took it (first tick the receiver holds it) to the nearest start-of-use
  orientation of the task's contact-pose class
  (:func:`robot_handover.planning.in_hand.in_hand_adjustment_deg`);
* whether the robot's fingers touched the handle part (cell contacts, every tick);
* the smallest angle between the hazardous part's direction and the direction from it
  to the receiver's palm over the transport phase (on the trace).

The finger contacts are not part of the episode trace, so the study runs the episode
with :class:`ContactMonitor`, the cell's monitor plus that one ground-truth column,
installed for the duration of the run (see :func:`_contact_monitor`).
"""

from __future__ import annotations

import contextlib
import csv
import json
import time
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Callable

import numpy as np

from robot_handover.episode.runner import PHASES, EpisodeConfig
from robot_handover.geometry import make_T, quat_to_R
from robot_handover.sim.truth import SimMonitor

#: (tool, task, manipulandum label, T_world_manipulandum or None) of 000 Exp. I, Workshop
#: tools (the pairs of ``bench/bench_skills.py``) and the level III poses.
_WALL = make_T(np.array([[0.0, 0, -1], [0, 1, 0], [1, 0, 0]]), [0.95, 0.45, 0.95]).tolist()
_TABLE = make_T(np.eye(3), [0.80, 0.45, 0.75]).tolist()
_XYL_0 = make_T(np.eye(3), [0.80, 0.50, 0.78]).tolist()
_XYL_90 = make_T(np.array([[0.0, -1, 0], [1, 0, 0], [0, 0, 1]]), [0.80, 0.50, 0.78]).tolist()


@dataclass(frozen=True)
class Cell:
    """One matrix cell: ``tool`` for ``task``, with the manipulandum pose when level III."""

    tool: str
    task: str
    manipulandum: str = ""
    T_world_manipulandum: tuple | None = None

    @property
    def label(self) -> str:
        return f"{self.tool}/{self.task}" + (f"@{self.manipulandum}" if self.manipulandum else "")


def _t(T) -> tuple:
    return tuple(tuple(r) for r in T)


DEFAULT_CELLS: tuple[Cell, ...] = (
    Cell("metal_spoon", "stir"), Cell("metal_spoon", "push"), Cell("metal_spoon", "cut"),
    Cell("stubby_screwdriver", "push"), Cell("stubby_screwdriver", "knock"), Cell("stubby_screwdriver", "screw"),
    Cell("stubby_screwdriver", "screw", "screw-in-table", _t(_TABLE)),
    Cell("stubby_screwdriver", "screw", "screw-in-wall", _t(_WALL)),
    Cell("stubby_screwdriver", "knock", "xylophone-0", _t(_XYL_0)),
    Cell("stubby_screwdriver", "knock", "xylophone-90", _t(_XYL_90)),
    Cell("workshop:screwdriver", "screw"), Cell("workshop:hammer", "knock"),
)


@dataclass(frozen=True)
class PresentationStudyConfig:
    """Attributes:
    cells: the matrix cells. strategies: planner names. seeds: seeds per cell.
    seed: base seed (trial i uses seed + i). transport / release: part names.
    """

    cells: tuple[Cell, ...] = DEFAULT_CELLS
    strategies: tuple[str, ...] = ("task", "auto", "safe", "typical")
    seeds: int = 5
    seed: int = 0
    transport: str = "minjerk"
    release: str = "threshold"


class ContactMonitor(SimMonitor):
    """The cell monitor plus the number of robot-handle contacts per tick."""

    def sample(self) -> dict[str, float]:
        s = super().sample()
        handles = {f"tool/{p.name}" for p in self.cell.tool.parts if p.role == "handle"}
        s["finger_handle_contacts"] = float(sum(1 for g, _ in self.cell.truth_finger_tool_contacts() if g in handles))
        return s


@contextlib.contextmanager
def _contact_monitor():
    """Run episodes of :func:`run_scenario` with :class:`ContactMonitor` (restored after).
    ``run_scenario`` builds its monitor itself; it has no parameter for another one."""
    from robot_handover.eval import scenarios

    old = scenarios.SimMonitor
    scenarios.SimMonitor = ContactMonitor
    try:
        yield
    finally:
        scenarios.SimMonitor = old


def scenario_for(cell: Cell, strategy: str, seed: int, cfg: PresentationStudyConfig):
    from robot_handover.eval.scenarios import ScenarioConfig

    opts = {} if cell.T_world_manipulandum is None else {"manipulandum": [list(r) for r in cell.T_world_manipulandum]}
    return ScenarioConfig(name="presentation-study", tool=cell.tool, seed=seed, planner=strategy,
                          transport=cfg.transport, release=cfg.release, episode=EpisodeConfig(task=cell.task),
                          options=opts)


def measure(result, cell: Cell, tool) -> dict:
    """Per-episode measurements from the trace (see the module docstring)."""
    from robot_handover.planning.in_hand import in_hand_adjustment_deg
    from robot_handover.planning.strategies import hazard_angle_deg, hazard_centre_tool
    from robot_handover.skills.usage import skill_for

    tr = result.trace
    out: dict = {"success": bool(result.success), "failure": result.failure or "", "detail": result.failure_detail}
    plan_ev = [e for e in result.events if e["event"] == "planned"]
    out["level"] = plan_ev[0].get("level", "") if plan_ev else ""
    out["plan_wall_s"] = plan_ev[0].get("wall_s", float("nan")) if plan_ev else float("nan")
    fh = tr.get("truth_finger_handle_contacts")
    out["handle_covered"] = bool(fh is not None and np.any(np.asarray(fh) > 0))
    out["in_hand_deg"] = float("nan")
    out["hazard_min_deg"] = float("nan")
    if "tool_quat" not in tr:
        return out
    held = np.asarray(tr.get("truth_receiver_holds", []))
    Tm = None if cell.T_world_manipulandum is None else np.asarray(cell.T_world_manipulandum, float)
    if held.size and np.any(held > 0.5):
        i = int(np.argmax(held > 0.5))
        try:
            u = skill_for(cell.task, tool, Tm)
            out["in_hand_deg"] = in_hand_adjustment_deg(quat_to_R(tr["tool_quat"][i]), u.R_world_tool_candidates,
                                                        u.symmetry_angles_rad)
        except (KeyError, ValueError, FileNotFoundError):
            pass
    if hazard_centre_tool(tool) is not None:
        ph = np.asarray(tr["phase"])
        idx = np.where(ph == PHASES.index("transport"))[0]
        if idx.size:
            angs = [hazard_angle_deg(tool, make_T(quat_to_R(tr["tool_quat"][k]), tr["tool_pos"][k]), tr["palm_pos"][k])
                    for k in idx[::5]]
            out["hazard_min_deg"] = float(np.min(angs))
            out["hazard_start_deg"] = float(angs[0])
    return out


def run_study(cfg: PresentationStudyConfig, progress: Callable[[int, int, str], None] | None = None) -> list[dict]:
    from robot_handover.eval.scenarios import run_scenario
    from robot_handover.tools.registry import get_tool

    rows = []
    total = len(cfg.cells) * len(cfg.strategies) * cfg.seeds
    n = 0
    with _contact_monitor():
        for cell in cfg.cells:
            tool = get_tool(cell.tool)
            for strat in cfg.strategies:
                for i in range(cfg.seeds):
                    seed = cfg.seed + i
                    t0 = time.perf_counter()
                    try:
                        res = run_scenario(scenario_for(cell, strat, seed, cfg), None, plots=False).result
                        m = measure(res, cell, tool)
                    except Exception as e:  # a crash is a result of the study, reported per row
                        m = {"success": False, "failure": "crash", "detail": f"{type(e).__name__}: {e}", "level": "",
                             "handle_covered": False, "in_hand_deg": float("nan"), "hazard_min_deg": float("nan")}
                    m.update(cell=cell.label, tool=cell.tool, task=cell.task, strategy=strat, seed=seed,
                             wall_s=time.perf_counter() - t0)
                    rows.append(m)
                    n += 1
                    if progress:
                        progress(n, total, f"{cell.label} {strat} seed {seed}")
    return rows


def _med(v):
    v = [x for x in v if np.isfinite(x)]
    return float(np.median(v)) if v else float("nan")


def summarize(rows: list[dict]) -> list[dict]:
    """One row per (cell, strategy)."""
    keys = []
    for r in rows:
        k = (r["cell"], r["strategy"])
        if k not in keys:
            keys.append(k)
    out = []
    for cell, strat in keys:
        rs = [r for r in rows if r["cell"] == cell and r["strategy"] == strat]
        fails = sorted({f"{r['failure']}: {r['detail'][:90]}" for r in rs if not r["success"]})
        out.append({"cell": cell, "strategy": strat, "level": next((r["level"] for r in rs if r["level"]), ""),
                    "success": f"{sum(r['success'] for r in rs)}/{len(rs)}",
                    "in_hand_median_deg": _med([r["in_hand_deg"] for r in rs]),
                    "handle_covered": sum(r["handle_covered"] for r in rs),
                    "hazard_min_deg": float(np.nanmin([r.get("hazard_min_deg", np.nan) for r in rs]))
                    if any(np.isfinite(r.get("hazard_min_deg", np.nan)) for r in rs) else float("nan"),
                    "failures": "; ".join(fails)})
    return out


def format_table(summary: list[dict]) -> str:
    lines = ["| cell | strategy | level | success | in-hand median [deg] | handle covered | min hazard angle [deg] | failures |",
             "|---|---|---|---|---|---|---|---|"]
    for s in summary:
        lines.append(f"| {s['cell']} | {s['strategy']} | {s['level']} | {s['success']} | {s['in_hand_median_deg']:.1f} | "
                     f"{s['handle_covered']} | {s['hazard_min_deg']:.0f} | {s['failures']} |")
    return "\n".join(lines)


def overall(rows: list[dict]) -> dict:
    """Medians of the in-hand adjustment per strategy over successful episodes."""
    out = {}
    for strat in sorted({r["strategy"] for r in rows}):
        rs = [r for r in rows if r["strategy"] == strat]
        out[strat] = {"in_hand_median_deg": _med([r["in_hand_deg"] for r in rs]),
                      "success": f"{sum(r['success'] for r in rs)}/{len(rs)}",
                      "handle_covered": int(sum(r["handle_covered"] for r in rs)),
                      "hazard_min_deg": float(np.nanmin([r.get("hazard_min_deg", np.nan) for r in rs]))
                      if any(np.isfinite(r.get("hazard_min_deg", np.nan)) for r in rs) else float("nan")}
    return out


def write_outputs(cfg: PresentationStudyConfig, rows: list[dict], out: Path) -> dict[str, Path]:
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    summ = summarize(rows)
    paths = {"table": out / "table.md", "csv": out / "table.csv", "episodes": out / "episodes.json",
             "config": out / "config.json", "figure": out / "in_hand.png"}
    ov = overall(rows)
    paths["table"].write_text(format_table(summ) + "\n\n" + json.dumps(ov, indent=1) + "\n")
    with open(paths["csv"], "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(summ[0]))
        w.writeheader()
        w.writerows(summ)
    paths["episodes"].write_text(json.dumps(rows, indent=1, default=float))
    paths["config"].write_text(json.dumps(asdict(cfg), indent=1, default=str))
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cells = list(dict.fromkeys(s["cell"] for s in summ))
    strats = list(dict.fromkeys(s["strategy"] for s in summ))
    fig, ax = plt.subplots(figsize=(max(6, 0.9 * len(cells)), 4))
    wbar = 0.8 / max(1, len(strats))
    for j, st in enumerate(strats):
        vals = [next((s["in_hand_median_deg"] for s in summ if s["cell"] == c and s["strategy"] == st), np.nan)
                for c in cells]
        ax.bar(np.arange(len(cells)) + j * wbar, vals, wbar, label=st)
    ax.set_xticks(np.arange(len(cells)) + 0.4 - wbar / 2)
    ax.set_xticklabels(cells, rotation=35, ha="right", fontsize=7)
    ax.set_ylabel("in-hand adjustment, median [deg]")
    ax.axhline(15, color="k", lw=0.8, ls="--")
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(paths["figure"], dpi=120)
    plt.close(fig)
    return paths

"""The task-oriented presentation study (paper 000 Exp. I/II, Fig. 3/4; 001 §V-B safety).

Runs the matrix tools x tasks (the pairs where the tool suits the task) x strategies x
seeds as real episodes in the MuJoCo cell through :func:`run_scenario`, and measures on
each episode:

* success and the failure reason;
* the in-hand adjustment: the rotation from the tool's orientation when the receiver's
  hand took it (first tick the receiver holds it) to the nearest start-of-use
  orientation of the task's contact-pose class
  (:func:`robot_handover.planning.in_hand.in_hand_adjustment_deg`); and the same for the
  tool where the gripper would hold it by the planned tool-in-gripper transform
  (``in_hand_no_slip_deg``), with the tool's pivot in the pads measured from the grasp
  to the end of the closing and from there to the end of the transport (the 2F-85's
  soft pad contacts in this cell let a tool held off its centre of mass creep);
* whether the robot's fingers touched the handle part (cell contacts, every tick);
* the smallest angle between the hazardous part's direction and the direction from it
  to the receiver's palm over the transport phase (on the trace).

The finger contacts are not part of the episode trace, so the study runs the episode
with :class:`ContactMonitor`, the cell's monitor plus that one ground-truth column
(``run_scenario(..., monitor_factory=ContactMonitor)``).

The hazard angle is reported twice: over the transport after the re-orientation above
the grasp point (``hazard_min_deg``: the motion toward the receiver, where 001 §V-B keeps
the delivery pose; 001's experiment, Fig. 9, likewise orients the object at a safe position
after the grasp, (c), before the handover motion to the hand, (e)-(f)), and over the whole transport phase including that turn
(``hazard_min_all_deg``): the cell lays every tool with its functional end toward the
receiver's side of the table, so before the turn the angle is small whatever the plan.
The turn ends at the episode's ``turned`` event (recorded after the re-orientation,
Cartesian or joint-space); in a record without it, at the first transport tick where the
commanded TCP has left the lift position by more than ``turn_end_m``.

Level III cells put the manipulandum in the cell as a static prop
(:mod:`robot_handover.sim.task_props`, ``SceneConfig.props``) and pass its frame to the
planner as ``EpisodeConfig.T_world_manipulandum``.
"""

from __future__ import annotations

import functools
import json
import time
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from robot_handover.episode.runner import PHASES, EpisodeConfig
from robot_handover.eval import study as scaffold
from robot_handover.eval.config_io import config_to_dict
from robot_handover.eval.studies.trials import TrialFailure
from robot_handover.sim.world.tool import part_of_geom
from robot_handover.geometry import make_T, quat_to_R
from robot_handover.planning.strategy_names import STRATEGIES
from robot_handover.sim.truth import SimMonitor

@dataclass(frozen=True)
class Cell:
    """One matrix cell: ``tool`` for ``task``, with the level III prop when given
    (a name of :data:`robot_handover.sim.task_props.PROPS`)."""

    tool: str
    task: str
    prop: str = ""

    @property
    def label(self) -> str:
        return f"{self.tool}/{self.task}" + (f"@{self.prop}" if self.prop else "")


#: 000 Exp. I (novel spoon: stir, push, cut; novel screwdriver = the stubby one: push,
#: knock, screw), level III (screw in the table / in a wall, xylophone bar in two
#: orientations) and Workshop tools for their designated tasks.
DEFAULT_CELLS: tuple[Cell, ...] = (
    Cell("metal_spoon", "stir"), Cell("metal_spoon", "push"), Cell("metal_spoon", "cut"),
    Cell("stubby_screwdriver", "push"), Cell("stubby_screwdriver", "knock"), Cell("stubby_screwdriver", "screw"),
    Cell("stubby_screwdriver", "screw", "screw_table"), Cell("stubby_screwdriver", "screw", "screw_wall"),
    Cell("stubby_screwdriver", "knock", "xylophone_0"), Cell("stubby_screwdriver", "knock", "xylophone_90"),
    Cell("workshop:screwdriver", "screw"), Cell("workshop:hammer", "knock"),
)


@dataclass(frozen=True)
class PresentationStudyConfig:
    """Attributes:
    cells: the matrix cells. strategies: planner names. seeds: seeds per cell.
    seed: base seed (trial i uses seed + i). transport / release: part names.
    turn_end_m: the re-orientation above the grasp ends when the commanded TCP has moved
        this far from the lift position [m].
    """

    cells: tuple[Cell, ...] = DEFAULT_CELLS
    strategies: tuple[str, ...] = STRATEGIES
    seeds: int = 5
    seed: int = 0
    transport: str = "minjerk"
    release: str = "threshold"
    turn_end_m: float = 0.002


class ContactMonitor(SimMonitor):
    """The cell monitor plus the number of robot-handle contacts per tick."""

    def sample(self) -> dict[str, float]:
        s = super().sample()
        handles = {f"tool/{p.name}" for p in self.cell.tool.parts if p.role == "handle"}
        s["finger_handle_contacts"] = float(sum(1 for g, _ in self.cell.truth_finger_tool_contacts() if part_of_geom(g) in handles))
        return s


def scenario_for(cell: Cell, strategy: str, seed: int, cfg: PresentationStudyConfig):
    from robot_handover.eval.scenarios import ScenarioConfig
    from robot_handover.sim.cell import CellConfig
    from robot_handover.sim.scene import SceneConfig

    cell_cfg = CellConfig()
    ep = EpisodeConfig(task=cell.task)
    if cell.prop:
        from robot_handover.sim.task_props import prop_pose

        scene = replace(cell_cfg.scene, props=(cell.prop,))
        cell_cfg = replace(cell_cfg, scene=scene)
        T_m = prop_pose(cell.prop, scene.table_height_m)
        ep = replace(ep, T_world_manipulandum=tuple(tuple(float(v) for v in r) for r in T_m))
    return ScenarioConfig(name="presentation-study", tool=cell.tool, seed=seed, planner=strategy,
                          transport=cfg.transport, release=cfg.release, cell=cell_cfg, episode=ep)


def manipulandum_pose(cell: Cell) -> np.ndarray | None:
    """The cell's ``T_world_manipulandum`` (4, 4), or None."""
    if not cell.prop:
        return None
    from robot_handover.sim.scene import SceneConfig
    from robot_handover.sim.task_props import prop_pose

    return prop_pose(cell.prop, SceneConfig().table_height_m)


def measure(result, cell: Cell, tool, turn_end_m: float = 0.002) -> dict:
    """Per-episode measurements from the trace (see the module docstring)."""
    from robot_handover.planning.strategies import hazard_centre_tool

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
    out.update(_in_hand_at_take(result, cell, tool))
    out.update(_pivot_in_pads(result))
    idx = np.where(np.asarray(tr["phase"]) == PHASES.index("transport"))[0]
    out["present_quat"] = [float(v) for v in tr["tool_quat"][idx[-1]]] if idx.size else []
    if hazard_centre_tool(tool) is not None and idx.size:
        out.update(_hazard_angles(result, tool, idx, turn_end_m))
    return out


def _in_hand_at_take(result, cell: Cell, tool) -> dict:
    """``in_hand_deg`` at the first tick the receiver holds the tool, and ``in_hand_no_slip_deg``
    for the tool where the planned tool-in-gripper transform puts it (what the skill allowed
    to measure before a failure; nothing when the receiver never held it)."""
    from robot_handover.planning.in_hand import usage_adjustment_deg
    from robot_handover.skills.usage import skill_for

    tr = result.trace
    out: dict = {}
    held = np.asarray(tr.get("truth_receiver_holds", []))
    Tm = manipulandum_pose(cell)
    if not (held.size and np.any(held > 0.5)):
        return out
    i = int(np.argmax(held > 0.5))
    try:
        u = skill_for(cell.task, tool, Tm)
        out["in_hand_deg"] = usage_adjustment_deg(u, quat_to_R(tr["tool_quat"][i]))
        # Without the tool's pivot in the pads: the tool where the gripper holds it by
        # the planned tool-in-gripper transform (the planner's share of the adjustment).
        g = result.plans.get("grasp", {})
        if "T_tool_tcp" in g:
            R_tcp = quat_to_R(tr["tcp_quat"][i])
            R_tool_planned = R_tcp @ np.asarray(g["T_tool_tcp"], float)[:3, :3].T
            out["in_hand_no_slip_deg"] = usage_adjustment_deg(u, R_tool_planned)
    except (KeyError, ValueError, FileNotFoundError):
        pass
    return out


def _pivot_in_pads(result) -> dict:
    """The tool's rotation in the pads [deg]: from the planned grasp to the end of the closing
    (``slip_grasp_deg``), and from there to the end of the transport (``slip_carry_deg``)."""
    from robot_handover.geometry import angle_between_rotations

    tr = result.trace
    out: dict = {}
    g = result.plans.get("grasp", {})
    ph_all = np.asarray(tr["phase"])
    if "T_tool_tcp" not in g:
        return out
    R_tcp_tool_plan = np.asarray(g["T_tool_tcp"], float)[:3, :3].T

    def rel(k: int) -> np.ndarray:
        return quat_to_R(tr["tcp_quat"][k]).T @ quat_to_R(tr["tool_quat"][k])

    for name, key in (("close", "slip_grasp_deg"), ("transport", "slip_carry_deg")):
        ks = np.where(ph_all == PHASES.index(name))[0]
        if ks.size:
            ref = R_tcp_tool_plan if name == "close" else rel(int(np.where(ph_all == PHASES.index("close"))[0][-1]))
            out[key] = float(np.degrees(angle_between_rotations(ref, rel(int(ks[-1])))))
    return out


def _hazard_angles(result, tool, idx: np.ndarray, turn_end_m: float) -> dict:
    """The hazard angle [deg] over the transport ticks ``idx`` (every fifth): its least after
    the turn above the grasp, over the whole phase, and at the start (module docstring)."""
    from robot_handover.planning.strategies import hazard_angle_deg

    tr = result.trace
    angs = np.array([hazard_angle_deg(tool, make_T(quat_to_R(tr["tool_quat"][k]), tr["tool_pos"][k]),
                                      tr["palm_pos"][k]) for k in idx[::5]])
    turned = [e["t"] for e in result.events if e["event"] == "turned"]
    if turned:
        # The episode marks the end of the turn above the grasp (a joint-space turn moves
        # the TCP during the turn, so the distance rule below would end it early).
        moved = np.asarray(tr["t"])[idx[::5]] >= turned[0]
    else:
        moved = np.linalg.norm(tr["tcp_target_pos"][idx[::5]] - tr["tcp_target_pos"][idx[0]], axis=1) > turn_end_m
    after = angs[np.argmax(moved):] if np.any(moved) else angs[-1:]
    return {"hazard_min_deg": float(np.min(after)), "hazard_min_all_deg": float(np.min(angs)),
            "hazard_start_deg": float(angs[0])}


@functools.lru_cache(maxsize=32)
def _tool(name: str):
    """The study's tool model ``name`` (loaded once per process)."""
    from robot_handover.tools.registry import get_tool

    return get_tool(name)


def run_episode(cfg: PresentationStudyConfig, cell: Cell, strategy: str, seed: int) -> dict:
    """One episode of ``cell`` with ``strategy`` and ``seed``: its row (the measurements of
    :func:`measure`, the trial's columns and its wall time ``wall_s`` [s])."""
    from robot_handover.eval.scenarios import run_scenario

    t0 = time.perf_counter()
    tool = _tool(cell.tool)
    res = run_scenario(scenario_for(cell, strategy, seed, cfg), None, plots=False,
                       monitor_factory=ContactMonitor).result
    m = measure(res, cell, tool, cfg.turn_end_m)
    m.update(cell=cell.label, tool=cell.tool, task=cell.task, strategy=strategy, seed=seed,
             wall_s=time.perf_counter() - t0)
    return m


def _nanmin(v) -> float:
    v = [x for x in v if np.isfinite(x)]
    return float(np.min(v)) if v else float("nan")


def _med(v):
    v = [x for x in v if np.isfinite(x)]
    return float(np.median(v)) if v else float("nan")


def summarize(rows: list[dict]) -> list[dict]:
    """One row per (cell, strategy); in-hand medians over the successful episodes."""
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
                    "in_hand_median_deg": _med([r["in_hand_deg"] for r in rs if r["success"]]),
                    "in_hand_no_slip_median_deg": _med([r.get("in_hand_no_slip_deg", np.nan) for r in rs
                                                        if r["success"]]),
                    "slip_median_deg": _med([r.get("slip_grasp_deg", np.nan) + r.get("slip_carry_deg", np.nan)
                                             for r in rs if r["success"]]),
                    "handle_covered": sum(r["handle_covered"] for r in rs),
                    "hazard_min_deg": _nanmin([r.get("hazard_min_deg", np.nan) for r in rs]),
                    "hazard_min_all_deg": _nanmin([r.get("hazard_min_all_deg", np.nan) for r in rs]),
                    "failures": "; ".join(fails)})
    return out


def format_table(summary: list[dict]) -> str:
    lines = ["| cell | strategy | level | success | in-hand median [deg] | in-hand without the pivot in the pads "
             "[deg] | pivot in the pads [deg] | handle covered | min hazard angle after "
             "the turn [deg] | min hazard angle, whole transport [deg] | failures |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for s in summary:
        lines.append(f"| {s['cell']} | {s['strategy']} | {s['level']} | {s['success']} | {s['in_hand_median_deg']:.1f} | "
                     f"{s['in_hand_no_slip_median_deg']:.1f} | {s['slip_median_deg']:.1f} | "
                     f"{s['handle_covered']} | {s['hazard_min_deg']:.0f} | {s['hazard_min_all_deg']:.0f} | "
                     f"{s['failures']} |")
    return "\n".join(lines)


def overall(rows: list[dict]) -> dict:
    """Medians of the in-hand adjustment per strategy over successful episodes."""
    out = {}
    for strat in sorted({r["strategy"] for r in rows}):
        rs = [r for r in rows if r["strategy"] == strat]
        ok = [r for r in rs if r["success"]]
        out[strat] = {"in_hand_median_deg": _med([r["in_hand_deg"] for r in ok]),
                      "in_hand_no_slip_median_deg": _med([r.get("in_hand_no_slip_deg", np.nan) for r in ok]),
                      "success": f"{sum(r['success'] for r in rs)}/{len(rs)}",
                      "handle_covered": int(sum(r["handle_covered"] for r in rs)),
                      "hazard_min_deg": _nanmin([r.get("hazard_min_deg", np.nan) for r in rs]),
                      "hazard_min_all_deg": _nanmin([r.get("hazard_min_all_deg", np.nan) for r in rs])}
    if "task" in out and "typical" in out:
        a, b = out["task"]["in_hand_median_deg"], out["typical"]["in_hand_median_deg"]
        out["typical_over_task"] = float(b / a) if np.isfinite(a) and a > 0 else (float("inf") if np.isfinite(b) else float("nan"))
        a, b = out["task"]["in_hand_no_slip_median_deg"], out["typical"]["in_hand_no_slip_median_deg"]
        out["typical_over_task_no_slip"] = float(b / a) if np.isfinite(a) and a > 0 else float("nan")
    # Level III: the presented orientation with the screw in the table vs in the wall.
    for strat in sorted({r["strategy"] for r in rows}):
        qt = [r["present_quat"] for r in rows if r["strategy"] == strat and r["cell"].endswith("@screw_table")
              and r["success"] and r.get("present_quat")]
        qw = [r["present_quat"] for r in rows if r["strategy"] == strat and r["cell"].endswith("@screw_wall")
              and r["success"] and r.get("present_quat")]
        if qt and qw:
            from robot_handover.geometry import angle_between_rotations

            angs = [np.degrees(angle_between_rotations(quat_to_R(np.asarray(a)), quat_to_R(np.asarray(b))))
                    for a, b in zip(qt, qw)]
            out[strat]["table_vs_wall_deg"] = float(np.median(angs))
    return out


def write_files(rows: list[dict], summ: list[dict], out: Path) -> dict[str, Path]:
    """``table.csv`` (the summary), ``episodes.json`` (the rows) and ``in_hand.png`` (the
    in-hand medians per cell and strategy) in ``out``; the paths by name."""
    paths = {"csv": out / "table.csv", "episodes": out / "episodes.json", "figure": out / "in_hand.png"}
    scaffold.write_csv(paths["csv"], summ)
    paths["episodes"].write_text(json.dumps(rows, indent=1, default=float))
    _plot_in_hand(summ, paths["figure"])
    return paths


def _plot_in_hand(summ: list[dict], path: Path) -> None:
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
    fig.savefig(path, dpi=120)
    plt.close(fig)


class PresentationStudy(scaffold.Study):
    """The presentation study on the study scaffold: one episode per (cell, strategy,
    seed); besides the scaffold's files it writes ``table.csv``, ``episodes.json``,
    ``in_hand.png`` and ``presented.png``."""

    name = "presentation"
    config_type = PresentationStudyConfig

    def trials(self, config: PresentationStudyConfig) -> list[dict]:
        return [{"cell": cell.label, "strategy": strat, "seed": config.seed + i} for cell in config.cells
                for strat in config.strategies for i in range(config.seeds)]

    def run_trial(self, config: PresentationStudyConfig, trial: dict) -> dict:
        cell = {c.label: c for c in config.cells}[trial["cell"]]
        return run_episode(config, cell, trial["strategy"], trial["seed"])

    def failed_row(self, trial: dict, failure: TrialFailure) -> dict:
        tool, task = trial["cell"].rsplit("/", 1)
        return {"success": False, "failure": "crash", "detail": failure.reason, "level": "", "handle_covered": False,
                "in_hand_deg": float("nan"), "hazard_min_deg": float("nan"), "tool": tool, "task": task.split("@")[0]}

    def summarise(self, config: PresentationStudyConfig, rows: list[dict]) -> dict:
        return {"summary": summarize(rows), "overall": overall(rows)}

    def table(self, summary: dict) -> str:
        return format_table(summary["summary"]) + "\n\n" + json.dumps(summary["overall"], indent=1) + "\n"

    def plots(self, rows: list[dict], summary: dict, out_dir: Path, *, config=None) -> list[Path]:
        from robot_handover.eval.studies.presentation_figure import presented_panels

        paths = list(write_files(rows, summary["summary"], out_dir).values()) if summary["summary"] else []
        panels = presented_panels(rows, out_dir / "presented.png", tuple(dict.fromkeys(r["strategy"] for r in rows)))
        return paths + ([panels] if panels is not None else [])

    def config_document(self, config: PresentationStudyConfig) -> dict:
        return config_to_dict(config)

    def label(self, trial: dict, row: dict) -> str:
        return f"{trial['cell']} {trial['strategy']} seed {trial['seed']}"


#: The presentation study (``handover study presentation``).
STUDY = PresentationStudy()


def run_study(cfg: PresentationStudyConfig, progress: scaffold.Progress | None = None) -> list[dict]:
    """Every (cell, strategy, seed) episode's row, in memory (no files: see
    :func:`robot_handover.eval.study.run_study` with :data:`STUDY` for the study's folder)."""
    trials = STUDY.trials(cfg)
    rows = []
    for n, trial in enumerate(trials, 1):
        rows.append(scaffold.trial_row(STUDY, cfg, trial))
        if progress:
            progress(n, len(trials), STUDY.label(trial, rows[-1]))
    return rows


def write_outputs(cfg: PresentationStudyConfig, rows: list[dict], out: Path) -> dict[str, Path]:
    """``table.md``, ``table.csv``, ``episodes.json``, ``config.json`` and ``in_hand.png`` of
    ``rows`` in ``out`` (what :func:`robot_handover.eval.study.run_study` writes besides
    its own files); the paths by name."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    summary = STUDY.summarise(cfg, rows)
    paths = {"table": scaffold.write_atomic(out / "table.md", STUDY.table(summary))}
    paths.update(write_files(rows, summary["summary"], out))
    paths["config"] = scaffold.write_atomic(out / "config.json", json.dumps(config_to_dict(cfg), indent=2, default=str))
    return paths

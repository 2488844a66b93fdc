"""Tool recognition without tool learning (paper 004): the need test, the choice and the scores.

For each seeded trial: a skill, an object-goal placement inside (no-tool trial) or beyond
(tool trial) the hand's constraints, the cascaded search of eq 6 on the robot's IK, and
for tool trials a seeded candidate set mixing suitable, too-short and wrong-shape
objects, from which :func:`select_tool` chooses. Writes a CSV table, the resolved
configuration (JSON), a PNG of the eq 1 score distributions (matching vs
non-matching shape) and a top view of the object paths (like the paper's Figs 3-4);
every trial is executed in the MuJoCo cell (bare hand or the chosen tool), and three
bad-input cases check that the robot leaves the object alone and says why.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from robot_handover.episode.tool_use.executor import ExecutorConfig, TaskTargets, execute
from robot_handover.episode.tool_use.observe import observe_task
from robot_handover.eval.studies.tool_use_seen import cloud_identities, seen_task
from robot_handover.episode.tool_use.kinematics import Q_SEEDS, TableAwareIK, reach_ik
from robot_handover.eval import study as scaffold
from robot_handover.planning.tool_use.hand_feature import finger_overhang_m, hand_feature
from robot_handover.planning.tool_use.opd import OPDConfig
from robot_handover.planning.tool_use.reach import cascaded_reach, channel_width_test, tool_holding_shortfall
from robot_handover.planning.tool_use.selection import Selection, ToolNeed, select_tool
from robot_handover.planning.tool_use.skills import SkillConfig, hand_pusher, skill_path
from robot_handover.sim.tool_use.cell import ToolUseCell
from robot_handover.sim.tool_use.clouds import PresentedClouds
from robot_handover.robot.description import Q_HOME
from robot_handover.sim.tool_use.scene import CHANNEL_HEIGHT_M, Channel, ToolUseSceneConfig, slot_pose
from robot_handover.sim.tool_use.tools import BODY_HEIGHT_M, POST_HEIGHT_M, SHAPE_FOR_SKILL, l_hook, plate, random_tool_set, stick, u_pusher

SKILLS = ("pull_back", "push_forward", "push_sideways", "channel")
#: Where the robot's picture of the task comes from (:attr:`ToolUseStudyConfig.perception`).
PERCEPTION_MODES = ("camera", "truth")


@dataclass(frozen=True)
class ToolUseStudyConfig:
    """Study settings.

    Attributes:
        n_tool_sets: seeded tool trials (each with its own candidate set); the issue asks >= 20.
        n_no_tool: seeded no-tool trials.
        seed: base seed.
        r_obj_m: object radius [m] (paper: 4 cm; 3 cm here so it fits the open 2F-85's 85 mm).
        channel_clearance_m: clearance kept from each channel wall [m].
        candidates_per_set: objects presented per tool trial.
        execute: run every trial in the MuJoCo cell (else only the need test and the choice).
        max_placement_tries: rejection sampling of a placement of the wanted kind.
        tool_reach_margin_m: what ``L`` adds to the tool-holding hand's standoff [m]: the
            grasp lies half the handle post (1.1 cm) behind the stick's proximal end, a
            straight tool's working point half its 4 cm head before its distal end (2 cm),
            and the bisection's 5 mm tolerance.
        perception: "camera": the robot folds its arm away, looks at the table with its
            RGB-D camera and takes the object, the goal, Task B's channel and the
            candidates' clouds from that one frame (§III-C); the need test and the choice
            then run on what it saw. "truth": the object and the goal from the scene, the
            candidates' clouds sampled from their meshes (the comparison run).
    """

    n_tool_sets: int = 24
    n_no_tool: int = 20
    seed: int = 0
    r_obj_m: float = 0.03
    channel_clearance_m: float = 0.01
    candidates_per_set: int = 6
    execute: bool = True
    max_placement_tries: int = 40
    tool_reach_margin_m: float = 0.04
    perception: str = "camera"

    def __post_init__(self) -> None:
        if self.perception not in PERCEPTION_MODES:
            raise ValueError(f"perception must be one of {PERCEPTION_MODES}, got {self.perception!r}")


def _draw(rng: np.random.Generator, skill: str, far: bool) -> tuple[np.ndarray, np.ndarray, float | None]:
    """A candidate object, goal (3,) [m] and channel width (Task B) for a trial.

    Near placements are drawn over a generous region and then kept only when the reach
    test says the bare hand can do them (see :func:`_placement`), so "within constraints"
    is decided by the same model the robot uses.
    """
    if skill == "pull_back":
        o = np.array([rng.uniform(1.2, 1.35) if far else rng.uniform(0.45, 0.72), rng.uniform(-0.12, 0.12), 0.0])
        g = o + [-rng.uniform(0.15, 0.25), 0, 0]
    elif skill == "push_forward":
        o = np.array([rng.uniform(0.95, 1.05) if far else rng.uniform(0.4, 0.6), rng.uniform(-0.12, 0.12), 0.0])
        g = o + [rng.uniform(0.15, 0.25), 0, 0]
    elif skill == "push_sideways":
        o = np.array([rng.uniform(1.1, 1.2) if far else rng.uniform(0.45, 0.7), rng.uniform(-0.2, -0.05), 0.0])
        g = o + [0, rng.uniform(0.12, 0.2), 0]
    else:
        # A narrow channel (tool trial) lies farther out: the tool must keep the hand out of
        # the channel (L covers its depth) yet not bring it inside the arm's inner reach
        # limit, which leaves room for a stick only when the mouth is beyond ~0.6 m.
        o = np.array([rng.uniform(0.58, 0.66) if far else rng.uniform(0.42, 0.52), rng.uniform(-0.08, 0.08), 0.0])
        g = o + [rng.uniform(0.2, 0.28), 0, 0]
        return o, g, (rng.uniform(0.07, 0.09) if far else rng.uniform(0.13, 0.16))
    return o, g, None


def mouth_x(o: np.ndarray, cfg: ToolUseStudyConfig) -> float:
    """Task B: the boxes begin just past the object [m]."""
    return float(o[0] + cfg.r_obj_m + 0.03)


def need_for(skill: str, o: np.ndarray, g: np.ndarray, w_c: float | None, cfg: ToolUseStudyConfig, ik=None,
             mouth_x_m: float | None = None) -> tuple[ToolNeed, float]:
    """Eq 6 for the bare-hand skill's whole path (and eq 9 for a channel); returns the need
    and the bare hand's shortfall [m]. ``mouth_x_m`` is the channel's mouth as seen (None:
    where the scene puts it, :func:`mouth_x`).

    When a tool is needed, the need's ``length_shortfall_m`` is ``L`` of eq 8 taken in the
    posture that holds a tool (:func:`tool_shortfall`), not the bare hand's: the arm holding
    a tool top-down by its vertical handle reaches less far than with the hand horizontal,
    so a stick just longer than the bare hand's shortfall would leave the hand out of reach.
    """
    geo = hand_pusher(skill, cfg.r_obj_m, ExecutorConfig().table_clearance_m if skill != "channel" else 0.01)
    path = skill_path(skill, o, g, cfg.r_obj_m, geo.face_offset_m, geo.height_m, SkillConfig(), geo.lateral_m)
    reach = cascaded_reach(ik or _ik(), path.points, geo.R_world_hand, list(Q_SEEDS))
    if skill == "channel" and w_c is not None:
        # Depth past the mouth the controlled point must go: the pusher's face at the end.
        mouth = mouth_x(o, cfg) if mouth_x_m is None else mouth_x_m
        depth = float(path.points[max(k for k, kind in enumerate(path.kinds) if kind == "task")][0] + geo.face_offset_m - mouth)
        ch = channel_width_test(hand_feature(skill).width_m, w_c, cfg.channel_clearance_m, depth)
        needed = (not ch.fits) or reach.shortfall_m > 0
        L_hand = max(reach.shortfall_m, ch.depth_shortfall_m)
        # The tool-holding hand rides above the boxes when its lowest point clears them; then
        # only reach sets L. Otherwise it must stay out of the channel: L covers the depth.
        above = tool_hand_height_m() - finger_overhang_m() > CHANNEL_HEIGHT_M + cfg.channel_clearance_m
        L_reach, L_max = tool_shortfall(skill, o, g, cfg) if needed else (0.0, None)
        L = (L_reach if above else max(L_hand + cfg.tool_reach_margin_m, L_reach)) if needed else 0.0
        return ToolNeed(skill, needed, L, w_c, ch.delta_min_m if not ch.fits else reach.delta_min_m, L_max), L_hand
    needed = reach.shortfall_m > 0
    L, L_max = tool_shortfall(skill, o, g, cfg) if needed else (0.0, None)
    return ToolNeed(skill, needed, L, None, L, L_max), reach.shortfall_m


#: The tool-holding hand: top-down, hand x (the stick) along world +x, the forearm
#: direction of the bare-hand skills (as the executor holds it).
R_WORLD_TOOL_HAND = np.diag([1.0, -1.0, -1.0])


def tool_hand_height_m(ex: ExecutorConfig = ExecutorConfig()) -> float:
    """TCP height above the table while it holds a presented tool at its handle [m]:
    the handle's top (the presented tools' body and post), less the grasp depth, plus the
    lift that keeps the tool's body off the table."""
    return BODY_HEIGHT_M + POST_HEIGHT_M - ex.grasp_depth_m + ex.tool_lift_m


def tool_shortfall(skill: str, o: np.ndarray, g: np.ndarray, cfg: ToolUseStudyConfig) -> tuple[float, float]:
    """``L`` (eq 8) for the tool-holding hand and the longest usable stick ``L_max`` [m]:
    the working face's path (the skill path with a face at the controlled point) and the
    hand top-down at handle height behind it along the stick, on the robot's own IK
    (:func:`tool_holding_shortfall`). ``L_max`` is the longest standoff less the eq 10
    calibration's spread toward the robot (``ExecutorConfig.calib_margin_m``)."""
    face = skill_path(skill, o, g, cfg.r_obj_m, 0.0, 0.0, SkillConfig())
    keep = [k in ("approach", "start", "task") for k in face.kinds]
    res = tool_holding_shortfall(
        _reach_ik(), face.points[keep], R_WORLD_TOOL_HAND, np.array([1.0, 0.0, 0.0]), tool_hand_height_m(),
        [Q_HOME], cfg.tool_reach_margin_m,
    )
    return res.shortfall_m, res.max_standoff_m - ExecutorConfig().calib_margin_m[0]


_REACH_IK = None


def _reach_ik():
    global _REACH_IK
    if _REACH_IK is None:
        _REACH_IK = reach_ik()
    return _REACH_IK


_IK = None


def _ik():
    global _IK
    if _IK is None:
        _IK = TableAwareIK()
    return _IK


def _placement(rng: np.random.Generator, skill: str, far: bool, cfg: ToolUseStudyConfig):
    """Rejection-sample a placement whose need matches ``far`` (tool needed or not)."""
    for _ in range(cfg.max_placement_tries):
        o, g, w_c = _draw(rng, skill, far)
        need, L = need_for(skill, o, g, w_c, cfg)
        if need.needed == far:
            return o, g, w_c, need, L
    raise ValueError(f"no {'tool' if far else 'no-tool'} placement for {skill} in {cfg.max_placement_tries} draws")


def _cell(tools, poses, o, g, w_c, cfg: ToolUseStudyConfig, video: bool = False) -> ToolUseCell:
    ch = Channel(mouth_x(o, cfg), float(g[1]), w_c) if w_c is not None else None
    return ToolUseCell(list(zip(tools, poses)), o[:2], g[:2], ch, record_video=video)


def present(rng: np.random.Generator, tools) -> list[np.ndarray]:
    """Poses of the candidates in the scene's slots (random slot order and yaw jitter)."""
    scfg = ToolUseSceneConfig()
    slots = rng.permutation(len(scfg.slot_angles_rad))[: len(tools)]
    return [slot_pose(scfg, int(k), float(rng.uniform(-0.15, 0.15))) for k in slots]


def run_trial(kind: str, i: int, cfg: ToolUseStudyConfig, video: bool = False) -> tuple[dict, dict]:
    """One seeded trial: ``kind`` in {"no_tool", "tool"}; returns (row, extras for plots).

    The placement, the need it was drawn for and the candidates are the trial's design;
    the robot then decides from what it sees (``cfg.perception``). A choice is correct
    when the candidate the robot chose (identified by the cell's tracker) truly suits the
    trial: the skill's shape, longer than the design's ``L``, shorter than ``L_max``,
    narrower than the channel."""
    rng = np.random.default_rng(cfg.seed * 1000 + (0 if kind == "no_tool" else 500) + i)
    skill = SKILLS[i % 4]
    o, g, w_c, need_true, L_hand_true = _placement(rng, skill, kind == "tool", cfg)
    L, L_max = need_true.length_shortfall_m, need_true.max_length_m  # eq 8 for the tool-holding hand
    tools = random_tool_set(rng, skill, max(L, 0.05), cfg.candidates_per_set, L_max) if kind == "tool" else []
    poses = present(rng, tools)
    cloud_seed = int(rng.integers(2**31))
    cell = _cell(tools, poses, o, g, w_c, cfg, video)
    seen = seen_task(cell, skill, (o, g, w_c, need_true, L_hand_true), tools, poses, cloud_seed, cfg.perception,
                     lambda *a, **k: need_for(*a, cfg=cfg, **k))
    need = seen.need
    sel = select_tool(need, seen.clouds) if need is not None and need.needed else None
    ids = cloud_identities(cell, seen.clouds)
    chosen = tools[ids[sel.chosen]] if sel is not None and sel.chosen is not None and ids[sel.chosen] is not None else None
    correct = (need is not None and not need.needed) if kind == "no_tool" else bool(
        need is not None and need.needed and chosen is not None and chosen.shape == SHAPE_FOR_SKILL[skill]
        and chosen.shaft_length_m > L and (L_max is None or chosen.shaft_length_m < L_max)
        and (w_c is None or chosen.shaft_width_m < w_c)
    )
    scored = [(tools[j], c) for j, c in zip(ids, sel.candidates) if j is not None] if sel else []
    row = dict(kind=kind, trial=i, skill=skill, needed=bool(need is not None and need.needed),
               L_hand_m=round(seen.L_hand_m, 4), L_m=round(need.length_shortfall_m if need else L, 4),
               L_max_m=round(L_max, 4) if L_max is not None else "", delta_min_m=round(need.delta_min_m, 4) if need else "",
               channel_w_m=round(w_c, 3) if w_c else "",
               chosen=(chosen.name if chosen else (sel.reason if sel else ("not_seen" if need is None else "no_tool_needed"))),
               chosen_shape=chosen.shape if chosen else "", correct=correct,
               scores=" ".join(f"{t.name}:{t.shape}:{c.d:.2f}" for t, c in scored), **seen.fields)
    extra = dict(o=o, g=g, w_c=w_c, skill=skill, kind=kind, scores=[(t.shape == SHAPE_FOR_SKILL[skill], c.d) for t, c in scored])
    if cfg.execute:
        res = _execute(cell, need, sel, seen.targets, cfg.seed * 1000 + i, skill)
        row.update(outcome=res.outcome, success=res.success, final_dist_m=round(res.final_distance_m, 4), ik_ok=res.ik_ok,
                   eq10_err_mm=round(res.tool_tip_error_m * 1000, 2) if np.isfinite(res.tool_tip_error_m) else "",
                   wall_ticks=res.wall_contact_ticks, sim_s=round(res.duration_s, 1),
                   calib_res_mm=round(res.calib_residual_m * 1000, 2) if np.isfinite(res.calib_residual_m) else "",
                   ik_failures="; ".join(res.ik_failures[:3]))
        extra.update(path=res.object_path, frames=cell.frames)
    cell.close()
    return row, extra


def _execute(cell: ToolUseCell, need: ToolNeed | None, sel, targets, seed: int, skill: str):
    """Do the trial in the cell; a task the robot did not see is left alone."""
    if need is None:
        unseen = Selection("not_seen", "the task was not seen", None)
        return execute(cell, ToolNeed(skill, True, 0.0, None, 0.0), unseen, _ik(), ExecutorConfig(seed=seed))
    return execute(cell, need, sel, _ik(), ExecutorConfig(seed=seed), targets)


def run_bad_inputs(cfg: ToolUseStudyConfig) -> list[dict]:
    """No candidate, all unsuitable, unreachable even with the longest tool: the reason, and
    that the object did not move."""
    rng = np.random.default_rng(cfg.seed * 1000 + 900)
    o, g, w_c, need, _ = _placement(rng, "pull_back", True, cfg)
    L = need.length_shortfall_m
    cases = {
        "no_candidate": [],
        "all_unsuitable": [stick("stick", L + 0.15), u_pusher("u", L + 0.15), l_hook("rake_short", max(L - 0.08, 0.08)), plate("plate")],
        "unreachable_with_longest_tool": [l_hook("rake", 0.30), stick("stick", 0.32), plate("plate")],
    }
    rows = []
    for name, tools in cases.items():
        n = need if name != "unreachable_with_longest_tool" else ToolNeed(need.skill, True, max(L, 0.6), None, max(L, 0.6))
        poses = present(rng, tools)
        cell = _cell(tools, poses, o, g, w_c, cfg)
        targets = None
        clouds = PresentedClouds(tools, poses, 1).clouds() if tools else []
        if cfg.perception == "camera":
            view, _ = observe_task(cell)
            clouds, targets = list(view.candidates), TaskTargets(view.p_world_object, view.p_goal_xy)
        sel = select_tool(n, clouds)
        res = execute(cell, n, sel, _ik(), ExecutorConfig(), targets)
        rows.append(dict(case=name, reason=sel.reason, message=sel.message, object_moved_m=res.object_moved_m, robot_moved=res.moved_robot))
        cell.close()
    return rows


#: The CSV writer of the studies (kept under its old name).
_write_csv = scaffold.write_csv


def _choice_summary(nt: list[dict], tt: list[dict], match_d: list[float], other_d: list[float], eps: float) -> dict:
    """The need test's and the choice's rates over the no-tool (``nt``) and tool (``tt``)
    trials that ran, and the eq 1 scores of matching and non-matching shapes against 1 - eps."""
    thr = 1.0 - eps
    return dict(
        no_tool_never_asked=float(np.mean([not r["needed"] for r in nt])) if nt else float("nan"),
        tool_needed_detected=float(np.mean([r["needed"] for r in tt])) if tt else float("nan"),
        tool_choice_correct=float(np.mean([r["correct"] for r in tt])) if tt else float("nan"),
        epsilon=eps,
        matching_d_median=float(np.median(match_d)) if match_d else float("nan"),
        matching_d_min=float(np.min(match_d)) if match_d else float("nan"),
        nonmatching_d_median=float(np.median(other_d)) if other_d else float("nan"),
        nonmatching_d_max=float(np.max(other_d)) if other_d else float("nan"),
        margin_matching_above_threshold=float(np.min(match_d) - thr) if match_d else float("nan"),
        margin_nonmatching_below_threshold=float(thr - np.max(other_d)) if other_d else float("nan"),
        nonmatching_above_threshold_fraction=float(np.mean(np.array(other_d) > thr)) if other_d else float("nan"),
    )


def _execution_summary(nt: list[dict], tt: list[dict], bad: list[dict]) -> dict:
    """Success rates and final distances [m] of the executed trials, eq 10's error [mm], and
    whether every bad input left the object and the robot still."""
    # Eq 10's error only where the arm reached its via-points (elsewhere the hand was
    # not where the map was evaluated and the number says nothing about eq 10).
    eq10 = [r["eq10_err_mm"] for r in tt if r["eq10_err_mm"] != "" and r["ik_ok"]]
    return dict(
        no_tool_success=float(np.mean([r["success"] for r in nt])) if nt else float("nan"),
        tool_success=float(np.mean([r["success"] for r in tt])) if tt else float("nan"),
        no_tool_final_dist_median_m=float(np.median([r["final_dist_m"] for r in nt])) if nt else float("nan"),
        tool_final_dist_median_m=float(np.median([r["final_dist_m"] for r in tt])) if tt else float("nan"),
        eq10_err_max_mm=float(np.nanmax(eq10 or [np.nan])),
        eq10_err_median_mm=float(np.nanmedian(eq10 or [np.nan])),
        eq10_trials_reached=int(sum(1 for r in tt if r["eq10_err_mm"] != "" and r["ik_ok"])),
        bad_inputs_all_still=bool(all(b["object_moved_m"] < 1e-3 and not b["robot_moved"] for b in bad)),
    )


#: The trial that runs the bad-input cases (:func:`run_bad_inputs`) after the seeded ones.
BAD_INPUTS_TRIAL = {"kind": "bad_inputs", "trial": 0, "skill": "pull_back"}
#: Columns of a row kept out of ``trials.csv`` and ``table.md``.
_NOT_TABLED = ("traceback", "plot", "wall_s")


def _plot_data(extra: dict) -> dict:
    """What the figures need of one trial (:func:`run_trial`'s extras) as JSON-able data."""
    out = {"o": np.asarray(extra["o"], float).tolist(), "g": np.asarray(extra["g"], float).tolist(),
           "w_c": None if extra["w_c"] is None else float(extra["w_c"]),
           "scores": [[bool(m), float(d)] for m, d in extra["scores"]]}
    if "path" in extra:
        out["path"] = np.asarray(extra["path"], float).tolist()
    return out


class ToolUseStudy(scaffold.Study):
    """The tool-use study on the study scaffold: the no-tool trials, the tool trials, then
    one trial of the bad-input cases. A seeded trial's row is :func:`run_trial`'s with
    ``status`` "ok" and what the figures need under ``plot``; a trial that did not run is
    its kind, number and skill with ``status`` ``not_run_setup`` / ``not_run_error``.
    Besides the scaffold's files it writes ``trials.csv``, ``bad_inputs.json``,
    ``scores.png`` and ``paths.png``."""

    name = "tool-use"
    config_type = ToolUseStudyConfig

    def trials(self, config: ToolUseStudyConfig) -> list[dict]:
        plan = [("no_tool", i) for i in range(config.n_no_tool)] + [("tool", i) for i in range(config.n_tool_sets)]
        seeded = [{"kind": kind, "trial": i, "skill": SKILLS[i % 4]} for kind, i in plan]
        return seeded + ([dict(BAD_INPUTS_TRIAL)] if config.execute else [])

    def run_trial(self, config: ToolUseStudyConfig, trial: dict) -> dict:
        t0 = time.time()
        if trial["kind"] == BAD_INPUTS_TRIAL["kind"]:
            return {**trial, "status": "ok", "bad_inputs": run_bad_inputs(config), "wall_s": time.time() - t0}
        row, extra = run_trial(trial["kind"], trial["trial"], config)
        return {**row, "status": "ok", "plot": _plot_data(extra), "wall_s": time.time() - t0}

    def summarise(self, config: ToolUseStudyConfig, rows: list[dict]) -> dict:
        seeded = [r for r in rows if r["kind"] != BAD_INPUTS_TRIAL["kind"]]
        bad = next((r.get("bad_inputs", []) for r in rows if r["kind"] == BAD_INPUTS_TRIAL["kind"]), [])
        ran = [r for r in seeded if r["status"] == "ok"]
        failed = [r for r in rows if r["status"] != "ok"]
        scores = [sc for r in ran for sc in r["plot"]["scores"]]
        nt = [r for r in ran if r["kind"] == "no_tool"]
        tt = [r for r in ran if r["kind"] == "tool"]
        summary = _choice_summary(nt, tt, [d for m, d in scores if m], [d for m, d in scores if not m],
                                  OPDConfig().epsilon)
        summary.update(runtime_s=round(sum(float(r.get("wall_s", 0.0)) for r in rows), 1), trials_run=len(ran),
                       trials_not_run=len(failed), not_run=[f"{r['kind']} {r['trial']}: {r['reason']}" for r in failed])
        if config.execute:
            summary.update(_execution_summary(nt, tt, bad))
        return {"summary": summary, "trials": [{k: v for k, v in r.items() if k not in _NOT_TABLED} for r in seeded],
                "bad_inputs": bad}

    def table(self, summary: dict) -> str:
        return _table_text(summary["trials"], summary["summary"], summary["bad_inputs"])

    def plots(self, rows: list[dict], summary: dict, out_dir: Path, *, config=None) -> list[Path]:
        _write_csv(out_dir / "trials.csv", summary["trials"])
        (out_dir / "bad_inputs.json").write_text(json.dumps(summary["bad_inputs"], indent=2))
        extras = [{**r["plot"], "skill": r["skill"], "kind": r["kind"]} for r in rows if "plot" in r]
        for e in extras:
            e.update({k: np.asarray(e[k]) for k in ("o", "g", "path") if k in e})
        match_d = [d for e in extras for m, d in e["scores"] if m]
        other_d = [d for e in extras for m, d in e["scores"] if not m]
        _plots(out_dir, match_d, other_d, 1.0 - OPDConfig().epsilon, extras)
        return [out_dir / n for n in ("trials.csv", "bad_inputs.json", "scores.png", "paths.png")]

    def config_document(self, config: ToolUseStudyConfig) -> dict:
        return {"study": config, "opd": OPDConfig(), "executor": ExecutorConfig()}

    def label(self, trial: dict, row: dict) -> str:
        what = f"{trial['kind']} {trial['trial']}"
        if row["status"] != "ok":
            return f"{what}: NOT RUN ({row['reason']})"
        if trial["kind"] == BAD_INPUTS_TRIAL["kind"]:
            return "bad inputs: " + ", ".join(f"{b['case']} {b['reason']}" for b in row["bad_inputs"])
        return (f"{what}: {row['skill']} needed={row['needed']} L={row['L_m']:.3f} chosen={row['chosen']} "
                f"correct={row['correct']}" + (f" dist={row['final_dist_m'] * 100:.1f}cm success={row['success']}"
                                                if "final_dist_m" in row else ""))


#: The tool-use study (``handover study tool-use``).
STUDY = ToolUseStudy()


def run_study(cfg: ToolUseStudyConfig, out_dir: Path, progress: Callable[[str], None] = print) -> dict:
    """Run the trials through :func:`robot_handover.eval.study.run_study` (rows.jsonl,
    resume, ``table.md``, ``results.json``, ``config.json``) and write ``trials.csv``,
    ``scores.png``, ``paths.png``, ``bad_inputs.json``; ``progress`` gets one line per
    trial. Returns the summary."""
    res = scaffold.run_study(STUDY, cfg, out_dir, lambda done, total, label: progress(f"[{done}/{total}] {label}"))
    return res["summary"]


def _table_text(rows: list[dict], summary: dict, bad: list[dict]) -> str:
    present = {k for r in rows for k in r}
    keys = [k for k in ("kind", "trial", "skill", "status", "needed", "L_hand_m", "L_m", "delta_min_m", "channel_w_m", "chosen",
                        "chosen_shape", "correct", "success", "final_dist_m", "eq10_err_mm", "wall_ticks", "scores", "reason")
            if k in present]
    lines = ["# Tool use study (paper 004)", "", "| " + " | ".join(keys) + " |", "|" + "---|" * len(keys)]
    lines += ["| " + " | ".join(str(r.get(k, "")) for k in keys) + " |" for r in rows]
    lines += ["", "## Bad input", "", "| case | reason | object moved [mm] | robot moved | message |", "|---|---|---|---|---|"]
    lines += [f"| {b['case']} | {b['reason']} | {b['object_moved_m'] * 1000:.2f} | {b['robot_moved']} | {b['message']} |" for b in bad]
    lines += ["", "## Summary", "", "```", json.dumps(summary, indent=2), "```"]
    return "\n".join(lines) + "\n"


def _plots(out_dir: Path, match_d, other_d, thr, extras) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 3.5))
    bins = np.linspace(-0.2, 1.0, 49)
    ax.hist(other_d, bins=bins, alpha=0.6, label=f"non-matching shape (n={len(other_d)})")
    ax.hist(match_d, bins=bins, alpha=0.6, label=f"matching shape (n={len(match_d)})")
    ax.axvline(thr, color="k", ls="--", label=f"1 - eps = {thr:.2f}")
    ax.set_xlabel("d (eq 1)")
    ax.set_ylabel("candidates")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out_dir / "scores.png", dpi=120)
    plt.close(fig)
    fig, axes = plt.subplots(1, 4, figsize=(16, 5), sharey=True)
    for ax, skill in zip(axes, SKILLS):
        for e in extras:
            if e["skill"] != skill or "path" not in e:
                continue
            P = e["path"]
            col = "tab:blue" if e["kind"] == "tool" else "k"
            ax.plot(P[:, 1], P[:, 0], color=col, lw=1)
            ax.add_patch(plt.Circle((e["o"][1], e["o"][0]), 0.03, color="gold", alpha=0.6))
            ax.add_patch(plt.Circle((e["g"][1], e["g"][0]), 0.025, color="grey", alpha=0.6))
            if e["w_c"] is not None:
                mx = float(e["o"][0] + 0.06)
                for sgn in (-1, 1):
                    y = e["g"][1] + sgn * (e["w_c"] / 2 + 0.05)
                    ax.add_patch(plt.Rectangle((y - 0.05, mx), 0.10, 0.30, color="orange", alpha=0.25))
        ax.set_title(f"{skill} (black: no tool, blue: tool)")
        ax.set_xlabel("y [m]")
        ax.invert_xaxis()
        ax.set_aspect("equal")
    axes[0].set_ylabel("x [m]")
    fig.tight_layout()
    fig.savefig(out_dir / "paths.png", dpi=110)
    plt.close(fig)

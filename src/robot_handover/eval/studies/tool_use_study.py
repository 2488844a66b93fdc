"""Tool recognition without tool learning (paper 004): the need test, the choice and the scores.

For each seeded trial: a skill, an object-goal placement inside (no-tool trial) or beyond
(tool trial) the hand's constraints, the cascaded search of eq 6 on the robot's IK, and
for tool trials a seeded candidate set mixing suitable, too-short and wrong-shape
objects, from which :func:`select_tool` chooses. Writes a CSV table, the resolved
configuration (JSON) and a PNG of the eq 1 score distributions (matching vs
non-matching shape). The physical execution of the skills is not part of this study.
"""

from __future__ import annotations

import csv
import json
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from robot_handover.geometry.transforms import R_from_axis_angle, make_T
from robot_handover.planning.tool_use.hand_feature import HAND_SKILLS, hand_feature
from robot_handover.planning.tool_use.opd import OPDConfig
from robot_handover.planning.tool_use.reach import cascaded_reach, channel_width_test
from robot_handover.planning.tool_use.selection import ToolNeed, select_tool
from robot_handover.planning.tool_use.skills import PUSH_DIRECTION, SkillConfig, contact_offset, skill_path
from robot_handover.sim.tool_use.clouds import PresentedClouds
from robot_handover.sim.tool_use.kinematics import Q_SEEDS, reach_ik
from robot_handover.sim.tool_use.tools import SHAPE_FOR_SKILL, random_tool_set

SKILLS = ("pull_back", "push_forward", "push_sideways", "channel")


@dataclass(frozen=True)
class ToolUseStudyConfig:
    """Study settings.

    Attributes:
        n_tool_sets: seeded tool trials (each with its own candidate set); the issue asks >= 20.
        n_no_tool: seeded no-tool trials.
        seed: base seed.
        r_obj_m: object radius [m] (paper: 4 cm; 3 cm here so it fits the open 2F-85's 85 mm).
        task_height_m: TCP height during the task [m] (clears the table by the gripper's half size).
        channel_clearance_m: clearance kept from each channel wall [m].
        candidates_per_set: objects presented per tool trial.
    """

    n_tool_sets: int = 24
    n_no_tool: int = 20
    seed: int = 0
    r_obj_m: float = 0.03
    task_height_m: float = 0.07
    channel_clearance_m: float = 0.01
    candidates_per_set: int = 6


def _placement(rng: np.random.Generator, skill: str, far: bool) -> tuple[np.ndarray, np.ndarray, float | None]:
    """Object, goal (3,) [m] and channel width (Task B) for a trial."""
    if skill == "pull_back":
        o = np.array([rng.uniform(1.15, 1.35) if far else rng.uniform(0.6, 0.75), rng.uniform(-0.15, 0.15), 0.0])
        g = o + [-rng.uniform(0.15, 0.3), 0, 0]
    elif skill == "push_forward":
        o = np.array([rng.uniform(0.95, 1.05) if far else rng.uniform(0.45, 0.6), rng.uniform(-0.15, 0.15), 0.0])
        g = o + [rng.uniform(0.15, 0.3), 0, 0]
    elif skill == "push_sideways":
        o = np.array([rng.uniform(1.15, 1.3) if far else rng.uniform(0.5, 0.7), rng.uniform(-0.2, 0.0), 0.0])
        g = o + [0, rng.uniform(0.12, 0.25), 0]
    else:
        o = np.array([rng.uniform(0.45, 0.6), rng.uniform(-0.1, 0.1), 0.0])
        g = o + [rng.uniform(0.2, 0.3), 0, 0]
        return o, g, (rng.uniform(0.045, 0.07) if far else rng.uniform(0.12, 0.16))
    return o, g, None


def need_for(skill: str, o: np.ndarray, g: np.ndarray, w_c: float | None, cfg: ToolUseStudyConfig) -> tuple[ToolNeed, float]:
    """Eq 6 for the skill's path (and eq 9 for a channel); returns the need and L [m]."""
    hf = hand_feature(skill)
    o_c = hf.mask_origin
    ij = np.argwhere(hf.mask)
    pts = o_c + (ij + 0.5) * OPDConfig().cell_m
    n = np.array(PUSH_DIRECTION[skill])
    face = contact_offset(pts, n, cfg.r_obj_m)
    path = skill_path(skill, o, g, cfg.r_obj_m, face, cfg.task_height_m, SkillConfig())
    reach = cascaded_reach(reach_ik(), path.points[1:-1], HAND_SKILLS[skill].R_S_tcp, list(Q_SEEDS))
    if skill == "channel" and w_c is not None:
        mouth_x = o[0] + cfg.r_obj_m + 0.02  # the channel starts just past the object
        depth = float(path.points[-3][0] + face - mouth_x)
        ch = channel_width_test(hf.width_m, w_c, cfg.channel_clearance_m, depth)
        L = max(reach.shortfall_m, ch.depth_shortfall_m)
        return ToolNeed(skill, (not ch.fits) or reach.shortfall_m > 0, L, w_c, ch.delta_min_m if not ch.fits else reach.delta_min_m), L
    return ToolNeed(skill, reach.shortfall_m > 0, reach.shortfall_m, None, reach.delta_min_m), reach.shortfall_m


def run_study(cfg: ToolUseStudyConfig, out_dir: Path, progress: Callable[[str], None] = print) -> dict:
    """Run the trials; write ``trials.csv``, ``config.json``, ``scores.png``; return the summary."""
    out_dir.mkdir(parents=True, exist_ok=True)
    rows: list[dict] = []
    match_d: list[float] = []
    other_d: list[float] = []
    eps = OPDConfig().epsilon
    for i in range(cfg.n_no_tool):
        rng = np.random.default_rng(cfg.seed * 1000 + i)
        skill = SKILLS[i % 4]
        o, g, w_c = _placement(rng, skill, far=False)
        need, L = need_for(skill, o, g, w_c, cfg)
        rows.append(dict(kind="no_tool", trial=i, skill=skill, needed=need.needed, L_m=round(L, 4), delta_min_m=round(need.delta_min_m, 4),
                         chosen="", chosen_shape="", correct=not need.needed, scores=""))
        progress(f"no-tool {i + 1}/{cfg.n_no_tool}: {skill} needed={need.needed}")
    for i in range(cfg.n_tool_sets):
        rng = np.random.default_rng(cfg.seed * 1000 + 500 + i)
        skill = SKILLS[i % 4]
        o, g, w_c = _placement(rng, skill, far=True)
        need, L = need_for(skill, o, g, w_c, cfg)
        tools = random_tool_set(rng, skill, max(L, 0.05), cfg.candidates_per_set)
        poses = [make_T(R_from_axis_angle([0, 0, 1], rng.uniform(-0.4, 0.4)), [0.35, 0.45, 0.0]) for _ in tools]
        sel = select_tool(need, PresentedClouds(tools, poses, int(rng.integers(2**31))).clouds())
        for t, c in zip(tools, sel.candidates):
            (match_d if t.shape == SHAPE_FOR_SKILL[skill] else other_d).append(c.d)
        chosen = tools[sel.chosen] if sel.chosen is not None else None
        correct = bool(
            need.needed and chosen is not None and chosen.shape == SHAPE_FOR_SKILL[skill] and chosen.shaft_length_m > L
            and (w_c is None or chosen.shaft_width_m < w_c)
        )
        rows.append(dict(kind="tool", trial=i, skill=skill, needed=need.needed, L_m=round(L, 4), delta_min_m=round(need.delta_min_m, 4),
                         chosen=chosen.name if chosen else sel.reason, chosen_shape=chosen.shape if chosen else "", correct=correct,
                         scores=" ".join(f"{t.name}:{t.shape}:{c.d:.2f}" for t, c in zip(tools, sel.candidates))))
        progress(f"tool {i + 1}/{cfg.n_tool_sets}: {skill} L={L:.3f} -> {rows[-1]['chosen']} correct={correct}")
    with open(out_dir / "trials.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    thr = 1.0 - eps
    summary = dict(
        no_tool_never_asked=float(np.mean([not r["needed"] for r in rows if r["kind"] == "no_tool"])),
        tool_needed_detected=float(np.mean([r["needed"] for r in rows if r["kind"] == "tool"])),
        tool_choice_correct=float(np.mean([r["correct"] for r in rows if r["kind"] == "tool"])),
        epsilon=eps,
        matching_d_median=float(np.median(match_d)), matching_d_min=float(np.min(match_d)),
        nonmatching_d_median=float(np.median(other_d)), nonmatching_d_max=float(np.max(other_d)),
        margin_matching_above_threshold=float(np.min(match_d) - thr),
        margin_nonmatching_below_threshold=float(thr - np.max(other_d)),
        nonmatching_above_threshold_fraction=float(np.mean(np.array(other_d) > thr)),
    )
    (out_dir / "config.json").write_text(json.dumps(dict(study=asdict(cfg), opd=asdict(OPDConfig()), summary=summary), indent=2))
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
    return summary

"""Benchmark and study of the tool-use skills (paper 000 §II-C / Exp. I-II).

Learns the five skills from 20 MuJoCo demonstrations each (paper 000: "twenty
demonstrations per tool in simulation"), then measures:

* learning time per task (median of ``--repeats`` runs of ``learn_skill`` on the same
  20 demonstrations; the simulation itself is not counted) - target <= 5 s;
* the start-orientation error of each learned skill against its demonstrations (angle
  modulo the contact-pose symmetry) - target median <= 5 deg;
* for each (task, novel tool) pair of the paper's test set (novel spoon: stir, push,
  cut; novel screwdriver: push, knock, screw - 000 Exp. I) and of the Workshop Tools,
  the fraction of transferred contact points on the ground-truth part (procedural
  tools: their part roles; Workshop tools: the dataset's point labels) - target >= 90 %;
  and the transfer time (median of ``--repeats``) - target <= 1 s;
* level III: the screw skill on a screw in the table and in a wall: angle between the
  start orientations - target 90 +- 5 deg.

Ground truth per pair (the part a person uses; ``role`` of the tools layer):
typical uses name the working end ("functional"); the screwdriver's improvised uses
(push, knock: level II) name its handle, the wide, blunt end a person pushes or knocks
with. For Workshop tools two columns: the dataset's point labels (the issue's ground
truth) and the loader's mesh parts (its documented rule table, nearest part per point);
they differ where the dataset's labels do not separate a handle from a working end (the
adjustable wrench: one label covers the handle and the fixed jaw, 51 % agreement).

Also reported: trajectory segments per task (after the key points are chosen on low-passed
poses and similar consecutive segments merged), and both alignment scores per pair.

    .venv/bin/python bench/bench_skills.py [--demos 20] [--repeats 5] [--out bench_skills.json]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import time
from pathlib import Path

import numpy as np

from robot_handover.geometry.transforms import angle_between_rotations, make_T
from robot_handover.sim.demonstrations import DemoConfig, record_demonstrations
from robot_handover.sim.demonstrations.scenes import TABLE_TOP_Z_M
from robot_handover.skills.learn import learn_skill, start_orientation_errors
from robot_handover.skills.substitution import substitute
from robot_handover.skills.tasks import TASKS
from robot_handover.skills.usage import skill_for
from robot_handover.tools.registry import get_tool

WORKSHOP = Path(
    os.environ.get("HANDOVER_WORKSHOP_TOOLS", Path(__file__).resolve().parents[1] / ".." / "shared" / "datasets" / "workshop-tools")
)

#: (task, novel tool, ground-truth role, set)
PAIRS = [
    ("stir", "metal_spoon", "functional", "000 Exp. I"),
    ("push", "metal_spoon", "functional", "000 Exp. I"),
    ("cut", "metal_spoon", "functional", "000 Exp. I"),
    ("push", "stubby_screwdriver", "handle", "000 Exp. I"),
    ("knock", "stubby_screwdriver", "handle", "000 Exp. I"),
    ("screw", "stubby_screwdriver", "functional", "000 Exp. I"),
    ("knock", "workshop:hammer", "functional", "Workshop"),
    ("screw", "workshop:screwdriver", "functional", "Workshop"),
    ("cut", "workshop:hacksaw", "functional", "Workshop"),
    ("push", "workshop:ruler", "functional", "Workshop"),
    ("push", "workshop:adjustable-wrench", "functional", "Workshop"),
]


def _median_time(fn, repeats: int) -> tuple[float, object]:
    ts, out = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        ts.append(time.perf_counter() - t0)
    return statistics.median(ts), out


def run(n_demos: int, repeats: int, seed: int) -> dict:
    skills, learn_rows = {}, []
    for task, spec in TASKS.items():
        tool = get_tool(spec.source_tool)
        demos = record_demonstrations(task, tool, DemoConfig(n_demos=n_demos, seed=seed))
        dt, skill = _median_time(lambda: learn_skill(demos, tool), repeats)
        err = np.rad2deg(start_orientation_errors(skill, demos))
        skills[task] = skill
        learn_rows.append({
            "task": task, "source_tool": tool.name, "n_demos": n_demos,
            "category": skill.task_type.category, "goal_frame": skill.task_type.goal_frame,
            "contact_pose_class": skill.contact_pose_class.kind,
            "class_angles_deg": np.round(np.rad2deg(skill.contact_pose_class.angles_rad), 1).tolist(),
            "start_err_median_deg": float(np.median(err)), "start_err_max_deg": float(np.max(err)),
            "learn_time_median_s": dt, "segments": len(skill.trajectory),
            "segment_groups": len({s.group for s in skill.trajectory}),
        })
        print(f"learn {task:6s} {tool.name:12s} {skill.task_type.category:21s} {skill.task_type.goal_frame:12s} "
              f"{skill.contact_pose_class.kind:10s} start err median {np.median(err):.2f} deg (max {np.max(err):.2f}) "
              f"learn {dt:.3f} s, {len(skill.trajectory)} segments "
              f"({'/'.join(str(sum(g.phase == ph for g in skill.trajectory)) for ph in ('approach', 'effective', 'withdrawal'))}) "
              f"in {len({g.group for g in skill.trajectory})} groups")

    pair_rows = []
    for task, tool_name, role, which in PAIRS:
        if tool_name.startswith("workshop:"):
            folder = WORKSHOP / tool_name.split(":", 1)[1]
            if not folder.is_dir():
                print(f"skip {task} {tool_name}: Workshop Tools data set not found at {WORKSHOP}")
                continue
            from robot_handover.tools.loaders import load_workshop_cloud

            tool = get_tool(tool_name)
            wc = load_workshop_cloud(folder, tool)
            names = [p.name for p in tool.parts]
            gt = np.array([names.index(wc.label_to_part[int(lab)]) for lab in wc.labels])
            gt_parts = wc.point_part
            roles = tuple(p.role for p in tool.parts)
            dt, sub = _median_time(
                lambda: substitute(skills[task], points_tool=wc.points_m, part_index=wc.point_part, part_roles=roles, tool_name=tool_name),
                repeats,
            )
            gt_src = "dataset labels"
        else:
            tool = get_tool(tool_name)
            dt, sub = _median_time(lambda: substitute(skills[task], tool), repeats)
            gt = sub.novel_part_index
            gt_parts = gt
            gt_src = "procedural parts"
        part_names = np.asarray([p.name for p in tool.parts])[gt[sub.contact_indices]]
        part_roles = np.asarray([p.role for p in tool.parts])[gt[sub.contact_indices]]
        frac = float(np.mean(part_roles == role))
        frac_parts = float(np.mean(np.asarray([p.role for p in tool.parts])[gt_parts[sub.contact_indices]] == role))
        u, c = np.unique(part_names, return_counts=True)
        pair_rows.append({
            "task": task, "tool": tool_name, "set": which, "ground_truth_role": role, "ground_truth_from": gt_src,
            "fraction_on_part": frac, "fraction_on_part_mesh_parts": frac_parts, "contact_points": int(len(sub.contact_indices)),
            "points_per_part": {str(k): int(v) for k, v in zip(u, c)},
            "alignment": sub.alignment, "fitness": sub.fitness, "scores": sub.scores,
            "reliable": sub.reliable, "reason": sub.reason, "contact_patches": sub.contact_patches,
            "transfer_time_median_s": dt,
        })
        sc = " ".join(f"{k} {v:.3f}" for k, v in sub.scores.items())
        print(f"pair  {task:6s} {tool_name:28s} on {role:10s} {100 * frac:5.1f} % (mesh parts {100 * frac_parts:5.1f} %)  "
              f"{sub.alignment:6s} fitness {sub.fitness:.3f} [{sc}] "
              f"{'reliable' if sub.reliable else 'UNRELIABLE ' + sub.reason}  {dict(zip(u.tolist(), c.tolist()))}  {dt:.3f} s")

    R_wall = np.column_stack([[0, 0, 1.0], [0, 1.0, 0], [-1.0, 0, 0]])
    level3 = {}
    for tool_name in ("screwdriver", "stubby_screwdriver"):
        tool = get_tool(tool_name)
        a = skill_for("screw", tool, make_T(np.eye(3), [0.45, 0, TABLE_TOP_Z_M + 0.01]), skill=skills["screw"])
        b = skill_for("screw", tool, make_T(R_wall, [0.55, 0, TABLE_TOP_Z_M + 0.2]), skill=skills["screw"])
        ang = float(np.rad2deg(angle_between_rotations(a.R_world_tool_candidates[0], b.R_world_tool_candidates[0])))
        level3[tool_name] = ang
        print(f"level III screw table vs wall with {tool_name}: {ang:.2f} deg")

    lt = [r["learn_time_median_s"] for r in learn_rows]
    tt = [r["transfer_time_median_s"] for r in pair_rows]
    summary = {
        "learn_time_median_s": statistics.median(lt),
        "transfer_time_median_s": statistics.median(tt) if tt else None,
        "start_err_median_deg_per_task": {r["task"]: r["start_err_median_deg"] for r in learn_rows},
        "pairs_at_or_above_90pct": sum(r["fraction_on_part"] >= 0.9 for r in pair_rows),
        "pairs_at_or_above_90pct_mesh_parts": sum(r["fraction_on_part_mesh_parts"] >= 0.9 for r in pair_rows),
        "segments_per_task": {r["task"]: r["segments"] for r in learn_rows},
        "pairs": len(pair_rows),
        "level3_deg": level3,
    }
    print(json.dumps(summary, indent=1))
    return {"learn": learn_rows, "pairs": pair_rows, "level3_deg": level3, "summary": summary,
            "config": {"n_demos": n_demos, "repeats": repeats, "seed": seed}}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--demos", type=int, default=20)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", type=Path, default=None, help="write the results as JSON")
    a = ap.parse_args()
    res = run(a.demos, a.repeats, a.seed)
    if a.out:
        a.out.write_text(json.dumps(res, indent=1))


if __name__ == "__main__":
    main()

"""``handover skills``: learn tool-use skills from simulated demonstrations, show them,
transfer them to novel tools (paper 000 §II-C)."""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from robot_handover.cli.commands._inputs import positive_int, seed_value
from robot_handover.errors import ConfigError

if TYPE_CHECKING:
    from robot_handover.skills.substitution import Substitution
    from robot_handover.skills.types import TaskSkill
    from robot_handover.skills.usage import ToolUsage
    from robot_handover.tools.model import ToolModel

DESCRIPTION = """Tool-use skills (TRI-STAR, paper 000 §II-C).

  learn     record scripted demonstrations in MuJoCo with the task's source tool and
            learn the skill (task type, contact area, contact-pose class, screw-segment
            trajectory, start orientation of use); writes <out>.json + <out>.npz
  show      print a skill file (or list the skill store)
  transfer  map a skill onto a novel tool (local alignment of the functional parts when
            they match, else the global bounding-box alignment; see skills/substitution.py)

examples:
  handover skills learn screw                          20 demos, into the skill store
  handover skills learn --task stir --tool spoon --demos 20 --seed 0 --out stir.json
  handover skills learn --all                          all five tasks into the store
  handover skills show                                 list the skill store
  handover skills show stir.json
  handover skills transfer screw stubby_screwdriver    contact area + start orientation
  handover skills transfer --skill stir.json --tool metal_spoon --json
  handover skills transfer knock workshop:hammer --json
  handover skills transfer screw screwdriver --manip-pose "0.55 0 0.95 0.7071 0 -0.7071 0"
"""


def _learn(args: argparse.Namespace) -> int:
    from robot_handover.sim.demonstrations import DemoConfig, record_demonstrations
    from robot_handover.skills.io import save_skill
    from robot_handover.skills.learn import learn_skill, start_orientation_errors
    from robot_handover.skills.tasks import get_task, known_tasks
    from robot_handover.skills.usage import learned_skill_path
    from robot_handover.tools.registry import get_tool

    task = args.task_opt or args.task
    if args.all:
        tasks = known_tasks()
    elif task:
        tasks = [task]
    else:
        raise ConfigError("name a task (e.g. `handover skills learn screw`) or give --all")
    if args.out and len(tasks) > 1:
        raise ConfigError("--out names one file; with --all the skills go to the store (or use --out-dir)")
    for t in tasks:
        get_task(t)
    if args.demos < 1:
        raise ConfigError(f"--demos must be >= 1, got {args.demos}")
    if args.out:
        _check_skill_out(Path(args.out), args.overwrite)
    if args.out_dir and Path(args.out_dir).exists() and not Path(args.out_dir).is_dir():
        raise ConfigError(f"--out-dir {args.out_dir} is an existing file; expected a folder")
    for t in tasks:
        spec = get_task(t)
        tool = get_tool(args.tool or spec.source_tool)
        t0 = time.perf_counter()
        demos = record_demonstrations(t, tool, DemoConfig(n_demos=args.demos, seed=args.seed))
        t1 = time.perf_counter()
        skill = learn_skill(demos, tool)
        t2 = time.perf_counter()
        out = Path(args.out) if args.out else (Path(args.out_dir) / f"{t}.json" if args.out_dir else learned_skill_path(t))
        path = save_skill(skill, out)
        err = np.rad2deg(start_orientation_errors(skill, demos))
        print(
            f"{t}: {len(demos)} demos with {tool.name} ({t1 - t0:.1f} s sim), learned in {t2 - t1:.2f} s: "
            f"{skill.task_type.category} / goal in {skill.task_type.goal_frame} frame, "
            f"contact-pose class {skill.contact_pose_class.kind}, {len(skill.contact_area.indices)} contact points, "
            f"{len(skill.trajectory)} segments; start-orientation error median {np.median(err):.2f} deg -> {path}"
        )
    return 0


def _check_skill_out(path: Path, overwrite: bool) -> None:
    """``skills learn --out``: a ``.json`` (or suffix-less) file path whose folder can be
    made; an existing skill only with ``--overwrite``."""
    if path.suffix not in ("", ".json", ".npz"):
        raise ConfigError(f"--out {path}: a skill file is <name>.json (+ <name>.npz), got suffix {path.suffix!r}")
    jp = path.with_suffix(".json")
    if path.is_dir() or jp.is_dir():
        raise ConfigError(f"--out {path} is a folder; give a file such as {path / 'skill.json'} (or use --out-dir)")
    if (jp.exists() or jp.with_suffix(".npz").exists()) and not overwrite:
        raise ConfigError(f"--out {jp} exists; choose another name or pass --overwrite")
    for parent in jp.parents:
        if parent.exists():
            if not parent.is_dir():
                raise ConfigError(f"--out {path}: {parent} is a file, not a folder")
            break


def _show(args: argparse.Namespace) -> int:
    from robot_handover.skills.io import load_skill
    from robot_handover.skills.tasks import TASKS
    from robot_handover.skills.usage import learned_skill_path, skill_path, skills_dir

    if not args.file:
        print(f"skill store: {skills_dir()} (falls back to the skills shipped with the package)")
        for t in TASKS:
            p = skill_path(t)
            state = "learned" if p == learned_skill_path(t) and p.exists() else ("shipped" if p.exists() else "not learned")
            print(f"  {t:6s} {state:11s}  {p}")
        return 0
    p = Path(args.file)
    if not p.exists() and args.file in TASKS:
        p = skill_path(args.file)
    s = load_skill(p)
    c = s.contact_pose_class
    roles = np.asarray(s.source_part_roles)[s.source_part_index[s.contact_area.indices]]
    doc = {
        "task": s.task,
        "task_type": s.task_type.category,
        "goal_frame": s.task_type.goal_frame,
        "source_tool": s.source_tool,
        "n_demos": s.n_demos,
        "contact_points": int(len(s.contact_area.indices)),
        "contact_center_tool_m": np.round(s.contact_area.center_tool, 4).tolist(),
        "contact_roles": {r: int((roles == r).sum()) for r in np.unique(roles)},
        "contact_pose_class": {
            "kind": c.kind,
            "axis_goal": np.round(c.axis_goal, 4).tolist(),
            "angles_deg": np.round(np.rad2deg(c.angles_rad), 1).tolist(),
            "angle_range_deg": np.round(np.rad2deg(c.angle_range_rad), 1).tolist(),
        },
        "start_orientation_goal": np.round(s.R_goal_tool_start, 4).tolist(),
        "segments": [
            {"phase": g.phase, "group": g.group, "theta": round(g.theta, 4), "S": np.round(g.S, 3).tolist()}
            for g in s.trajectory
        ],
        "stats": s.stats,
    }
    print(json.dumps(doc, indent=1))
    return 0


def _transfer_skill(args: argparse.Namespace) -> TaskSkill:
    """The skill to transfer: ``--skill FILE`` or the stored skill of the positional TASK."""
    from robot_handover.skills.io import load_skill
    from robot_handover.skills.usage import load_task_skill

    if args.skill:
        return load_skill(args.skill)
    if args.task:
        return load_task_skill(args.task)
    raise ConfigError("name a task (positional TASK) or a skill file (--skill FILE)")


def _manip_pose(text: str | None) -> np.ndarray | None:
    """``--manip-pose 'x y z qw qx qy qz'`` as a pose (4, 4) [m]; None when not given."""
    from robot_handover.geometry.transforms import T_from_pos_quat

    if not text:
        return None
    try:
        v = [float(x) for x in text.replace(",", " ").split()]
    except ValueError:
        raise ConfigError(f"--manip-pose needs 7 numbers 'x y z qw qx qy qz', got {text!r}") from None
    if len(v) != 7 or not np.all(np.isfinite(v)) or np.linalg.norm(v[3:]) < 1e-9:
        raise ConfigError(f"--manip-pose needs 7 finite numbers 'x y z qw qx qy qz' (a non-zero quaternion), "
                          f"got {len(v)}: {text!r}")
    return T_from_pos_quat(v[:3], v[3:])


def _contact_roles(tool: ToolModel, sub: Substitution) -> dict[str, int]:
    """Transferred contact points per part role of the novel tool ({} when some point has no part)."""
    roles = np.asarray([p.role for p in tool.parts])
    if not (sub.novel_part_index >= 0).all():
        return {}
    return {str(r): int((roles[sub.novel_part_index[sub.contact_indices]] == r).sum()) for r in np.unique(roles)}


def _transfer_doc(skill: TaskSkill, tool_name: str, sub: Substitution, use: ToolUsage, on: dict[str, int], dt: float) -> dict:
    """The ``--json`` document of a transfer (``on``: contact points per role, ``dt``: its time [s])."""
    R_manip = skill.contact_pose_class.R_goal_tool_start @ sub.R_source_novel
    return {
        "task": skill.task,
        "source_tool": skill.source_tool,
        "tool": tool_name,
        "alignment": sub.alignment,
        "fitness": round(sub.fitness, 4),
        "scores": {k: round(v, 4) for k, v in sub.scores.items()},
        "reliable": sub.reliable,
        "unreliable_reason": sub.reason,
        "contact_patches": sub.contact_patches,
        "goal_frame": skill.task_type.goal_frame,
        "contact_points_tool": np.round(sub.contact_points_tool, 5).tolist(),
        "contact_center_tool": np.round(sub.contact_center_tool, 5).tolist(),
        "contact_points_per_role": on,
        "start_orientation_manipulandum": np.round(R_manip, 5).tolist(),
        "R_world_tool_candidates": np.round(use.R_world_tool_candidates, 5).tolist(),
        "mirror_twins": use.T_world_tool_twins is not None,
        "mirror_twin_reason": use.twin_reason,
        "transfer_time_s": round(dt, 3),
    }


def _transfer(args: argparse.Namespace) -> int:
    from robot_handover.skills.substitution import identity_substitution, substitute
    from robot_handover.skills.usage import is_source_tool, usage_from
    from robot_handover.tools.registry import get_tool

    tool_name = args.tool_opt or args.tool
    if not tool_name:
        raise ConfigError("name the novel tool (positional TOOL or --tool NAME|PATH)")
    skill = _transfer_skill(args)
    T_wm = _manip_pose(args.manip_pose)
    tool = get_tool(tool_name)
    t0 = time.perf_counter()
    sub = identity_substitution(skill) if is_source_tool(skill, tool) else substitute(skill, tool)
    dt = time.perf_counter() - t0
    use = usage_from(skill, sub, T_wm, tool=tool)
    on = _contact_roles(tool, sub)
    if args.json:
        print(json.dumps(_transfer_doc(skill, tool_name, sub, use, on, dt), indent=1))
    else:
        print(
            f"{skill.task}: {tool.name} for {skill.source_tool}: {sub.alignment} alignment, fitness {sub.fitness:.3f} "
            f"({'reliable' if sub.reliable else 'UNRELIABLE'}), {len(sub.contact_indices)} contact points {on}, "
            f"contact centre {np.round(sub.contact_center_tool, 4).tolist()} m, {len(use.symmetry_angles_rad)} start "
            f"orientation(s){' and their mirror twins' if use.T_world_tool_twins is not None else ''} "
            f"({use.twin_reason}); {dt:.2f} s"
        )
    return 0 if sub.reliable else 1


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``handover skills``."""
    p = subparsers.add_parser(
        "skills", help="learn, show and transfer tool-use skills", description=DESCRIPTION,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    sub = p.add_subparsers(dest="skills_command", metavar="ACTION")
    p.set_defaults(func=lambda a: (p.print_help(), 2)[1])

    lp = sub.add_parser(
        "learn", help="record demonstrations and learn a skill", description=DESCRIPTION,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    lp.add_argument("task", nargs="?", help="stir, push, cut, knock or screw")
    lp.add_argument("--task", dest="task_opt", help="same as the positional TASK")
    lp.add_argument("--tool", help="source tool (default: the task's training tool)")
    lp.add_argument("--demos", type=positive_int, default=20, help="demonstrations (default 20, paper 000)")
    lp.add_argument("--seed", type=seed_value, default=0, help="seed of every random choice (default 0)")
    lp.add_argument("--out", help="skill file (default: the user's skill store, $XDG_DATA_HOME/robot-handover/skills)")
    lp.add_argument("--overwrite", action="store_true", help="replace an existing --out skill file")
    lp.add_argument("--out-dir", help="folder for the skill files (with --all)")
    lp.add_argument("--all", action="store_true", help="learn all five tasks")
    lp.set_defaults(func=_learn)

    sp = sub.add_parser(
        "show", help="print a skill (or list the store)", description=DESCRIPTION,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    sp.add_argument("file", nargs="?", help="skill file or task name (default: list the store)")
    sp.set_defaults(func=_show)

    tp = sub.add_parser(
        "transfer", help="map a skill onto a novel tool", description=DESCRIPTION,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    tp.add_argument("task", nargs="?", help="task whose stored skill to use")
    tp.add_argument("tool", nargs="?", help="novel tool: library name, workshop:<tool>, folder or mesh path")
    tp.add_argument("--skill", help="skill file instead of the store's")
    tp.add_argument("--tool", dest="tool_opt", help="same as the positional TOOL")
    tp.add_argument("--manip-pose", help="manipulandum pose 'x y z qw qx qy qz' (default: identity)")
    tp.add_argument("--json", action="store_true", help="print JSON")
    tp.set_defaults(func=_transfer)

"""``handover plan``: one task-oriented handover plan, without running the cell."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

DESCRIPTION = """Plan how to grasp a tool lying on the table and how to present it to the receiver
for the task they will do next (paper 000 §II-D/E; safe: paper 001 §IV-D, §V-B), and print
the plan: level (I designated use, II improvised use, III the manipulandum's pose decides),
feasibility and the reason, the grasp (T_world_ee, p_tool_grasp), where the receiver will
hold the tool (p_tool_handle), the presentation (T_world_tool, T_world_ee, the handle's and
the functional part's directions in the world) and the in-hand adjustment the receiver
still needs to reach the start orientation of use.

--task designated (the default of the task-oriented strategies task and auto) is the
tool's designated task (000 level I: a screwdriver's screw, a knife's cut), resolved as
handover demo resolves it; the plan says which task it resolved to. A tool with no
designated task (a wrench, a chisel) needs --task.

The tool lies as the cell lays it down (its adjusted frame at (0.48, -0.22) m, yaw 90 deg)
unless --tool-pose is given; the receiver's palm rests at (0.50, 0.72, 0.92) m unless
--palm is given. A mesh without part labels (or any tool with --infer-parts) gets its
handle and functional part inferred from its shape, with a confidence; below 0.6 the
inference is refused with its reason unless --infer-parts confirms it. A mesh file is
read in metres unless --units says otherwise, and refused when its size is no hand
tool's; its mass comes from its repaired volume at 1000 kg/m^3 unless --mass is given."""

EPILOG = """examples:
  handover plan --tool stubby_screwdriver --task screw
  handover plan --tool screwdriver                           (the designated task: screw)
  handover plan --tool spoon --task designated --strategy auto
  handover plan --tool stubby_screwdriver --task screw --manipulandum-pose "0.95 0.45 0.95 0.7071 0 -0.7071 0" --json
  handover plan --tool knife --task cut --strategy auto
  handover plan --tool workshop:hammer --task knock --strategy safe --infer-parts
  handover plan --tool my_tool.stl --task push --tool-pose "0.5 -0.2 0.76 1 0 0 0"
  handover plan --tool scan_in_mm.stl --units mm --mass 0.3 --task push
  handover plan --tool spoon --task fly                      (unknown task: feasible false, exit 1)
  handover plan --tool wrench                                (no designated task: feasible false, exit 1)
"""


def _triple(text: str) -> tuple[float, float, float]:
    v = [float(s) for s in text.replace(",", " ").split()]
    if len(v) != 3:
        raise argparse.ArgumentTypeError(f"expected 'x y z' [m], got {text!r}")
    return (v[0], v[1], v[2])


def register(subparsers) -> None:
    p = subparsers.add_parser("plan", help="plan a task-oriented grasp and presentation (no simulation)",
                              description=DESCRIPTION, epilog=EPILOG,
                              formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--tool", required=True, metavar="NAME|PATH",
                   help="library name, workshop:<tool>, Workshop folder or mesh file")
    from robot_handover.planning.strategy_names import STRATEGIES, TASK_ORIENTED_STRATEGIES  # names only: fast

    p.add_argument("--task", default=None,
                   help="the receiver's next task (stir, push, cut, knock, screw, ...) or 'designated', the tool's "
                        f"designated task (default for --strategy {'|'.join(TASK_ORIENTED_STRATEGIES)}; none for the "
                        "others)")

    p.add_argument("--strategy", default="task", choices=STRATEGIES,
                   help="task (000), auto (task + hazard rule), safe (001), typical (000 Fig. 4 baseline)")
    p.add_argument("--manipulandum-pose", default=None, metavar='"x y z qw qx qy qz"',
                   help="pose of the manipulandum (level III), metres and a unit quaternion")
    p.add_argument("--tool-pose", default=None, metavar='"x y z qw qx qy qz"', help="pose of the tool on the table")
    p.add_argument("--palm", type=_triple, default=None, metavar='"x y z"', help="receiver's palm centre [m]")
    p.add_argument("--handover", type=_triple, default=None, metavar='"x y z"',
                   help="a configured handover location [m] (default: on the base-palm line, 001 §V-B)")
    p.add_argument("--infer-parts", action="store_true",
                   help="ignore part labels; infer the handle from the shape and accept a low-confidence inference")
    p.add_argument("--units", default=None, choices=("mm", "cm", "m"),
                   help="a mesh file's length unit (default: metres, refused when the size is no hand tool's)")
    p.add_argument("--mass", type=float, default=None, metavar="KG", help="the tool's known mass [kg]")
    p.add_argument("--json", action="store_true", help="print the plan as JSON")
    p.add_argument("--out", type=Path, default=None, help="also write the plan as JSON to this file")
    p.add_argument("--overwrite", action="store_true", help="replace an existing --out file")
    p.set_defaults(func=run_plan)


def _check_out_file(path: Path | None, overwrite: bool) -> None:
    """``--out``, checked before planning: a file path (not a folder, not under a file),
    an existing file only with ``--overwrite``."""
    from robot_handover.errors import ConfigError

    if path is None:
        return
    if path.is_dir():
        raise ConfigError(f"--out {path} is a folder; expected a file such as {path / 'plan.json'}")
    if path.exists() and not overwrite:
        raise ConfigError(f"--out {path} exists; choose another name or pass --overwrite")
    for parent in path.parents:
        if parent.exists():
            if not parent.is_dir():
                raise ConfigError(f"--out {path}: {parent} is a file, not a folder")
            break


def _task_asked(task: str | None, strategy: str) -> str | None:
    """``--task`` as given, else "designated" (the tool's designated task) for a strategy that
    cannot plan without a task (``TASK_ORIENTED_STRATEGIES``), else None."""
    from robot_handover.eval.plan_report import DESIGNATED
    from robot_handover.planning.strategy_names import TASK_ORIENTED_STRATEGIES

    if task is None and strategy in TASK_ORIENTED_STRATEGIES:
        return DESIGNATED
    return task


def run_plan(args) -> int:
    from robot_handover.eval.plan_report import NOMINAL_PALM_M, PlanRequest, format_report, plan_report, pose_from_text

    try:
        T_m = None if args.manipulandum_pose is None else pose_from_text(args.manipulandum_pose, "--manipulandum-pose")
        T_t = None if args.tool_pose is None else pose_from_text(args.tool_pose, "--tool-pose")
    except ValueError as e:
        print(f"handover plan: {e}", file=sys.stderr)
        return 2
    _check_out_file(args.out, args.overwrite)
    task = _task_asked(args.task, args.strategy)
    req = PlanRequest(tool=args.tool, task=task, strategy=args.strategy, T_world_manipulandum=T_m,
                      T_world_tool=T_t, p_world_palm=args.palm or NOMINAL_PALM_M, p_world_handover=args.handover,
                      infer_parts=args.infer_parts, units=args.units, mass_kg=args.mass)
    rep = plan_report(req)
    rep["request"] = {"tool": args.tool, "task": task, "strategy": args.strategy,
                      "manipulandum_pose": args.manipulandum_pose, "tool_pose": args.tool_pose,
                      "palm": list(req.p_world_palm), "handover": args.handover, "infer_parts": args.infer_parts}
    text = json.dumps(rep, indent=2, default=float)
    if args.out is not None:
        from robot_handover.eval.record import atomic_write_text

        args.out.parent.mkdir(parents=True, exist_ok=True)
        atomic_write_text(args.out, text + "\n")
    print(text if args.json else format_report(rep))
    return 0 if rep["feasible"] else 1

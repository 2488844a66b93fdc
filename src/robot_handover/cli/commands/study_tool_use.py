"""``handover study tool-use``: tool recognition and use without tool learning (paper 004)."""

from __future__ import annotations

from pathlib import Path

from robot_handover.cli.commands._inputs import positive_int, seed_value
from robot_handover.cli.commands._study_group import add_study_parser, run_registered
from robot_handover.errors import ConfigError

#: ``--perception`` values (the study's ``PERCEPTION_MODES``; listed here so that ``--help``
#: needs no study import).
PERCEPTION_CHOICES = ("camera", "truth")

DESCRIPTION = """Run the tool-use study: no-tool and tool trials of Tasks A and B over seeded
placements and seeded candidate tool sets, each executed in the MuJoCo cell, plus the
bad-input cases. By default the robot sees the task with its RGB-D camera (the arm folds
away, one frame: table plane, clusters, the object's top, the goal disc, the channel's
boxes) and decides from that; --perception truth takes the scene's object and goal and
clouds sampled from the candidates' meshes instead. Writes rows.jsonl (one row per trial, appended as it finishes; a rerun
into the same --out resumes), trials.csv, table.md, results.json, config.json, scores.png,
paths.png, bad_inputs.json.

examples:
  handover study tool-use                               24 tool sets, 20 no-tool trials, runs/tool_use/
  handover study tool-use --tool-sets 4 --no-tool 4     a quick look
  handover study tool-use --no-execute --out /tmp/tu    only the look, the need test and the choice
  handover study tool-use --perception truth --out /tmp/tu_truth   the same trials without the camera
"""


def register(subparsers) -> None:
    p = add_study_parser(subparsers, "tool-use", description=DESCRIPTION)
    p.add_argument("--tool-sets", type=positive_int, default=24, help="seeded tool trials (>= 1)")
    p.add_argument("--no-tool", type=positive_int, default=20, help="seeded no-tool trials (>= 1)")
    p.add_argument("--seed", type=seed_value, default=0, help="study seed (default 0)")
    p.add_argument("--no-execute", action="store_true", help="skip the MuJoCo execution")
    p.add_argument("--perception", choices=PERCEPTION_CHOICES, default="camera",
                   help="what the robot decides from: its camera's view (default) or the scene's truth")
    p.add_argument("--out", type=Path, default=Path("runs/tool_use"))
    p.set_defaults(func=_run)


def _run(args) -> int:
    from robot_handover.eval.record import check_out_dir
    from robot_handover.eval.studies.tool_use_study import ToolUseStudyConfig

    if args.tool_sets < 1 or args.no_tool < 1:
        raise ConfigError(f"--tool-sets and --no-tool must be >= 1, got {args.tool_sets}, {args.no_tool}")
    cfg = ToolUseStudyConfig(n_tool_sets=args.tool_sets, n_no_tool=args.no_tool, seed=args.seed, execute=not args.no_execute,
                             perception=args.perception)
    check_out_dir(args.out, overwrite=True)
    summary = run_registered("tool-use", cfg, args.out)["summary"]
    extra = ", trial_failures.json" if summary["trials_not_run"] else ""
    print(f"wrote {args.out}/trials.csv, table.md, results.json, rows.jsonl, config.json, scores.png, paths.png, "
          f"bad_inputs.json{extra}")
    return 0

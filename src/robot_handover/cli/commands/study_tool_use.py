"""``handover study tool-use``: tool recognition without tool learning (paper 004)."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

DESCRIPTION = """Run the tool-use study: no-tool and tool trials of Tasks A and B over seeded
placements and seeded candidate tool sets; writes trials.csv, config.json, scores.png.

examples:
  handover study tool-use                       24 tool sets, 20 no-tool trials, runs/tool_use/
  handover study tool-use --tool-sets 8 --no-tool 4 --out /tmp/tu
"""


def register(subparsers) -> None:
    study = subparsers.choices.get("study")
    if study is None:
        study = subparsers.add_parser("study", help="batch studies that reproduce the papers' experiments")
        study.set_defaults(func=lambda a: (study.print_help(), 2)[1])
        study._tool_use_sub = study.add_subparsers(dest="study_name", metavar="STUDY")
    sub = getattr(study, "_tool_use_sub", None) or study.add_subparsers(dest="study_name", metavar="STUDY")
    p = sub.add_parser("tool-use", description=DESCRIPTION, formatter_class=argparse.RawDescriptionHelpFormatter,
                       help="tool recognition and use without tool learning (paper 004)")
    p.add_argument("--tool-sets", type=int, default=24, help="seeded tool trials (>= 1)")
    p.add_argument("--no-tool", type=int, default=20, help="seeded no-tool trials (>= 1)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", type=Path, default=Path("runs/tool_use"))
    p.set_defaults(func=_run)


def _run(args) -> int:
    from robot_handover.eval.studies.tool_use_study import ToolUseStudyConfig, run_study

    if args.tool_sets < 1 or args.no_tool < 1:
        raise ValueError(f"--tool-sets and --no-tool must be >= 1, got {args.tool_sets}, {args.no_tool}")
    cfg = ToolUseStudyConfig(n_tool_sets=args.tool_sets, n_no_tool=args.no_tool, seed=args.seed)
    summary = run_study(cfg, args.out)
    print(json.dumps(summary, indent=2))
    print(f"wrote {args.out}/trials.csv, config.json, scores.png")
    return 0

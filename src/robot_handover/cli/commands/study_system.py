"""``handover study system``: the whole chain, the baseline and each part's ablation in the cell."""

from __future__ import annotations

from pathlib import Path

from robot_handover.cli.commands._study_group import add_study_parser, run_registered
from robot_handover.cli.commands._inputs import parse_seeds

EXAMPLES = """examples:
  handover study system                                   9 configurations x 7 tools x 5 seeds (~1.5-3 h)
  handover study system --variants full baseline --seeds 0-1 --tools screwdriver hammer
  handover study system --variants full --hands proxy physical --seeds 0-4   the proxy and the physical person side by side
  handover study system --out runs/system                 rerun the same command to resume
"""


def register(subparsers) -> None:
    p = add_study_parser(subparsers, "system",
                       description="Run the full system (the default demo), the baseline preset and the full system "
                                   "with each part swapped back to its baseline, over tools x seeds; writes "
                                   "rows.jsonl (one row per episode, appended as it finishes; a rerun resumes), "
                                   "table.md, results.json, config.json and system.png.",
                       epilog=EXAMPLES)
    p.add_argument("--variants", nargs="+", default=None, help="configurations (default: all)")
    p.add_argument("--tools", nargs="+", default=None, help="tools (default: five procedural and two Workshop tools)")
    p.add_argument("--seeds", default="0-4", help="a range 'A-B' or a list 'A,B,C' (default 0-4)")
    p.add_argument("--hands", nargs="+", choices=("proxy", "physical"), default=["proxy"],
                   help="the receiver's hands, each configuration run with each: the default demo's proxy, the "
                        "physical person (default: proxy)")
    p.add_argument("--out", type=Path, default=Path("runs/study_system"), help="output folder")
    p.set_defaults(func=_run)


def _run(args) -> int:
    from robot_handover.eval.studies import system_study as ss

    cfg = ss.SystemStudyConfig(variants=tuple(args.variants) if args.variants else tuple(ss.VARIANTS),
                               tools=tuple(args.tools) if args.tools else ss.DEFAULT_TOOLS, seeds=tuple(parse_seeds(args.seeds)),
                               hands=tuple(dict.fromkeys(args.hands)))
    run_registered("system", cfg, args.out)
    print(f"written: {args.out}/table.md, results.json, rows.jsonl, config.json, system.png")
    return 0

"""``handover study transport``: the perturbed-handover study of paper 002 for the
reactive DMP transport (settings NR/R1/R2 x receiver scenarios x simulated participants)."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from robot_handover.cli.commands._inputs import positive_int, seed_value
from robot_handover.cli.commands._study_group import progress_printer, study_subparsers

EXAMPLES = """examples:
  handover study transport                                 the full protocol (21 participants, 5 trials per setting)
  handover study transport --scenarios box                 only the box task of 002 §5.3.1 (Table 2)
  handover study transport --participants 3 --trials 1     a quick look
  handover study transport --follower ideal --seed 4       ideal TCP tracking, another seed
  handover study transport --out runs/transport_study      where to write table.md, results.json, config.json, PNGs
"""


def register(subparsers) -> None:
    sub = study_subparsers(subparsers)
    p = sub.add_parser(
        "transport",
        help="reactive DMP transport under perturbed receivers (paper 002)",
        description=(
            "Runs the DMP transport with the settings NR, R1, R2 (paper 002 Table 1) against simulated\n"
            "receivers (straight, stop, push, withdraw, box) for seeded simulated participants, and writes\n"
            "a table of task completion time and robot idle percentage (mean, 95% BCa CI, Kruskal-Wallis p\n"
            "vs NR) beside the paper's Table 2, coordination curves (Figs 4-6) and the resolved config."
        ),
        epilog=EXAMPLES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--settings", nargs="+", default=["NR", "R1", "R2"], metavar="S", help="controller settings")
    p.add_argument("--scenarios", nargs="+", default=["straight", "stop", "push", "withdraw", "box"], metavar="SC",
                   help="receiver scenarios")
    p.add_argument("--participants", type=positive_int, default=21, help="simulated participants (paper: 21)")
    p.add_argument("--trials", type=positive_int, default=5, help="trials per setting and scenario (paper: 5)")
    p.add_argument("--seed", type=seed_value, default=0, help="master seed")
    p.add_argument("--follower", choices=["ik", "ideal"], default="ik", help="how the arm follows the DMP")
    p.add_argument("--out", type=Path, default=None, help="output folder (default runs/study_transport_<time>)")
    p.set_defaults(func=run)


def run(args) -> int:
    from robot_handover.eval.studies.transport_study import TransportStudyConfig, format_table, main_study

    cfg = TransportStudyConfig(
        settings=tuple(s.upper() for s in args.settings),
        scenarios=tuple(args.scenarios),
        participants=args.participants,
        trials_per_setting=args.trials,
        seed=args.seed,
        follower=args.follower,
    )
    out = args.out or Path("runs") / time.strftime("study_transport_%Y%m%d_%H%M%S")
    progress = progress_printer(40)

    res, paths = main_study(cfg, out, progress)
    print(file=sys.stderr)
    print(format_table(res["table"]))
    for name, path in paths.items():
        print(f"{name}: {path}")
    return 0

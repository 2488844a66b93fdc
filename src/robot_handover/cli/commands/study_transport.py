"""``handover study transport``: the perturbed-handover study of paper 002 for the
reactive DMP transport (settings NR/R1/R2 x receiver scenarios x simulated participants)."""

from __future__ import annotations

import time
from pathlib import Path

from robot_handover.cli.commands._inputs import positive_int, seed_value
from robot_handover.cli.commands._study_group import add_study_parser, progress_printer, run_registered

EXAMPLES = """examples:
  handover study transport                                 the full protocol (21 participants, 5 trials per setting)
  handover study transport --scenarios box                 only the box task of 002 §5.3.1 (Table 2)
  handover study transport --participants 3 --trials 1     a quick look
  handover study transport --follower ideal --seed 4       ideal TCP tracking, another seed
  handover study transport --out runs/transport_study      where to write table.md, results.json, config.json, PNGs
"""


def register(subparsers) -> None:
    from robot_handover.control.coupling import SETTINGS
    from robot_handover.sim.behaviours_perturbed import SCENARIOS

    p = add_study_parser(
        subparsers,
        "transport",
        description=(
            f"Runs the DMP transport with the settings {', '.join(SETTINGS)} (paper 002 Table 1) against simulated\n"
            f"receivers ({', '.join(SCENARIOS)}) for seeded simulated participants, and writes\n"
            "a table of task completion time and robot idle percentage (mean, 95% BCa CI, Kruskal-Wallis p\n"
            "vs NR) beside the paper's Table 2, coordination curves (Figs 4-6) and the resolved config.\n"
            "One row per episode in rows.jsonl, appended as it finishes; a rerun into the same --out resumes."
        ),
        epilog=EXAMPLES,
    )
    p.add_argument("--settings", nargs="+", default=list(SETTINGS), metavar="S", help="controller settings")
    p.add_argument("--scenarios", nargs="+", default=list(SCENARIOS), metavar="SC",
                   help="receiver scenarios")
    p.add_argument("--participants", type=positive_int, default=21, help="simulated participants (paper: 21)")
    p.add_argument("--trials", type=positive_int, default=5, help="trials per setting and scenario (paper: 5)")
    p.add_argument("--seed", type=seed_value, default=0, help="master seed")
    p.add_argument("--follower", choices=["ik", "ideal"], default="ik", help="how the arm follows the DMP")
    p.add_argument("--out", type=Path, default=None, help="output folder (default runs/study_transport_<time>)")
    p.set_defaults(func=run)


def run(args) -> int:
    from robot_handover.eval.studies.transport_study import TransportStudyConfig

    cfg = TransportStudyConfig(
        settings=tuple(s.upper() for s in args.settings),
        scenarios=tuple(args.scenarios),
        participants=args.participants,
        trials_per_setting=args.trials,
        seed=args.seed,
        follower=args.follower,
    )
    out = args.out or Path("runs") / time.strftime("study_transport_%Y%m%d_%H%M%S")
    run_registered("transport", cfg, out, progress_printer(40))
    names = ["table.md", "results.json", "rows.jsonl", "config.json"]
    names += [f"coordination_{s}.png" for s in cfg.scenarios] + ["trial_failures.json"]
    for name in names:
        if (Path(out) / name).is_file():
            print(f"{Path(name).stem}: {Path(out) / name}")
    return 0

"""``handover study transfer``: the object-transfer study of paper 003 (grip force following
the load, release on a slight pull) against the simple release rules, on the MuJoCo transfer bench."""

from __future__ import annotations

import time
from pathlib import Path

from robot_handover.cli.commands._inputs import positive_int, seed_value
from robot_handover.cli.commands._study_group import add_study_parser, progress_printer, run_registered
from robot_handover.errors import ConfigError

EXAMPLES = """examples:
  handover study transfer                                 all conditions, 20 seeded trials each
  handover study transfer --trials 4                      a quick look (003 ran 4 trials)
  handover study transfer --only gripforce timer          only these controllers' rows
  handover study transfer --scenarios bump                only the bump-during-transport rows
  handover study transfer --seed 7 --out runs/transfer    another seed; where to write table.md, PNGs, config.json
"""


def register(subparsers) -> None:
    p = add_study_parser(
        subparsers,
        "transfer",
        description=(
            "Runs seeded handovers of the transfer phase on a MuJoCo bench (pads holding the tool by friction,\n"
            "a receiver taking the load in about 0.5 s) for the grip-force release controller of paper 003\n"
            "(human and experiment parameters) over load sensing (wrist F/T, joint torque, joint position\n"
            "error) x grip actuation (force-controlled, position-commanded compliant), and the baselines\n"
            "(timer 1 s, 1 cm displacement, force threshold), in three scenarios (transfer, late receiver,\n"
            "bump during transport). Writes a table like 003's Table I (MERL %, transfer time, successes,\n"
            "drops), receiver-load and grip-load plots (PNG) and the resolved config. One row per trial in\n"
            "rows.jsonl, appended as it finishes; a rerun into the same --out resumes."
        ),
        epilog=EXAMPLES,
    )
    p.add_argument("--trials", type=positive_int, default=20, help="trials per condition (default 20)")
    p.add_argument("--seed", type=seed_value, default=0, help="base seed; trial i uses seed + i")
    p.add_argument("--only", nargs="+", metavar="CONTROLLER", default=None,
                   help="keep only rows of these controllers (gripforce gripforce-exp gripforce-noguard timer displacement threshold)")
    p.add_argument("--scenarios", nargs="+", metavar="SC", default=None, help="keep only these scenarios (transfer late bump)")
    p.add_argument("--out", type=Path, default=None, help="output folder (default runs/study_transfer_<time>)")
    p.set_defaults(func=run)


def run(args) -> int:
    from robot_handover.eval.studies.transfer_study import (
        CONTROLLERS,
        TransferStudyConfig,
        default_conditions,
    )

    conds = default_conditions()
    if args.only:
        bad = [c for c in args.only if c not in CONTROLLERS]
        if bad:
            raise ConfigError(f"unknown controller(s) {bad}: expected some of {list(CONTROLLERS)}")
        conds = tuple(c for c in conds if c.controller in args.only)
    if args.scenarios:
        bad = [s for s in args.scenarios if s not in ("transfer", "late", "bump")]
        if bad:
            raise ConfigError(f"unknown scenario(s) {bad}: expected some of ['transfer', 'late', 'bump']")
        conds = tuple(c for c in conds if c.scenario in args.scenarios)
    if not conds:
        raise ConfigError("no condition left after --only/--scenarios")
    cfg = TransferStudyConfig(trials=args.trials, seed=args.seed, conditions=conds)
    out = args.out or Path("runs") / time.strftime("study_transfer_%Y%m%d_%H%M%S")
    run_registered("transfer", cfg, out, progress_printer(48))
    names = {"table_md": "table.md", "results_json": "results.json", "rows": "rows.jsonl", "table_csv": "table.csv",
             "trials_csv": "trials.csv", "config_json": "config.json", "trial_failures_json": "trial_failures.json",
             "receiver_load_png": "receiver_load.png", "grip_load_png": "grip_load.png"}
    for name, file in names.items():
        if (Path(out) / file).is_file():
            print(f"{name}: {Path(out) / file}")
    return 0

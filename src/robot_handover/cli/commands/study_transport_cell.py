"""``handover study transport-cell``: paper 002's study as whole handover episodes in the cell."""

from __future__ import annotations

import sys
import time
from pathlib import Path

from robot_handover.cli.commands._inputs import positive_int, seed_value
from robot_handover.cli.commands._study_group import add_study_parser, run_registered
from robot_handover.errors import ConfigError

EXAMPLES = """examples:
  handover study transport-cell                              5 scenarios x NR/R1/R2 x 6 episodes (~15 min)
  handover study transport-cell --scenarios box --episodes 10
  handover study transport-cell --episodes 2 --out runs/tc   a quick look (rerun the same command to resume)
"""


def register(subparsers) -> None:
    from robot_handover.control.coupling import SETTINGS
    from robot_handover.sim.behaviours_perturbed import SCENARIOS

    p = add_study_parser(subparsers, "transport-cell",
                       description=f"Run paper 002's settings {'/'.join(SETTINGS)} against the perturbed receivers as full "
                                   "handover episodes in the cell; writes rows.jsonl (one row per episode, appended "
                                   "as it finishes; a rerun resumes), table.md, results.json, config.json and "
                                   "completion_idle.png.",
                       epilog=EXAMPLES)
    p.add_argument("--scenarios", nargs="+", default=None,
                   help=f"receiver scenarios (default: all: {' '.join(SCENARIOS)})")
    p.add_argument("--settings", nargs="+", default=None, help=f"DMP settings (default: {' '.join(SETTINGS)})")
    p.add_argument("--episodes", type=positive_int, default=6, help="episodes per scenario and setting (default 6)")
    p.add_argument("--seed", type=seed_value, default=0, help="first seed (default 0)")
    p.add_argument("--tool", default="screwdriver", help="tool to hand over (default screwdriver)")
    p.add_argument("--out", type=Path, default=Path("runs/study_transport_cell"), help="output folder")
    p.set_defaults(func=_run)


def _run(args) -> int:
    from robot_handover.eval.studies import transport_cell_study as tcs

    if args.episodes < 1:
        raise ConfigError(f"--episodes must be >= 1, got {args.episodes}")
    cfg = tcs.TransportCellStudyConfig(
        scenarios=tuple(args.scenarios) if args.scenarios else tcs.SCENARIOS,
        settings=tuple(s.upper() for s in args.settings) if args.settings else tcs.SETTINGS,
        episodes=args.episodes, seed=args.seed, tool=args.tool)
    for s in cfg.settings:
        if s not in tcs.SETTINGS:
            raise ConfigError(f"unknown setting {s!r}; known: {tcs.SETTINGS}")
    for s in cfg.scenarios:
        if s not in tcs.SCENARIOS:
            raise ConfigError(f"unknown scenario {s!r}; known: {tcs.SCENARIOS}")
    t0 = time.perf_counter()

    def progress(n, total, msg):
        el = time.perf_counter() - t0
        print(f"[{n}/{total}] {msg} (eta {el / n * (total - n):.0f} s)", file=sys.stderr, flush=True)

    run_registered("transport-cell", cfg, args.out, progress)
    extra = ", trial_failures.json" if (args.out / "trial_failures.json").is_file() else ""
    print(f"written: {args.out}/table.md, results.json, rows.jsonl, config.json, completion_idle.png{extra}")
    return 0

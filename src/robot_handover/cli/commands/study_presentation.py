"""``handover study presentation`` (alias ``task-oriented``): the task-oriented presentation
study (papers 000 and 001)."""

from __future__ import annotations

import time
from dataclasses import replace
from pathlib import Path

from robot_handover.cli.commands._inputs import positive_int, seed_value
from robot_handover.cli.commands._study_group import add_study_parser, progress_printer, run_registered
from robot_handover.errors import ConfigError

EXAMPLES = """examples:
  handover study presentation                                  the whole matrix, 5 seeds per cell
  handover study task-oriented                                 the same study (000's name for it)
  handover study presentation --seeds 1 --strategies task typical   a quick comparison
  handover study presentation --cells metal_spoon/stir stubby_screwdriver/screw@screw_wall
  handover study presentation --out runs/presentation          where table.md/csv, in_hand.png, presented.png,
                                                               config.json go (rerun it to resume)
"""


def register(subparsers) -> None:
    p = add_study_parser(
        subparsers,
        "presentation",
        aliases=["task-oriented"],
        description=(
            "Runs the matrix tools x tasks (000 Exp. I: novel spoon stir/push/cut, novel screwdriver\n"
            "push/knock/screw; level III: screw in the table / in a wall and a xylophone bar in two\n"
            "orientations, as static props in the cell (sim.task_props); Workshop\n"
            "tools) x strategies (task, auto, safe, typical) x seeds as episodes in the MuJoCo cell, and\n"
            "measures the in-hand adjustment, whether the fingers touched the handle, the hazard angle\n"
            "over the transport (after the turn above the grasp point, and over the whole transport) and\n"
            "success. Writes rows.jsonl (one row per episode, appended as it finishes; a rerun into the same\n"
            "--out resumes), table.md, results.json, table.csv, episodes.json, in_hand.png, presented.png (the\n"
            "presented tool seen from the receiver, one panel per cell and strategy, like 000's Fig. 4) and\n"
            "config.json."
        ),
        epilog=EXAMPLES,
    )
    p.add_argument("--seeds", type=positive_int, default=5, help="seeds per cell and strategy (default 5)")
    p.add_argument("--seed", type=seed_value, default=0, help="base seed")
    from robot_handover.planning.strategy_names import STRATEGIES  # names only: the parser stays fast

    p.add_argument("--strategies", nargs="+", default=None, help=f"subset of: {' '.join(STRATEGIES)}")
    p.add_argument("--cells", nargs="+", default=None, help="subset of cell labels (tool/task[@manipulandum])")
    p.add_argument("--out", type=Path, default=None, help="output folder (default runs/study_presentation_<time>)")
    p.set_defaults(func=run)


def run(args) -> int:
    from robot_handover.eval.studies.presentation_study import PresentationStudyConfig
    from robot_handover.planning.strategies import STRATEGIES

    cfg = PresentationStudyConfig(seeds=args.seeds, seed=args.seed)
    if args.seeds < 1:
        raise ConfigError(f"--seeds must be >= 1, got {args.seeds}")
    if args.strategies:
        bad = [s for s in args.strategies if s not in STRATEGIES]
        if bad:
            raise ConfigError(f"unknown strategies {bad}; expected some of {list(STRATEGIES)}")
        cfg = replace(cfg, strategies=tuple(args.strategies))
    if args.cells:
        known = {c.label: c for c in cfg.cells}
        bad = [c for c in args.cells if c not in known]
        if bad:
            raise ConfigError(f"unknown cells {bad}; known: {sorted(known)}")
        cfg = replace(cfg, cells=tuple(known[c] for c in args.cells))
    out = args.out or Path("runs") / time.strftime("study_presentation_%Y%m%d_%H%M%S")
    run_registered("presentation", cfg, out, progress_printer(52))
    names = ["table.md", "results.json", "rows.jsonl", "table.csv", "episodes.json", "config.json", "in_hand.png"]
    names += ["presented.png"] if (Path(out) / "presented.png").is_file() else []
    names += ["trial_failures.json"] if (Path(out) / "trial_failures.json").is_file() else []
    print(f"wrote {', '.join(str(Path(out) / n) for n in names)}")
    return 0

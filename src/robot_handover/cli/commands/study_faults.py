"""``handover study faults``: the whole system under injected faults, what it did with each."""

from __future__ import annotations

from pathlib import Path

from robot_handover.cli.commands._inputs import parse_seeds
from robot_handover.cli.commands._study_group import add_study_parser, run_registered

EXAMPLES = """examples:
  handover study faults                                   14 configurations x 2 tools x 5 seeds (~45-70 min)
  handover study faults --faults none hand-lost gripper-stall --tools screwdriver --seeds 0-1
  handover study faults --faults "ft-bias-drift@lift+1.0" --seeds 0-9
  handover study faults --hand physical --seeds 0-4      with the physical person
  handover study faults --out runs/faults                 rerun the same command to resume
"""


def register(subparsers) -> None:
    from robot_handover.sim.faults import FAULT_KINDS

    kinds = "; ".join(f"{k}: {v.what} ({v.magnitude:g} {v.unit})" for k, v in FAULT_KINDS.items())
    p = add_study_parser(subparsers, "faults",
                       description="Run the full system (the default demo) with one injected fault at a time over "
                                   "tools x seeds and read from the ground truth what it did: handed over, held the "
                                   "tool, left it on the table, dropped it, released it before the receiver held it, "
                                   "touched the receiver. Writes rows.jsonl (appended as each episode finishes; a "
                                   "rerun resumes), table.md, results.json, config.json and faults.png. Faults: "
                                   f"{kinds}.",
                       epilog=EXAMPLES)
    p.add_argument("--faults", nargs="+", default=None,
                   help="fault specs 'kind[@trigger][+delay_s][:duration_s]', 'none' for no fault (default: none "
                        "and every kind)")
    p.add_argument("--tools", nargs="+", default=None, help="tools (default: screwdriver hammer)")
    p.add_argument("--seeds", default="0-4", help="a range 'A-B' or a list 'A,B,C' (default 0-4)")
    p.add_argument("--hand", choices=("proxy", "physical"), default="proxy",
                   help="the receiver's hand: the default demo's proxy, or the physical person (default: proxy)")
    p.add_argument("--out", type=Path, default=Path("runs/study_faults"), help="output folder")
    p.set_defaults(func=_run)


def _run(args) -> int:
    from robot_handover.eval.studies import fault_study as fs

    kw = {}
    if args.faults:
        kw["faults"] = tuple(args.faults)
    if args.tools:
        kw["tools"] = tuple(args.tools)
    cfg = fs.FaultStudyConfig(seeds=tuple(parse_seeds(args.seeds)), hand=args.hand, **kw)
    run_registered("faults", cfg, args.out)
    print(f"written: {args.out}/table.md, results.json, rows.jsonl, config.json, faults.png")
    return 0

"""``handover select``: which presented object serves as the tool for a task (paper 004), for a handover.

The selection itself is :func:`robot_handover.eval.tool_selection.select_for_task`; this
command parses the arguments and prints the result.
"""

from __future__ import annotations

import argparse
import json

from robot_handover.cli.commands._inputs import seed_value
# Importable from here as before the selection got its module in eval.
from robot_handover.eval.tool_selection import DEFAULT_CHANNEL_DEPTH_M, TASK_SKILL, select_for_task  # noqa: F401


def _epilog() -> str:
    from robot_handover.sim.tool_use.tools import catalogue

    names = "\n".join(f"  {n:<16} {t.shape:<6} stick {t.shaft_length_m:.2f} m x {t.shaft_width_m:.3f} m" for n, t in catalogue().items())
    return f"""objects (procedural candidates; shape, stick length x width):
{names}

examples:
  handover select --task reach --distance 0.25                  a target 25 cm beyond the hand: a rake
  handover select --task reach --distance 0.25 --objects stick u_pusher plate
                                                                none of them hooks: all_unsuitable
  handover select --task reach --distance 0.9 --objects rake rake_short
                                                                too far for every stick
  handover select --task channel --width 0.08 --json            a channel narrower than the fist
"""


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "select", help="choose the object to use (or hand over) as a tool for a task (paper 004)",
        description="Choose, among named candidate objects, the one whose shape gives the task's function "
                    "(eq 1 against the hand's feature, a match when d > 1 - epsilon) and whose stick gives the "
                    "needed augmentation (l_T > L for a reach, w_T < w_c for a channel); or say why none does.",
        epilog=_epilog(), formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--task", choices=sorted(TASK_SKILL), required=True,
                   help="reach: pull an object from beyond the hand's reach (a hook); channel: push along a channel")
    g = p.add_mutually_exclusive_group(required=True)
    g.add_argument("--distance", type=float, help="reach: how far the target lies beyond the hand, L of eq 8 [m]")
    g.add_argument("--width", type=float, help="channel: the channel's width w_c of eq 9 [m]")
    p.add_argument("--depth", type=float, default=DEFAULT_CHANNEL_DEPTH_M,
                   help=f"channel: how far past the mouth the tool must reach [m] (default {DEFAULT_CHANNEL_DEPTH_M})")
    p.add_argument("--objects", nargs="+", default=None, metavar="NAME", help="candidates by name (default: all listed below)")
    p.add_argument("--seed", type=seed_value, default=0, help="seed of the slots and the cloud noise (default 0)")
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    p.set_defaults(func=_run)


def _run(args) -> int:
    out = select_for_task(args.task, args.distance, args.width, args.objects, args.seed, args.depth)
    if args.json:
        print(json.dumps(out, indent=2))
    else:
        print(f"{out['task']} ({out['skill']}): {out['chosen'] or 'none'} [{out['reason']}]")
        print(out["message"])
        if out["candidates"]:
            print(f"{'object':<16} {'d':>6} {'match':>5} {'l_T':>6} {'w_T':>6}  suitable / why not   (match: d > {1 - out['epsilon']:.2f})")
            for c in out["candidates"]:
                print(f"{c['name']:<16} {c['d']:>6.2f} {str(c['shape_match']):>5} {c['l_T_m']:>6.3f} {c['w_T_m']:>6.3f}  "
                      f"{'yes' if c['suitable'] else c['why_not']}")
    return 0

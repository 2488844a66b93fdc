"""``handover tool-use``: one seeded tool-use trial of paper 004 in the MuJoCo cell."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

TASKS = {"pull": "pull_back", "push": "push_forward", "side": "push_sideways", "channel": "channel"}

DESCRIPTION = """Run one seeded trial: place the object and goal, decide whether a tool is needed
(eq 6 / eq 9), choose among a seeded candidate set (eq 1 shape, l_T / w_T size), and do the
task bare-handed or with the tool; prints the outcome as JSON.

examples:
  handover tool-use --task pull --seed 3                 a pull-back trial that needs a rake
  handover tool-use --task channel --no-tool --seed 1    a wide channel, done bare-handed
  handover tool-use --task pull --seed 3 --video out.mp4 also write a video (MUJOCO_GL=egl)
"""


def register(subparsers) -> None:
    p = subparsers.add_parser("tool-use", description=DESCRIPTION, formatter_class=argparse.RawDescriptionHelpFormatter,
                              help="one seeded tool-use trial (paper 004)")
    p.add_argument("--task", choices=sorted(TASKS), default="pull", help="pull back, push forward, push sideways, channel")
    p.add_argument("--seed", type=int, default=0, help="trial seed (>= 0)")
    p.add_argument("--no-tool", action="store_true", help="a placement within the bare hand's constraints")
    p.add_argument("--video", type=Path, default=None, help="write an MP4 of the trial")
    p.set_defaults(func=_run)


def _run(args) -> int:
    from robot_handover.eval.studies.tool_use_study import SKILLS, ToolUseStudyConfig, run_trial

    if args.seed < 0:
        raise ValueError(f"--seed must be >= 0, got {args.seed}")
    skill = TASKS[args.task]
    i = 4 * args.seed + SKILLS.index(skill)
    row, extra = run_trial("no_tool" if args.no_tool else "tool", i, ToolUseStudyConfig(), video=args.video is not None)
    if args.video is not None:
        import imageio

        imageio.mimsave(str(args.video), extra.get("frames", []), fps=25)
        row["video"] = str(args.video)
    print(json.dumps(row, indent=2, default=str))
    return 0

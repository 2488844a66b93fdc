"""``handover tool-use``: one seeded tool-use trial of paper 004 in the MuJoCo cell."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from robot_handover.cli.commands._inputs import seed_value
from robot_handover.cli.commands.study_tool_use import PERCEPTION_CHOICES
from robot_handover.errors import ConfigError

TASKS = {"pull": "pull_back", "push": "push_forward", "side": "push_sideways", "channel": "channel"}

DESCRIPTION = """Run one seeded trial: place the object and goal, let the robot look at the table
with its RGB-D camera (arm folded away; object, goal, channel and candidates from one
frame), decide whether a tool is needed (eq 6 / eq 9), choose among a seeded candidate set
(eq 1 shape, l_T / w_T size), and do the task bare-handed or with the tool; prints the
outcome as JSON (with the view's errors against the scene: obj_err_mm, goal_err_mm).

examples:
  handover tool-use --task pull --seed 3                 a pull-back trial that needs a rake
  handover tool-use --task channel --no-tool --seed 1    a wide channel, done bare-handed
  handover tool-use --task pull --seed 3 --video out.mp4 also write a video (MUJOCO_GL=egl)
  handover tool-use --task side --seed 2 --perception truth   the scene's truth instead of the camera
"""


def register(subparsers) -> None:
    p = subparsers.add_parser("tool-use", description=DESCRIPTION, formatter_class=argparse.RawDescriptionHelpFormatter,
                              help="one seeded tool-use trial (paper 004)")
    p.add_argument("--task", choices=sorted(TASKS), default="pull", help="pull back, push forward, push sideways, channel")
    p.add_argument("--seed", type=seed_value, default=0, help="trial seed (>= 0)")
    p.add_argument("--no-tool", action="store_true", help="a placement within the bare hand's constraints")
    p.add_argument("--video", type=Path, default=None, help="write an MP4 of the trial")
    p.add_argument("--perception", choices=PERCEPTION_CHOICES, default="camera",
                   help="what the robot decides from: its camera's view (default) or the scene's truth")
    p.set_defaults(func=_run)


#: ``handover demo --task`` names of the four prior skills.
DEMO_TASKS = {"pull-back": "pull_back", "push-forward": "push_forward", "push-sideways": "push_sideways", "channel": "channel"}


def _trial(skill: str, seed: int, no_tool: bool, video: Path | None, perception: str = "camera") -> dict:
    """One seeded trial of ``skill`` (the study's trial ``4 * seed + skill index``); its row."""
    from robot_handover.eval.studies.tool_use_study import SKILLS, ToolUseStudyConfig, run_trial

    if seed < 0:
        raise ConfigError(f"--seed must be >= 0, got {seed}")
    i = 4 * seed + SKILLS.index(skill)
    row, extra = run_trial("no_tool" if no_tool else "tool", i, ToolUseStudyConfig(perception=perception),
                           video=video is not None)
    if video is not None:
        import imageio

        from robot_handover.eval.record import atomic_write

        atomic_write(Path(video), lambda tmp: imageio.mimsave(str(tmp), extra.get("frames", []), fps=25))
        row["video"] = str(video)
    return row


def run_tool_use_demo(task: str, seed: int, out: Path | None, no_tool: bool, video: Path | None) -> int:
    """``handover demo --task pull-back|push-forward|push-sideways|channel``: one seeded
    tool-use trial in the cell; prints its outcome and, when ``out`` is given, writes
    ``out/tool_use.json`` (the resolved configuration and the outcome). Returns 0 when the
    task succeeded (or, for a trial that needs no execution, when the choice was right), else 1."""
    from dataclasses import asdict

    from robot_handover.eval.studies.tool_use_study import ToolUseStudyConfig
    from robot_handover.planning.tool_use.opd import OPDConfig
    from robot_handover.episode.tool_use.executor import ExecutorConfig

    if task not in DEMO_TASKS:
        raise ConfigError(f"unknown tool-use task {task!r}; expected one of {sorted(DEMO_TASKS)}")
    skill = DEMO_TASKS[task]
    row = _trial(skill, seed, no_tool, video)
    record = dict(
        command="demo", task=task, skill=skill, seed=seed, no_tool=no_tool,
        config=dict(study=asdict(ToolUseStudyConfig()), opd=asdict(OPDConfig()), executor=asdict(ExecutorConfig())),
        outcome=row,
    )
    if out is not None:
        from robot_handover.eval.record import atomic_write_text

        out.mkdir(parents=True, exist_ok=True)
        atomic_write_text(out / "tool_use.json", json.dumps(record, indent=2, default=str))
        row["record"] = str(out / "tool_use.json")
    print(json.dumps(row, indent=2, default=str))
    return 0 if bool(row.get("success", row.get("correct"))) else 1


def _run(args) -> int:
    from robot_handover.cli.commands._inputs import check_video_path

    check_video_path(args.video)
    print(json.dumps(_trial(TASKS[args.task], args.seed, args.no_tool, args.video, args.perception), indent=2, default=str))
    return 0

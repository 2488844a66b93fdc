"""``handover select``: which presented object serves as the tool for a task (paper 004), for a handover.

The same selection as the tool-use study (:func:`robot_handover.planning.tool_use.selection.select_tool`):
the named procedural candidates are laid in the cell's candidate slots (handle up), their
clouds sampled, each scored against the hand feature of the task's skill (eq 1) and its
stick measured (l_T, w_T) against the need (eq 8 / eq 9).
"""

from __future__ import annotations

import argparse
import json
from typing import Sequence

from robot_handover.cli.commands._inputs import seed_value
from robot_handover.errors import ConfigError

TASK_SKILL = {"reach": "pull_back", "channel": "channel"}
#: Depth past a channel's mouth the tool must reach when --depth is not given [m].
DEFAULT_CHANNEL_DEPTH_M = 0.15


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


def select_for_task(task: str, distance_m: float | None = None, width_m: float | None = None,
                    objects: Sequence[str] | None = None, seed: int = 0, depth_m: float = DEFAULT_CHANNEL_DEPTH_M) -> dict:
    """The selection for ``task`` as a JSON-ready dict: ``chosen`` (name or None), ``reason``,
    ``message``, ``need`` and, per candidate, eq 1 scores, ``l_T``, ``w_T`` and why not.

    Raises ValueError naming the bad value (unknown task or object, missing or negative
    distance or width)."""
    import numpy as np

    from robot_handover.eval.studies.tool_use_study import present
    from robot_handover.planning.tool_use.hand_feature import hand_feature
    from robot_handover.planning.tool_use.opd import OPDConfig
    from robot_handover.planning.tool_use.reach import channel_width_test
    from robot_handover.planning.tool_use.selection import ToolNeed, select_tool
    from robot_handover.sim.tool_use.clouds import PresentedClouds
    from robot_handover.sim.tool_use.scene import ToolUseSceneConfig, slot_pose
    from robot_handover.sim.tool_use.tools import catalogue

    if task not in TASK_SKILL:
        raise ConfigError(f"unknown task {task!r}; expected one of {sorted(TASK_SKILL)}")
    skill = TASK_SKILL[task]
    if task == "reach":
        if distance_m is None or width_m is not None:
            raise ConfigError("task 'reach' takes --distance (how far beyond the hand the target lies), not --width")
        if not np.isfinite(distance_m) or distance_m < 0:
            raise ConfigError(f"--distance must be >= 0 m, got {distance_m}")
        need = ToolNeed(skill, distance_m > 0, float(distance_m), None, float(distance_m))
    else:
        if width_m is None or distance_m is not None:
            raise ConfigError("task 'channel' takes --width (the channel's width), not --distance")
        if not np.isfinite(width_m) or width_m <= 0:
            raise ConfigError(f"--width must be > 0 m, got {width_m}")
        if not np.isfinite(depth_m) or depth_m <= 0:
            raise ConfigError(f"--depth must be > 0 m, got {depth_m}")
        ch = channel_width_test(hand_feature(skill).width_m, float(width_m), 0.01, float(depth_m))
        need = ToolNeed(skill, not ch.fits, float(depth_m) if not ch.fits else 0.0, float(width_m), ch.delta_min_m)
    cat = catalogue()
    names = list(cat) if objects is None else list(objects)
    unknown = [n for n in names if n not in cat]
    if unknown:
        raise ConfigError(f"unknown object(s) {unknown}; expected names from {sorted(cat)}")
    tools = [cat[n] for n in names]
    rng = np.random.default_rng(seed)
    # Each candidate's cloud is segmented on its own, so beyond the cell's slots objects
    # may share a slot (nothing is executed here).
    scfg = ToolUseSceneConfig()
    n_slots = len(scfg.slot_angles_rad)
    poses = present(rng, tools) if len(tools) <= n_slots else [
        slot_pose(scfg, k % n_slots, float(rng.uniform(-0.15, 0.15))) for k in range(len(tools))
    ]
    sel = select_tool(need, PresentedClouds(tools, poses, int(rng.integers(2**31))).clouds() if tools else [])
    return dict(
        task=task, skill=skill, chosen=sel.chosen_name, reason=sel.reason, message=sel.message,
        epsilon=OPDConfig().epsilon,
        need=dict(needed=need.needed, length_shortfall_m=round(need.length_shortfall_m, 4), channel_width_m=need.channel_width_m,
                  delta_min_m=round(need.delta_min_m, 4)),
        candidates=[dict(name=c.name, d=round(c.d, 3), d_x=round(c.d_x, 3), d_z=round(c.d_z, 3), shape_match=c.shape_match,
                         l_T_m=round(c.length_m, 3), w_T_m=round(c.width_m, 3), size_ok=c.size_ok, suitable=c.suitable,
                         why_not=c.why_not) for c in sel.candidates],
    )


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

"""Which presented object serves as the tool for a task (paper 004), for a handover (layer 11).

The same selection as the tool-use study (:func:`robot_handover.planning.tool_use.selection.select_tool`):
the named procedural candidates are laid in the cell's candidate slots (handle up), their
clouds sampled, each scored against the hand feature of the task's skill (eq 1) and its
stick measured (l_T, w_T) against the need (eq 8 / eq 9). ``handover select`` prints it.

The heavy modules are imported in the functions, so that the command line's parser,
which reads :data:`TASK_SKILL` and :data:`DEFAULT_CHANNEL_DEPTH_M`, stays fast.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from robot_handover.errors import ConfigError

#: The selection tasks and the tool-use skill of each.
TASK_SKILL = {"reach": "pull_back", "channel": "channel"}
#: Depth past a channel's mouth the tool must reach when --depth is not given [m].
DEFAULT_CHANNEL_DEPTH_M = 0.15


def tool_need(task: str, distance_m: float | None, width_m: float | None, depth_m: float):
    """The :class:`~robot_handover.planning.tool_use.selection.ToolNeed` of ``task``: a reach
    ``distance_m`` beyond the hand [m] (eq 8), or a channel of width ``width_m`` [m] to be
    reached ``depth_m`` past its mouth [m] (eq 9).

    Raises:
        ConfigError: an unknown task, the other task's quantity given, or a quantity out of
            range (named with its value).
    """
    from robot_handover.planning.tool_use.hand_feature import hand_feature
    from robot_handover.planning.tool_use.reach import channel_width_test
    from robot_handover.planning.tool_use.selection import ToolNeed

    if task not in TASK_SKILL:
        raise ConfigError(f"unknown task {task!r}; expected one of {sorted(TASK_SKILL)}")
    skill = TASK_SKILL[task]
    if task == "reach":
        if distance_m is None or width_m is not None:
            raise ConfigError("task 'reach' takes --distance (how far beyond the hand the target lies), not --width")
        if not np.isfinite(distance_m) or distance_m < 0:
            raise ConfigError(f"--distance must be >= 0 m, got {distance_m}")
        return ToolNeed(skill, distance_m > 0, float(distance_m), None, float(distance_m))
    if width_m is None or distance_m is not None:
        raise ConfigError("task 'channel' takes --width (the channel's width), not --distance")
    if not np.isfinite(width_m) or width_m <= 0:
        raise ConfigError(f"--width must be > 0 m, got {width_m}")
    if not np.isfinite(depth_m) or depth_m <= 0:
        raise ConfigError(f"--depth must be > 0 m, got {depth_m}")
    ch = channel_width_test(hand_feature(skill).width_m, float(width_m), 0.01, float(depth_m))
    return ToolNeed(skill, not ch.fits, float(depth_m) if not ch.fits else 0.0, float(width_m), ch.delta_min_m)


def candidate_tools(objects: Sequence[str] | None) -> list:
    """The procedural candidates named ``objects`` (None: the whole catalogue, in its order).

    Raises:
        ConfigError: a name not in the catalogue (the known names listed).
    """
    from robot_handover.sim.tool_use.tools import catalogue

    cat = catalogue()
    names = list(cat) if objects is None else list(objects)
    unknown = [n for n in names if n not in cat]
    if unknown:
        raise ConfigError(f"unknown object(s) {unknown}; expected names from {sorted(cat)}")
    return [cat[n] for n in names]


def presented_clouds(tools: list, seed: int) -> list:
    """The sampled clouds of ``tools`` laid in the cell's candidate slots (seeded by ``seed``).
    Each cloud is segmented on its own, so beyond the cell's slots objects may share a slot
    (nothing is executed here)."""
    from robot_handover.eval.studies.tool_use_study import present
    from robot_handover.sim.tool_use.clouds import PresentedClouds
    from robot_handover.sim.tool_use.scene import ToolUseSceneConfig, slot_pose

    rng = np.random.default_rng(seed)
    scfg = ToolUseSceneConfig()
    n_slots = len(scfg.slot_angles_rad)
    poses = present(rng, tools) if len(tools) <= n_slots else [
        slot_pose(scfg, k % n_slots, float(rng.uniform(-0.15, 0.15))) for k in range(len(tools))
    ]
    return PresentedClouds(tools, poses, int(rng.integers(2**31))).clouds() if tools else []


def select_for_task(task: str, distance_m: float | None = None, width_m: float | None = None,
                    objects: Sequence[str] | None = None, seed: int = 0, depth_m: float = DEFAULT_CHANNEL_DEPTH_M) -> dict:
    """The selection for ``task`` as a JSON-ready dict: ``chosen`` (name or None), ``reason``,
    ``message``, ``need`` and, per candidate, eq 1 scores, ``l_T``, ``w_T`` and why not.

    Raises ValueError (a ConfigError) naming the bad value (unknown task or object, missing
    or negative distance or width)."""
    from robot_handover.planning.tool_use.opd import OPDConfig
    from robot_handover.planning.tool_use.selection import select_tool

    need = tool_need(task, distance_m, width_m, depth_m)
    tools = candidate_tools(objects)
    sel = select_tool(need, presented_clouds(tools, seed))
    return dict(
        task=task, skill=TASK_SKILL[task], chosen=sel.chosen_name, reason=sel.reason, message=sel.message,
        epsilon=OPDConfig().epsilon,
        need=dict(needed=need.needed, length_shortfall_m=round(need.length_shortfall_m, 4), channel_width_m=need.channel_width_m,
                  delta_min_m=round(need.delta_min_m, 4)),
        candidates=[dict(name=c.name, d=round(c.d, 3), d_x=round(c.d_x, 3), d_z=round(c.d_z, 3), shape_match=c.shape_match,
                         l_T_m=round(c.length_m, 3), w_T_m=round(c.width_m, 3), size_ok=c.size_ok, suitable=c.suitable,
                         why_not=c.why_not) for c in sel.candidates],
    )

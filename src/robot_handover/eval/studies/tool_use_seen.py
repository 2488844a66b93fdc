"""What the robot of the tool-use study takes in before it acts (paper 004 §III-C): in a
``camera`` trial it folds its arm away, takes one RGB-D frame
(:func:`~robot_handover.episode.tool_use.observe.observe_task`) and runs the need test and
the choice on the object, the goal, the channel and the clouds it saw; in a ``truth``
trial the scene's object and goal and clouds sampled from the candidates' meshes stand in.
Also what the study needs to judge the choice: which presented candidate each cloud is
(the cell's trackers)."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Callable

import numpy as np

from robot_handover.episode.tool_use.executor import TaskTargets
from robot_handover.episode.tool_use.observe import observe_task
from robot_handover.planning.tool_use.selection import ToolNeed
from robot_handover.sim.tool_use.cell import ToolUseCell
from robot_handover.sim.tool_use.clouds import PresentedClouds


@dataclass(frozen=True, eq=False)
class SeenTask:
    """The task as the robot took it in one trial.

    Attributes:
        need: its need test, or None when the view was refused.
        L_hand_m: the bare hand's shortfall of that test [m].
        clouds: the candidates' clouds.
        targets: the object and the goal as seen (None: the scene's, ``perception="truth"``).
        fields: the row's perception columns (mode, look time, errors against the truth).
    """

    need: ToolNeed | None
    L_hand_m: float
    clouds: list
    targets: TaskTargets | None
    fields: dict


def seen_task(cell: ToolUseCell, skill: str, design: tuple, tools: list, poses: list, cloud_seed: int,
              perception: str, need_for: Callable[..., tuple[ToolNeed, float]]) -> SeenTask:
    """The need test and the candidates' clouds from what the robot saw (``perception``);
    ``design`` is the trial's (object, goal, channel width, need, bare hand's shortfall):
    the truth run's need and the reference of the errors; ``need_for(skill, o, g, w_c,
    mouth_x_m=...)`` is the study's need test."""
    o, g, w_c, need, L_hand = design
    if perception == "truth":
        clouds = PresentedClouds(tools, poses, cloud_seed).clouds() if need.needed and tools else []
        return SeenTask(need, L_hand, clouds, None, {"perception": "truth"})
    view, look_s = observe_task(cell)
    fields = dict(perception="camera", seen=view.ok, look_s=round(look_s, 2), view_s=round(sum(view.timings.values()), 3),
                  n_clusters=len(view.candidates))
    if view.ok and skill == "channel" and view.channel is None:
        view = dataclasses.replace(view, ok=False, reason="the channel's boxes were not seen")
    if not view.ok:
        return SeenTask(None, float("nan"), [], None, {**fields, "seen": False, "seen_reason": view.reason})
    fields.update(obj_err_mm=round(float(np.linalg.norm(view.p_world_object[:2] - cell.p_obj_start[:2])) * 1000, 1),
                  goal_err_mm=round(float(np.linalg.norm(view.p_goal_xy - np.asarray(g[:2]))) * 1000, 1))
    ch = view.channel if skill == "channel" else None
    if ch is not None:
        fields.update(channel_w_err_mm=round((ch.width_m - w_c) * 1000, 1) if w_c else "")
    need, L_hand = need_for(skill, np.r_[view.p_world_object[:2], 0.0], np.r_[view.p_goal_xy, 0.0],
                            ch.width_m if ch else None, mouth_x_m=ch.mouth_x_m if ch else None)
    return SeenTask(need, L_hand, list(view.candidates), TaskTargets(view.p_world_object, view.p_goal_xy), fields)


def cloud_identities(cell: ToolUseCell, clouds: list) -> list[int | None]:
    """The cell's tracker identity of each cloud (the candidate at its highest point, the
    handle's top), for judging the choice; None for a cloud on no candidate."""
    return [cell.candidate_at(c.points_world[int(np.argmax(c.points_world[:, 2]))], tol_m=0.03) for c in clouds]

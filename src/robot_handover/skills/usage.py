"""What the planner needs from a skill for one tool and one manipulandum pose (layer 4).

:func:`skill_for` is the seam to grasp and presentation planning (paper 000 §II-D):
the contact area in the tool frame (its bounding-box centre is the initial grasp
position, the part least likely to be the handle) and the start-of-use orientations
in the world, ``R_world_tool_usage = R_world_goal @ R_goal_tool_usage`` (§II-D3:
"R_tool.usage^world was obtained using R_manipulandum^world x R_tool.usage^manipulandum").

Skills are read from the user's skill store (``$HANDOVER_SKILLS_DIR`` when set, else
``$XDG_DATA_HOME/robot-handover/skills``, written by ``handover skills learn``), falling
back to the skills shipped in the ``data/`` folder beside this module.
"""

from __future__ import annotations

import functools
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from robot_handover.geometry.transforms import check_transform, make_T
from robot_handover.skills.io import load_skill
from robot_handover.skills.substitution import (
    Substitution,
    SubstitutionConfig,
    identity_substitution,
    novel_start_pose,
    substitute,
)
from robot_handover.skills.tasks import get_task
from robot_handover.skills.types import TaskSkill
from robot_handover.tools.model import ToolModel

Array = NDArray[np.float64]

SKILLS_ENV = "HANDOVER_SKILLS_DIR"
#: Step [rad] at which a continuous contact-pose class is enumerated.
CANDIDATE_STEP_RAD = float(np.deg2rad(15.0))


def shipped_skills_dir() -> Path:
    """The skills installed with the package (read only: nothing writes there)."""
    return Path(__file__).resolve().parent / "data"


def skills_dir() -> Path:
    """The user's skill store, where ``handover skills learn`` writes:
    ``$HANDOVER_SKILLS_DIR`` when set, else ``$XDG_DATA_HOME/robot-handover/skills``
    (``~/.local/share/robot-handover/skills`` when XDG_DATA_HOME is unset)."""
    env = os.environ.get(SKILLS_ENV)
    if env:
        return Path(env)
    data = os.environ.get("XDG_DATA_HOME") or str(Path.home() / ".local" / "share")
    return Path(data) / "robot-handover" / "skills"


def learned_skill_path(task: str) -> Path:
    """Where ``handover skills learn`` stores the skill of ``task`` (JSON path)."""
    return skills_dir() / f"{task}.json"


def skill_path(task: str) -> Path:
    """The skill of ``task`` that is read (JSON path): the user's store's when it holds
    one (or ``$HANDOVER_SKILLS_DIR`` is set), else the one shipped with the package."""
    p = learned_skill_path(task)
    if os.environ.get(SKILLS_ENV) or p.exists():
        return p
    return shipped_skills_dir() / f"{task}.json"


@functools.lru_cache(maxsize=16)
def _load_cached(path: str, mtime_ns: int) -> TaskSkill:
    return load_skill(path)


def load_task_skill(task: str) -> TaskSkill:
    """The stored skill of ``task``.

    Raises:
        KeyError: unknown task (lists the known ones).
        FileNotFoundError: no skill learned yet for it (says how to learn it).
    """
    get_task(task)
    p = skill_path(task)
    if not p.exists():
        raise FileNotFoundError(
            f"no learned skill for task {task!r} at {p}; run `handover skills learn {task}` "
            f"(or set ${SKILLS_ENV} to a folder with {task}.json)"
        )
    return _load_cached(str(p), p.stat().st_mtime_ns)


@dataclass(frozen=True, eq=False)
class ToolUsage:
    """How a tool will be used for a task, for the grasp and presentation planners.

    Attributes:
        task: task name.
        tool_name: the tool.
        goal_frame: "world" or "manipulandum" (where the task's goal is defined).
        contact_points_tool: contact area (M, 3) [m] in the tool frame.
        contact_center_tool: centre of its bounding box (3,) [m] (paper 000 §II-D2).
        T_world_tool_candidates: start-of-use poses of the tool in the world (K, 4, 4),
            one per angle the contact-pose class allows (discrete angles, or a continuous
            range every 15 deg); the first is the learned start pose.
        symmetry_angles_rad: the class angle of each candidate (K,).
        alignment: "identity" (the source tool), "global" or "local".
        fitness: substitution score in [0, 1].
        reliable: the substitution passed its fitness threshold.
        T_world_tool_twins: the candidates' mirror twins (K, 4, 4): each turned half a turn
            about the tool's primary axis, where a substitute's shape and the task's motion
            allow it (``skills.mirror_twin``), else None; the planners try them only when
            no candidate can be presented.
        twin_reason: why there are twins or not.
    """

    task: str
    tool_name: str
    goal_frame: str
    contact_points_tool: Array
    contact_center_tool: Array
    T_world_tool_candidates: Array
    symmetry_angles_rad: Array
    alignment: str
    fitness: float
    reliable: bool
    T_world_tool_twins: Array | None = None
    twin_reason: str = ""

    @property
    def R_world_tool_candidates(self) -> Array:
        """Start-of-use orientations (K, 3, 3) in the world."""
        return self.T_world_tool_candidates[:, :3, :3]

    @property
    def R_world_tool_twins(self) -> Array | None:
        """The twins' orientations (K, 3, 3) in the world, or None."""
        return None if self.T_world_tool_twins is None else self.T_world_tool_twins[:, :3, :3]


def usage_from(
    skill: TaskSkill, sub: Substitution, T_world_manip: Array | None, step_rad: float = CANDIDATE_STEP_RAD,
    tool: ToolModel | None = None,
) -> ToolUsage:
    """Assemble a :class:`ToolUsage` from a skill and a substitution (see :func:`skill_for`);
    with ``tool`` (a substitute, not the skill's source tool) its mirror twins where
    ``skills.mirror_twin.twin_allowed``."""
    T_wm = np.eye(4) if T_world_manip is None else check_transform(T_world_manip, "T_world_manip")
    if skill.task_type.goal_frame == "world":
        T_world_goal = make_T(np.eye(3), T_wm[:3, 3])
    else:
        T_world_goal = T_wm
    T_goal_novel = novel_start_pose(skill, sub)
    cls = skill.contact_pose_class
    angles = cls.allowed_angles(step_rad)
    T_cand = np.stack([T_world_goal @ cls.rotation_about_axis(a) @ T_goal_novel for a in angles])
    pts = sub.contact_points_tool
    twins, twin_reason = None, "the skill's source tool (its class holds its symmetry)"
    if tool is not None and not is_source_tool(skill, tool):
        from robot_handover.skills.mirror_twin import T_TWIN, twin_allowed

        ok, twin_reason = twin_allowed(skill, tool, sub.R_source_novel)
        if ok:
            twins = T_cand @ T_TWIN
    return ToolUsage(
        task=skill.task,
        tool_name=sub.tool_name,
        goal_frame=skill.task_type.goal_frame,
        contact_points_tool=pts,
        contact_center_tool=sub.contact_center_tool,
        T_world_tool_candidates=T_cand,
        symmetry_angles_rad=angles,
        alignment=sub.alignment,
        fitness=sub.fitness,
        reliable=sub.reliable,
        T_world_tool_twins=twins,
        twin_reason=twin_reason,
    )


def is_source_tool(skill: TaskSkill, tool: ToolModel) -> bool:
    """True when ``tool`` is the skill's procedural source tool (a Workshop "hammer" has the
    same name as the procedural one but is a different tool)."""
    return tool.name == skill.source_tool and tool.source == "procedural"


@functools.lru_cache(maxsize=64)
def _substitution_cached(task: str, skill_id: int, tool_id: int, skill: TaskSkill, tool: ToolModel) -> Substitution:
    del task, skill_id, tool_id  # cache keys
    return substitute(skill, tool, SubstitutionConfig())


def skill_for(
    task: str,
    tool: ToolModel,
    manipulandum_pose: Array | None = None,
    skill: TaskSkill | None = None,
    allow_unreliable: bool = False,
) -> ToolUsage:
    """The usage of ``tool`` for ``task``: contact area (tool frame) and start-of-use
    orientation candidates (world frame) allowed by the contact-pose class.

    Args:
        task: a registered task name.
        tool: the tool to be handed over (the source tool, or a novel one: substituted).
        manipulandum_pose: ``T_world_manip`` (4, 4); None means the manipulandum frame is
            the world frame (enough for world-defined tasks such as stirring).
        skill: the skill to use; default: the store's skill for ``task``.
        allow_unreliable: return an unreliable substitution instead of raising.

    Raises:
        KeyError: unknown task. FileNotFoundError: no stored skill.
        ValueError: bad pose, or the substitution's fitness is below its threshold
            (unless ``allow_unreliable``).
    """
    get_task(task)
    skill = skill or load_task_skill(task)
    if skill.task != task:
        raise ValueError(f"skill is for task {skill.task!r}, asked for {task!r}")
    if is_source_tool(skill, tool):
        sub = identity_substitution(skill)
    else:
        sub = _substitution_cached(task, id(skill), id(tool), skill, tool)
    if not sub.reliable and not allow_unreliable:
        raise ValueError(
            f"substituting {tool.name!r} for {skill.source_tool!r} in task {task!r} is unreliable: "
            f"{sub.reason}"
        )
    return usage_from(skill, sub, manipulandum_pose, tool=tool)

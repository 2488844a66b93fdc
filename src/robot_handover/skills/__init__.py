"""Tool-use skills: learned from demonstrations, transferred to novel tools (layer 4).

Main entry points: :func:`robot_handover.skills.learn.learn_skill`,
:func:`robot_handover.skills.substitution.substitute`, :func:`skill_for` (for the
planners), :mod:`robot_handover.skills.io` (skill files). ``skill_for`` and the
substitution import Open3D, so they are loaded on first use.
"""

from __future__ import annotations

from typing import Any

from robot_handover.skills.tasks import TASKS, get_task, known_tasks
from robot_handover.skills.types import (
    ContactArea,
    ContactPoseClass,
    Demonstration,
    TaskSkill,
    TaskType,
    TrajectorySegment,
)

__all__ = [
    "TASKS",
    "ContactArea",
    "ContactPoseClass",
    "Demonstration",
    "TaskSkill",
    "TaskType",
    "ToolUsage",
    "TrajectorySegment",
    "get_task",
    "known_tasks",
    "skill_for",
]


def __getattr__(name: str) -> Any:
    if name in ("skill_for", "ToolUsage"):
        from robot_handover.skills import usage

        return getattr(usage, name)
    raise AttributeError(f"module 'robot_handover.skills' has no attribute {name!r}")

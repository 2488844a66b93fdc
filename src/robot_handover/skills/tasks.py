"""The task registry: the five tool-use tasks of paper 000 (Fig. 3) and their priors (layer 4).

The learner derives the task type from the demonstrations (pose change, frame of
reference); the registry holds what the data cannot decide alone:

* ``default_goal_frame``: used when the start orientations are equally consistent in
  the world and the manipulandum frame (e.g. a nail always upright in its block),
  from the paper's examples: stirring is world-defined ("stirring a pot of broth
  always requires a vertical tool orientation"), screw-driving follows the screw.
* ``contact_role``: the tool part role a person uses for the task with a typical
  tool; the evaluation's ground truth for the contact area on a novel tool, per pair
  where the use is improvised (see ``bench/bench_skills.py``).
* ``source_tool``: the procedural training tool (paper 000 Fig. 3, top row).
"""

from __future__ import annotations

from dataclasses import dataclass

from robot_handover.errors import UnknownNameError
from robot_handover.tools.designated import TASK_NAMES


@dataclass(frozen=True)
class TaskSpec:
    """One task of the registry.

    Attributes:
        name: task name.
        description: one line for help texts.
        source_tool: name of the procedural training tool.
        manipulandum: the manipulandum of the demonstration scene.
        default_goal_frame: "world" or "manipulandum", the tie-break for the frame test.
        contact_role: the part role of a typical tool that touches the manipulandum.
    """

    name: str
    description: str
    source_tool: str
    manipulandum: str
    default_goal_frame: str
    contact_role: str = "functional"


TASKS: dict[str, TaskSpec] = {
    "stir": TaskSpec("stir", "stir particles in a pot with the tool held vertically", "spoon", "pot", "world"),
    "push": TaskSpec("push", "push a block 12 cm along +x toward a goal", "spatula", "block", "world"),
    "cut": TaskSpec("cut", "cut a soft block along its target line", "knife", "soft_block", "manipulandum"),
    "knock": TaskSpec("knock", "knock a nail into a wooden block", "hammer", "nail", "manipulandum"),
    "screw": TaskSpec("screw", "drive a slotted screw (in a table or in a wall)", "screwdriver", "screw", "manipulandum"),
}


if tuple(TASKS) != TASK_NAMES:  # the tool model validates its designated tasks against TASK_NAMES
    raise ImportError(f"the task registry {tuple(TASKS)} and tools.designated.TASK_NAMES {TASK_NAMES} differ")


def known_tasks() -> list[str]:
    """Names of the registered tasks, in registry order."""
    return list(TASKS)


def get_task(name: str) -> TaskSpec:
    """The task called ``name``.

    Raises:
        KeyError: ``name`` is not a registered task; the message lists the known tasks.
    """
    try:
        return TASKS[name]
    except KeyError:
        raise UnknownNameError(f"unknown task {name!r}; known tasks: {', '.join(known_tasks())}") from None

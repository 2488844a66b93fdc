"""A tool's designated tasks: the uses it is made for (paper 000 §II-B: level I) (layer 2).

A :class:`~robot_handover.tools.model.ToolModel` carries its designated tasks in its
``designated_tasks`` field, set where the tool is made: each procedural builder states
its kind's, a Workshop Tools folder gets its kind's from
:data:`~robot_handover.tools.workshop.WORKSHOP_DESIGNATED_TASKS`, and a tool known by its
name only (a bare mesh, a Workshop folder not in that table) by the **name rule**
:func:`designated_tasks_from_name`: every word of :data:`DESIGNATED_TASKS` contained in
the last ``:``-separated segment of the lower-cased name adds its tasks, in the table's
order ("metal_spoon" -> ("stir",), "stubby_screwdriver" -> ("screw",)).
"""

from __future__ import annotations

#: The names of the tool-use tasks of paper 000 (Fig. 3), in the order of the task
#: registry :data:`robot_handover.skills.tasks.TASKS` (which checks that it holds these).
TASK_NAMES: tuple[str, ...] = ("stir", "push", "cut", "knock", "screw")

#: The designated use of a tool kind, by a word of the tool's name (the name rule).
DESIGNATED_TASKS: dict[str, tuple[str, ...]] = {
    "spoon": ("stir",), "ladle": ("stir",), "screwdriver": ("screw",), "knife": ("cut",),
    "hammer": ("knock",), "mallet": ("knock",), "spatula": ("push",),
}


def designated_tasks_from_name(name: str) -> tuple[str, ...]:
    """The designated tasks of a tool called ``name`` by the name rule (module docstring);
    empty when no word of :data:`DESIGNATED_TASKS` is in it."""
    word_of_name = name.lower().split(":")[-1]
    out: tuple[str, ...] = ()
    for word, tasks in DESIGNATED_TASKS.items():
        if word in word_of_name:
            out += tasks
    return out


def check_designated_tasks(tasks, who: str) -> tuple[str, ...]:
    """``tasks`` as a tuple of task names, each one of :data:`TASK_NAMES`.

    Raises:
        ValueError: ``tasks`` is a string or not iterable, or holds an unknown task name
            (``who`` and the known names are given).
    """
    if isinstance(tasks, str):
        raise ValueError(f"{who}: designated_tasks must be a sequence of task names, got the string {tasks!r}")
    try:
        out = tuple(tasks)
    except TypeError:
        raise ValueError(f"{who}: designated_tasks must be a sequence of task names, got {tasks!r}") from None
    bad = [t for t in out if t not in TASK_NAMES]
    if bad:
        raise ValueError(f"{who}: unknown designated task(s) {bad}; known tasks: {', '.join(TASK_NAMES)}")
    return out

"""``handover plan`` and the receiver's task: ``--task designated`` is the tool's designated task
(resolved as ``handover demo`` resolves it), the default of the strategies that need a task; the
plan says which task it resolved to, and a tool with none is refused with the known tasks named."""

from __future__ import annotations

import json

from robot_handover.cli.main import main
from robot_handover.skills.tasks import known_tasks


def _plan(argv: list[str], capsys, as_json: bool = True) -> tuple[int, dict | str]:
    rc = main(["plan", *argv, *(["--json"] if as_json else [])])
    out = capsys.readouterr().out
    return rc, json.loads(out) if as_json else out


def test_the_knife_without_a_task_is_planned_for_its_designated_task(capsys) -> None:
    rc, r = _plan(["--tool", "knife"], capsys)
    assert r["task"] == "cut" and r["task_resolved_from"] == "designated" and r["level"] == "I"
    assert r["request"]["task"] == "designated" and r["strategy"] == "task"
    # The knife lies too flat for a top-down grasp: refused for its grasp, no longer for the task.
    assert rc == 1 and r["failure"] == "grasp_infeasible" and "needs the receiver's task" not in r["reason"]
    rc, text = _plan(["--tool", "knife"], capsys, as_json=False)
    assert text.startswith("tool knife, task cut (the tool's designated task), strategy task, level I: NOT feasible")


def test_task_designated_for_the_screwdriver_is_screw(capsys) -> None:
    rc, r = _plan(["--tool", "screwdriver", "--task", "designated"], capsys)
    assert rc == 0 and r["feasible"] and r["task"] == "screw" and r["task_resolved_from"] == "designated"
    assert r["level"] == "I" and r["in_hand_adjustment_deg"] is not None
    # The same plan as asking for screw by name (the request and the timing aside).
    rc_s, r_s = _plan(["--tool", "screwdriver", "--task", "screw"], capsys)
    assert "task_resolved_from" not in r_s
    drop = ("request", "plan_time_s", "task_resolved_from")
    assert {k: v for k, v in r.items() if k not in drop} == {k: v for k, v in r_s.items() if k not in drop}
    # A strategy that needs no task plans without one unless asked, and resolves it when asked.
    rc, r = _plan(["--tool", "screwdriver", "--strategy", "safe"], capsys)
    assert r["task"] is None and "task_resolved_from" not in r
    rc, r = _plan(["--tool", "screwdriver", "--strategy", "typical", "--task", "designated"], capsys)
    assert r["task"] == "screw" and r["level"] == "I"


def test_a_tool_without_a_designated_task_is_a_clear_error_naming_the_known_tasks(capsys) -> None:
    for argv in (["--tool", "wrench"], ["--tool", "wrench", "--task", "designated", "--strategy", "auto"]):
        rc, r = _plan(argv, capsys)
        assert rc == 1 and not r["feasible"], argv
        assert r["reason"] == ("tool 'wrench' has no designated task; give the receiver's task with --task (known "
                               f"tasks: {', '.join(known_tasks())})")
    rc, text = _plan(["--tool", "wrench"], capsys, as_json=False)
    assert rc == 1 and text.startswith("tool wrench, task designated, strategy task, level -: NOT feasible: tool "
                                       "'wrench' has no designated task")

"""robot-handover: a robot hands a tool to a person so that the person can use it at once.

Layers (a lower one never imports a higher one): geometry, tools, perception, skills,
planning, control, robot, sim, episode, eval, cli (the README's Layout section).

The names a user starts from live here (``__all__``); each is imported from its layer on
first use (PEP 562), so ``import robot_handover`` stays fast and imports neither MuJoCo
nor Open3D::

    import robot_handover as rh

    cfg = rh.with_seed(rh.apply_preset(rh.default_config("demo"), "baseline"), 3)
    run = rh.run_scenario(cfg, out_dir="runs/seed3")      # one simulated episode
    print(run.record["success"], run.record["metrics"]["cycle_time_s"])

    plan = rh.plan_report(rh.PlanRequest("stubby_screwdriver", "screw"))   # no simulation
    print(rh.format_report(plan))

Running a handover: :func:`default_config`, :func:`apply_preset`, :func:`with_seed`,
:func:`run_scenario` (its :class:`RunOutput`), :class:`ScenarioConfig`. Plugging in a part
of one's own: :func:`register_release`, :func:`register_transport`, :func:`register_part`.
Tools: :func:`get_tool`, :func:`list_tools`, :func:`load_mesh_tool`,
:func:`load_workshop_tool`, :class:`ToolModel`. Planning without a cell: :func:`plan_report`,
:class:`PlanRequest`, :func:`format_report`. The parts' protocols: :class:`TransportController`
(:class:`TransportCommand`), :class:`ReleasePolicy` (:class:`ReleaseInputs`,
:class:`ReleaseCommand`), :class:`HandoverPlanner`, :class:`ToolLocator`
(:class:`ToolEstimate`), :class:`HandTracker`; the robot: :class:`RobotCell`,
:class:`CellMonitor`.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

__version__ = "0.1.0"

#: Each public name and the module it is imported from on first use.
_EXPORTS: dict[str, str] = {
    # running a handover
    "ScenarioConfig": "robot_handover.eval.scenarios",
    "RunOutput": "robot_handover.eval.scenarios",
    "default_config": "robot_handover.eval.scenarios",
    "apply_preset": "robot_handover.eval.scenarios",
    "with_seed": "robot_handover.eval.scenarios",
    "run_scenario": "robot_handover.eval.scenarios",
    # parts of one's own, selected by name like the shipped ones
    "register_part": "robot_handover.eval.parts_registry",
    "register_release": "robot_handover.eval.parts_registry",
    "register_transport": "robot_handover.eval.parts_registry",
    # tools
    "ToolModel": "robot_handover.tools.model",
    "get_tool": "robot_handover.tools.registry",
    "list_tools": "robot_handover.tools.registry",
    "load_mesh_tool": "robot_handover.tools.loaders",
    "load_workshop_tool": "robot_handover.tools.loaders",
    # planning without a cell (what ``handover plan`` runs)
    "PlanRequest": "robot_handover.eval.plan_report",
    "plan_report": "robot_handover.eval.plan_report",
    "format_report": "robot_handover.eval.plan_report",
    # the parts' protocols and what they exchange
    "TransportController": "robot_handover.control.parts",
    "TransportCommand": "robot_handover.control.parts",
    "ReleasePolicy": "robot_handover.control.parts",
    "ReleaseInputs": "robot_handover.control.parts",
    "ReleaseCommand": "robot_handover.control.parts",
    "HandoverPlanner": "robot_handover.planning.planner",
    "ToolLocator": "robot_handover.perception.locator",
    "ToolEstimate": "robot_handover.perception.locator",
    "HandTracker": "robot_handover.perception.hand_backends",
    # the robot
    "RobotCell": "robot_handover.robot.interface",
    "CellMonitor": "robot_handover.robot.interface",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> Any:
    """Import a public name from its module on first use (PEP 562) and keep it here."""
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'robot_handover' has no attribute {name!r}; public names: {', '.join(__all__)}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))


if TYPE_CHECKING:  # for type checkers and editors only; at run time the names come lazily
    from robot_handover.control.parts import (ReleaseCommand, ReleaseInputs, ReleasePolicy, TransportCommand,
                                              TransportController)
    from robot_handover.eval.parts_registry import register_part, register_release, register_transport
    from robot_handover.eval.plan_report import PlanRequest, format_report, plan_report
    from robot_handover.eval.scenarios import (RunOutput, ScenarioConfig, apply_preset, default_config, run_scenario,
                                               with_seed)
    from robot_handover.perception.hand_backends import HandTracker
    from robot_handover.perception.locator import ToolEstimate, ToolLocator
    from robot_handover.planning.planner import HandoverPlanner
    from robot_handover.robot.interface import CellMonitor, RobotCell
    from robot_handover.tools.loaders import load_mesh_tool, load_workshop_tool
    from robot_handover.tools.model import ToolModel
    from robot_handover.tools.registry import get_tool, list_tools

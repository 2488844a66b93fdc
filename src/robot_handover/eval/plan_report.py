"""One handover plan without a cell: what ``handover plan`` prints (issue: task-oriented
grasp and presentation, paper 000 §II-D/E, 001 §IV-D/§V-B).

:func:`plan_report` builds the robot's kinematics at the cell's mount, places the tool
as the cell lays it down (its adjusted frame, §II-D1, at the cell's nominal position
and yaw) unless a pose is given, runs one strategy and returns a JSON-ready dict.
Bad input (an unknown tool or task, a tool wider than the gripper everywhere, an
unreachable presentation) gives ``feasible: false`` with the reason, never an exception.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from robot_handover.errors import ConfigError
from robot_handover.geometry import R_from_axis_angle, make_T, quat_to_R

Array = NDArray[np.float64]

from robot_handover.sim.cell import CellConfig

_CELL = CellConfig()
#: The cell's nominal tool rest: position (x, y) [m], yaw [rad] (``CellConfig``).
NOMINAL_TOOL_XY_M = tuple(_CELL.tool_xy_m)
NOMINAL_TOOL_YAW_RAD = float(_CELL.tool_yaw_rad)
#: The cell's nominal resting palm of the receiver [m].
NOMINAL_PALM_M = tuple(_CELL.hand_rest_m)
TABLE_HEIGHT_M = float(_CELL.scene.table_height_m)
#: The task that stands for the tool's designated task (000 level I), as in ``handover demo``.
DESIGNATED = "designated"


@dataclass(frozen=True)
class PlanRequest:
    """What ``handover plan`` asks for.

    Attributes:
        tool: library name, ``workshop:<name>``, a Workshop folder or a mesh file.
        task: the receiver's next task (e.g. "screw"), :data:`DESIGNATED` for the tool's
            designated task (resolved once the tool is read, as ``handover demo`` resolves
            it: ``scenario_run.resolve``), or None.
        strategy: "task", "auto", "safe" or "typical".
        T_world_manipulandum: (4, 4) pose of the manipulandum (level III), or None.
        T_world_tool: (4, 4) pose of the tool on the table, or None for the cell's rest.
        p_world_palm: the receiver's palm (3,) [m].
        p_world_handover: a configured handover location (3,) [m], or None (001 §V-B:
            on the base→palm line at a safety distance).
        infer_parts: ignore the tool's part labels and infer handle / functional parts
            from its shape (:mod:`robot_handover.planning.handle_inference`). A mesh with
            no handle part is always inferred; a low-confidence inference is refused
            unless ``infer_parts`` confirms it (:mod:`robot_handover.planning.tool_prep`).
        table_height_m: table top height [m].
        units / mass_kg: a mesh file's units and the tool's known mass (see ``prepare_tool``).
    """

    tool: str
    task: str | None
    strategy: str = "task"
    T_world_manipulandum: Array | None = None
    T_world_tool: Array | None = None
    p_world_palm: tuple[float, float, float] = NOMINAL_PALM_M
    p_world_handover: tuple[float, float, float] | None = None
    infer_parts: bool = False
    table_height_m: float = TABLE_HEIGHT_M
    units: str | None = None
    mass_kg: float | None = None


def pose_from_text(text: str, name: str) -> Array:
    """``"x y z qw qx qy qz"`` (m, unit quaternion w first) → (4, 4).

    Raises:
        ValueError: not seven numbers, or a quaternion far from unit length (named).
    """
    try:
        v = np.array([float(s) for s in text.replace(",", " ").split()])
    except ValueError:
        raise ConfigError(f"{name}: expected 'x y z qw qx qy qz' (seven numbers), got {text!r}") from None
    if v.shape != (7,) or not np.all(np.isfinite(v)):
        raise ConfigError(f"{name}: expected 'x y z qw qx qy qz' (seven finite numbers), got {text!r}")
    n = float(np.linalg.norm(v[3:]))
    if abs(n - 1.0) > 1e-3:
        raise ConfigError(f"{name}: the quaternion (qw qx qy qz) must have unit length, got |q| = {n:.4f}")
    return make_T(quat_to_R(v[3:] / n), v[:3])


def rest_pose(tool, table_height_m: float = TABLE_HEIGHT_M, xy=NOMINAL_TOOL_XY_M, yaw=NOMINAL_TOOL_YAW_RAD) -> Array:
    """The tool lying in its adjusted frame at ``xy`` with ``yaw`` (as the cell lays it down)."""
    from robot_handover.planning.task_grasp import adjusted_tool_view

    R = R_from_axis_angle([0, 0, 1], yaw) @ adjusted_tool_view(tool)[1][:3, :3].T
    zmin = float(np.min(np.asarray(tool.mesh().vertices) @ R[2]))
    return make_T(R, [xy[0], xy[1], table_height_m - zmin])


def _unit(v: Array) -> list[float]:
    n = float(np.linalg.norm(v))
    return (np.asarray(v) / n).tolist() if n > 1e-12 else [0.0, 0.0, 0.0]


def _T(T: Array) -> list[list[float]]:
    return np.asarray(T, float).round(6).tolist()


_KIN_CACHE: dict = {}


def _kinematics(table_height_m: float):
    from robot_handover.kinematics.ik import DampedLeastSquaresIK
    from robot_handover.robot.description import RobotMount, kinematic_model

    key = round(table_height_m, 6)
    if key not in _KIN_CACHE:
        kin = kinematic_model(RobotMount((0.0, 0.0, table_height_m)))
        _KIN_CACHE[key] = (kin, DampedLeastSquaresIK(kin))
    return _KIN_CACHE[key]


def plan_report(req: PlanRequest) -> dict:
    """Plan one handover and describe it (see the module docstring for the fields)."""
    from robot_handover.planning.presentation import handle_centre_tool
    from robot_handover.planning.strategies import functional_centre_tool

    out: dict = {"tool": req.tool, "task": req.task, "strategy": req.strategy, "feasible": False, "reason": "",
                 "level": ""}
    tool = _prepared_tool(req, out)
    if tool is None:
        return out
    req = _resolved_task(req, tool, out)
    if req is None:
        return out
    ctx = _context(req, tool)
    grasp, pres = _plan(req, ctx, out)
    out["level"] = pres.level
    out["feasible"] = bool(grasp.feasible and pres.feasible)
    out["reason"] = "" if out["feasible"] else (pres.reason or grasp.reason)
    out["failure"] = "" if out["feasible"] else (grasp.failure if not grasp.feasible else pres.failure)
    out["T_world_tool_on_table"] = _T(ctx.T_world_tool)
    c_h = handle_centre_tool(tool)
    c_f = functional_centre_tool(tool)
    out["p_tool_handle"] = c_h.round(6).tolist()
    if grasp.feasible:
        out["grasp"] = _grasp_fields(grasp, pres)
    if pres.feasible:
        out["presentation"] = _presentation_fields(tool, pres, ctx.p_world_palm, c_h, c_f)
        out.update(_in_hand_fields(req, tool, pres.T_world_tool_present[:3, :3]))
    info = {k: v for k, v in pres.info.items() if isinstance(v, (str, int, float, bool)) and k != "grasp_fallback"}
    out["info"] = info
    return out


def _prepared_tool(req: PlanRequest, out: dict):
    """The request's tool prepared for planning (its inferred parts recorded in ``out``), or
    None with the reason in ``out``: an unknown strategy, tool or task."""
    from robot_handover.planning.strategies import STRATEGIES
    from robot_handover.planning.tool_prep import prepare_tool

    if req.strategy not in STRATEGIES:
        out["reason"] = f"unknown strategy {req.strategy!r}; known: {', '.join(STRATEGIES)}"
        return None
    try:
        tool = prepare_tool(req.tool, units=req.units, mass_kg=req.mass_kg, infer_parts=req.infer_parts)
    except (KeyError, FileNotFoundError, ValueError) as e:
        out["reason"] = e.args[0] if e.args else str(e)
        return None
    if "inferred_parts" in tool.info:
        out["inferred_parts"] = dict(tool.info["inferred_parts"])
    return tool


def _resolved_task(req: PlanRequest, tool, out: dict) -> PlanRequest | None:
    """``req`` with its task checked and :data:`DESIGNATED` resolved to the tool's designated
    task (``out["task"]`` that task, ``out["task_resolved_from"]`` "designated"), or None with
    the reason in ``out``: an unknown task, or a tool with no designated task."""
    from dataclasses import replace

    from robot_handover.planning.strategies import designated_task
    from robot_handover.skills.tasks import get_task, known_tasks

    if req.task == DESIGNATED:
        task = designated_task(tool)
        if task is None:
            out["reason"] = (f"tool {tool.name!r} has no designated task; give the receiver's task with --task "
                             f"(known tasks: {', '.join(known_tasks())})")
            return None
        out.update(task=task, task_resolved_from=DESIGNATED)
        return replace(req, task=task)
    if req.task is not None:
        try:
            get_task(req.task)
        except KeyError as e:
            out["reason"] = e.args[0] if e.args else str(e)
            return None
    return req


def _context(req: PlanRequest, tool):
    """The planning context: the robot at the cell's mount, the tool at the requested pose or
    at the cell's rest, the receiver's palm and handover location."""
    from robot_handover.planning.planner import PlanningContext

    kin, ik = _kinematics(req.table_height_m)
    T_wt = rest_pose(tool, req.table_height_m) if req.T_world_tool is None else np.asarray(req.T_world_tool, float)
    return PlanningContext(tool, T_wt, np.asarray(req.p_world_palm, float),
                           None if req.p_world_handover is None else np.asarray(req.p_world_handover, float),
                           req.table_height_m, kin, ik, req.task, req.T_world_manipulandum)


def _plan(req: PlanRequest, ctx, out: dict):
    """The strategy's grasp and presentation plans; the planning time [s] goes into ``out``."""
    from robot_handover.planning.strategies import make_strategy

    planner = make_strategy(req.strategy, req.T_world_manipulandum)
    t0 = time.perf_counter()
    grasp, pres = planner.plan(ctx)
    out["plan_time_s"] = time.perf_counter() - t0
    return grasp, pres


def _grasp_fields(grasp, pres) -> dict:
    """The report's ``grasp``: the TCP at the grasp and pre-grasp, where it holds the tool."""
    return {"T_world_ee": _T(grasp.T_world_tcp_grasp), "T_world_ee_pregrasp": _T(grasp.T_world_tcp_pregrasp),
            "p_tool_grasp": np.asarray(grasp.T_tool_tcp[:3, 3]).round(6).tolist(),
            "T_tool_ee": _T(grasp.T_tool_tcp), "width_m": grasp.width_m, "part": grasp.part,
            "fallback": str(pres.info.get("grasp_fallback", ""))}


def _presentation_fields(tool, pres, p_world_palm: Array, c_h: Array, c_f: Array) -> dict:
    """The report's ``presentation``: the poses, the handover location, the handle's and the
    functional part's directions (from the centres ``c_h``, ``c_f`` (3,) [m, tool frame]),
    the constraints and the hazard angle toward the palm (3,) [m]."""
    from robot_handover.planning.strategies import hazard_angle_deg

    R = pres.T_world_tool_present[:3, :3]
    return {"T_world_tool": _T(pres.T_world_tool_present), "T_world_ee": _T(pres.T_world_tcp_present),
            "p_world_handover": np.asarray(pres.p_world_handover).round(6).tolist(),
            "d_world_handle": _unit(R @ (c_h - c_f)), "d_world_functional": _unit(R @ (c_f - c_h)),
            "constraints": dict(pres.constraints),
            "hazard_angle_deg": hazard_angle_deg(tool, pres.T_world_tool_present, p_world_palm)}


def _in_hand_fields(req: PlanRequest, tool, R_world_tool: Array) -> dict:
    """``in_hand_adjustment_deg`` from the presented orientation (3, 3) to the task's start of
    use (None without a task), or ``in_hand_note`` when there is no skill to measure against."""
    from robot_handover.planning.in_hand import usage_adjustment_deg

    out: dict = {"in_hand_adjustment_deg": None}
    if req.task is not None:
        from robot_handover.skills.usage import skill_for

        try:
            u = skill_for(req.task, tool, req.T_world_manipulandum)
            out["in_hand_adjustment_deg"] = usage_adjustment_deg(u, R_world_tool)
        except (KeyError, FileNotFoundError, ValueError) as e:
            out["in_hand_note"] = f"no skill to measure against: {e.args[0] if e.args else e}"
    return out


def _failure_tag(r: dict) -> str:
    """`` (failure)`` of an infeasible plan, or "" for a request refused before planning (an
    unknown tool or task, no designated task)."""
    return f" ({r['failure']})" if r.get("failure") else ""


def format_report(r: dict) -> str:
    """A few human-readable lines of a :func:`plan_report` dict."""
    task = f"{r['task']} (the tool's designated task)" if r.get("task_resolved_from") == DESIGNATED else r["task"]
    lines = [f"tool {r['tool']}, task {task}, strategy {r['strategy']}, level {r['level'] or '-'}: "
             + ("feasible" if r["feasible"] else f"NOT feasible{_failure_tag(r)}: {r['reason']}")]
    if "inferred_parts" in r:
        ip = r["inferred_parts"]
        lines.append(f"parts inferred from the shape (confidence {ip['confidence']:.2f}): {ip['reason']}")
    if "grasp" in r:
        g = r["grasp"]
        lines.append(f"grasp at p_tool_grasp {np.round(g['p_tool_grasp'], 3).tolist()} m on {g['part']!r}, "
                     f"width {1000 * g['width_m']:.0f} mm" + (f"; {g['fallback']}" if g["fallback"] else ""))
    if "p_tool_handle" in r:
        lines.append(f"receiver holds p_tool_handle {np.round(r['p_tool_handle'], 3).tolist()} m")
    if "presentation" in r:
        p = r["presentation"]
        lines.append(f"present at {np.round(p['p_world_handover'], 3).tolist()} m, handle toward "
                     f"{np.round(p['d_world_handle'], 2).tolist()}, hazard angle {p['hazard_angle_deg']:.0f} deg")
        if r.get("in_hand_adjustment_deg") is not None:
            lines.append(f"in-hand adjustment to the start of use: {r['in_hand_adjustment_deg']:.1f} deg")
    if "plan_time_s" in r:
        lines.append(f"planned in {1000 * r['plan_time_s']:.0f} ms")
    return "\n".join(lines)


__all__ = ["PlanRequest", "plan_report", "format_report", "pose_from_text", "rest_pose"]

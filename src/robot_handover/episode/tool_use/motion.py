"""Joint motions of the tool-use executor, ticked on the cell one control period at a time
(paper 004 §III-D: position control in joint space, fifth-order segments)."""

from __future__ import annotations

from typing import Callable

import numpy as np
from numpy.typing import NDArray

from robot_handover.planning.tool_use.skills import quintic
from robot_handover.robot.tool_use import ToolUseWorld

Array = NDArray[np.float64]
#: A joint trajectory: time since its start [s] -> (positions (6,) [rad], velocities (6,) [rad/s]).
Trajectory = Callable[[float], tuple[Array, Array]]


def run_trajectory(cell: ToolUseWorld, traj: Trajectory, duration_s: float, contact_watch: str | None = None) -> int:
    """Command ``traj`` for ``duration_s`` [s] (at least one control period), one set-point a
    tick; returns the ticks with a robot contact on scene parts ``contact_watch*``."""
    n = int(round(duration_s / cell.control_dt))
    hits = 0
    t0 = cell.time()
    for _ in range(max(n, 1)):
        q, dq = traj(cell.time() - t0)
        cell.command_joint_setpoint(q, dq)
        cell.step()
        if contact_watch is not None and cell.robot_contacts(contact_watch):
            hits += 1
    return hits


def hold(cell: ToolUseWorld, duration_s: float) -> None:
    """Keep the arm's last position command for ``duration_s`` [s]."""
    q_cmd = cell.joint_state().q_cmd
    run_trajectory(cell, lambda t: (q_cmd, np.zeros(6)), duration_s)


def gripper(cell: ToolUseWorld, close: float, duration_s: float = 0.8) -> None:
    """Command the gripper (0 open, 1 closed) and wait ``duration_s`` [s]."""
    cell.command_gripper(close)
    hold(cell, duration_s)


def move_joints(cell: ToolUseWorld, q_goal: Array, duration_s: float, contact_watch: str | None = None) -> int:
    """Fifth-order joint segment (§III-D) of ``duration_s`` [s] from the last command to
    ``q_goal`` (6,) [rad], its velocity (central differences, 1 ms) fed forward.

    Returns the control ticks with a robot contact on scene parts ``contact_watch*``.
    """
    q0 = cell.joint_state().q_cmd
    q1 = np.asarray(q_goal, float)
    h = 1e-3

    def at(t: float) -> tuple[Array, Array]:
        q = quintic(q0, q1, duration_s, t)
        dq = (quintic(q0, q1, duration_s, t + h) - quintic(q0, q1, duration_s, max(t - h, 0.0))) / (h + min(t, h))
        return q, dq

    return run_trajectory(cell, at, duration_s, contact_watch)

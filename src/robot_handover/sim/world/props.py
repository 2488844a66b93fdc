"""Task-prop fixture: paper 000's level III props of :mod:`robot_handover.sim.task_props`."""

from __future__ import annotations

from dataclasses import dataclass

import mujoco


@dataclass(frozen=True)
class PropsParams:
    """Which props stand on which table.

    Attributes:
        names: prop names (keys of :data:`robot_handover.sim.task_props.PROPS`).
        table_height_m: height of the table top they stand on [m].
    """

    names: tuple[str, ...]
    table_height_m: float


def add_task_props(spec: mujoco.MjSpec, params: PropsParams) -> None:
    """Add the props (static bodies ``prop/<name>``) to the world body."""
    from robot_handover.sim.task_props import add_props

    add_props(spec, tuple(params.names), params.table_height_m)

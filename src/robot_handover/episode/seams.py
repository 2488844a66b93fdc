"""What an episode needs besides the robot: where the tool is, and (optionally) a monitor.

A :class:`ToolLocator` answers "where is the tool?" — from the simulator's ground
truth, or from RGB-D perception. A :class:`CellMonitor` gives ground-truth values
for the record and reports safety violations; on a real robot it is backed by
the safety system (or absent).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from robot_handover.robot.interface import RobotCell
from robot_handover.tools.model import ToolModel

Array = NDArray[np.float64]


@dataclass(frozen=True)
class ToolEstimate:
    """Result of locating the tool: ``ok`` with its pose ``T_world_tool`` (4, 4), or a
    ``reason`` why not; ``info`` holds quality numbers (fitness, rmse, timings)."""

    ok: bool
    T_world_tool: Array = field(default_factory=lambda: np.eye(4))
    reason: str = ""
    info: dict = field(default_factory=dict)


class ToolLocator(Protocol):
    def locate(self, cell: RobotCell, tool: ToolModel) -> ToolEstimate: ...


class CellMonitor(Protocol):
    """Ground truth for evaluation and a safety check, sampled every control tick."""

    def sample(self) -> dict[str, float]:
        """Scalars for the trace (e.g. receiver load [N], robot-receiver distance [m])."""

    def tool_pose(self) -> Array | None:
        """The tool's true pose (4, 4) or None when unknown."""

    def palm_pose(self) -> Array | None:
        """The receiver's true palm pose (4, 4) or None."""

    def violation(self) -> tuple[str, str] | None:
        """(failure reason, detail) when safety is violated (e.g. robot touches the person)."""

    def receiver_holds_tool(self) -> bool | None:
        """Whether the receiver holds the tool (None when unknown)."""

    def tool_dropped(self) -> bool | None:
        """Whether the tool fell (None when unknown)."""

    def summary(self) -> dict[str, float]:
        """Metrics at the end of the episode (e.g. minimum robot-receiver distance [m])."""

"""Plan values passed from planning to the episode (layer 5)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from robot_handover.refusal import Refusal, reason_of

Array = NDArray[np.float64]


@dataclass(frozen=True)
class GraspPlan:
    """A grasp of the tool lying in the cell.

    Attributes:
        feasible: whether the grasp can be executed; ``reason`` says why not (the text of
            ``refusal``, or a text that combines several refusals).
        T_world_tcp_grasp: TCP pose at the grasp (4, 4).
        T_world_tcp_pregrasp: TCP pose above it, before descending (4, 4).
        T_tool_tcp: the TCP in the tool frame at the grasp (4, 4): fixed while held.
        width_m: the tool's width between the pads at the grasp [m].
        part: name of the tool part between the pads.
        q_grasp: joint solution at the grasp (6,) [rad] or None.
        failure: when infeasible, the episode failure it maps to ("grasp_infeasible",
            "ik_failed", ...).
        refusal: when infeasible, why, typed: code reads ``refusal.code`` (e.g.
            ``RefusalCode.TOO_FLAT``), never ``reason``; None for a feasible plan.
    """

    feasible: bool
    reason: str = ""
    failure: str = "grasp_infeasible"
    T_world_tcp_grasp: Array = field(default_factory=lambda: np.eye(4))
    T_world_tcp_pregrasp: Array = field(default_factory=lambda: np.eye(4))
    T_tool_tcp: Array = field(default_factory=lambda: np.eye(4))
    width_m: float = 0.0
    part: str = ""
    q_grasp: Array | None = None
    info: dict = field(default_factory=dict)
    refusal: Refusal | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "reason", reason_of(self.refusal, self.reason))


@dataclass(frozen=True)
class PresentationPlan:
    """How the tool is presented to the receiver.

    Attributes:
        feasible: whether the presentation pose is reachable; ``reason`` says why not (the
            text of ``refusal``, or a text that combines several refusals).
        T_world_tool_present: the tool's pose at the handover (4, 4).
        T_world_tcp_present: the TCP pose at the handover (4, 4).
        p_world_handover: the handover location (3,) [m] (the handle centre there).
        q_present: joint solution (6,) [rad] or None.
        strategy: which rule made the plan.
        level: the task-oriented handover level ("I", "II", "III") or "" when not task-oriented.
        constraints: what the transport must keep on the way, e.g. ``{"z_rotation_only": True,
            "straight_line": True}`` (paper 001 §V-B).
        failure: when infeasible, the episode failure it maps to ("unreachable", ...).
        refusal: when infeasible, why, typed: code reads ``refusal.code`` (e.g.
            ``RefusalCode.OUT_OF_REACH``, ``RefusalCode.NO_TRACKABLE_WAY``), never
            ``reason``; None for a feasible plan.
    """

    feasible: bool
    reason: str = ""
    T_world_tool_present: Array = field(default_factory=lambda: np.eye(4))
    T_world_tcp_present: Array = field(default_factory=lambda: np.eye(4))
    p_world_handover: Array = field(default_factory=lambda: np.zeros(3))
    q_present: Array | None = None
    strategy: str = "handle_first"
    level: str = ""
    constraints: dict = field(default_factory=dict)
    failure: str = "unreachable"
    info: dict = field(default_factory=dict)
    refusal: Refusal | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "reason", reason_of(self.refusal, self.reason))

"""What the checks at every grasp position share (:class:`GraspScene`), the outcome of the
checks at one position (:class:`GraspCheck`) and the grasp plans at a TCP position that
passed them, with their IK solutions (:mod:`robot_handover.planning.task_grasp`)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from robot_handover.geometry import make_T
from robot_handover.kinematics.ik import DampedLeastSquaresIK
from robot_handover.planning.plans import GraspPlan
from robot_handover.planning.task_grasp.config import TaskGraspConfig
from robot_handover.planning.task_grasp.frame import AdjustedFrame, _part_at
from robot_handover.refusal import Refusal, RefusalCode, reason_of
from robot_handover.tools.model import ToolModel

Array = NDArray[np.float64]


@dataclass(frozen=True)
class GraspCheck:
    """Outcome of the checks at one axis position ``s_m`` [m]: ``ok`` or the ``reason``;
    ``check`` names the check that refused ("handle", "receiver", "end", "material",
    "flat", "wide", "wedge", "opening", "slide", "body", "ik"). ``refusal``: the typed
    refusal where the search reads it (too flat, no IK solution); ``reason`` is then its
    text. ``failure``: the episode failure it maps to."""

    s_m: float
    ok: bool
    reason: str = ""
    width_m: float = 0.0
    failure: str = "grasp_infeasible"
    plans: tuple = field(default_factory=tuple)
    check: str = ""
    refusal: Refusal | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "reason", reason_of(self.refusal, self.reason))


@dataclass(frozen=True, eq=False)
class GraspScene:
    """What the checks at every position along the axis share.

    Attributes:
        tool: the tool; T_world_tool: its pose (4, 4); frame: its adjusted frame there.
        table_height_m: the table top's height [m].
        ik: the IK solver; q_seed: its seed (6,) [rad] for the pre-grasp, or None.
        max_opening_m: the gripper's opening [m]; cfg: the settings.
    """

    tool: ToolModel
    frame: AdjustedFrame
    T_world_tool: Array
    table_height_m: float
    ik: DampedLeastSquaresIK
    max_opening_m: float
    cfg: TaskGraspConfig
    q_seed: Array | None


def _grasps_at(scene: GraspScene, T_world_tool_settled: Array, p: Array, x_world: Array, R_tilt: Array, s: float,
               width: float, info: dict, kind: str) -> GraspCheck:
    """The grasp plans at TCP position ``p`` (3,) [m] with TCP x = +-``x_world`` (3,), the
    approach straight down turned by ``R_tilt`` (3, 3), both signs that have an IK solution
    for the pre-grasp and the grasp; ``T_tool_tcp`` relative to the tool as it will settle
    in the pads (``T_world_tool_settled``)."""
    tool, T_world_tool, ik, cfg, q_seed = scene.tool, scene.T_world_tool, scene.ik, scene.cfg, scene.q_seed
    plans = []
    for sign in (1.0, -1.0):
        x_tcp = sign * x_world
        z_ee = np.array([0.0, 0.0, -1.0])
        R = R_tilt @ np.column_stack([x_tcp, np.cross(z_ee, x_tcp), z_ee])
        T_grasp = make_T(R, p)
        T_pre = make_T(R, p + [0.0, 0.0, cfg.pregrasp_height_m])
        sol_pre = ik.solve(T_pre, None if q_seed is None else [q_seed])
        if not sol_pre.ok:
            continue
        sol = ik.solve(T_grasp, [sol_pre.q])
        if not sol.ok:
            continue
        part = _part_at(tool, T_world_tool, p, cfg.n_samples)
        plans.append(GraspPlan(True, "", "", T_world_tcp_grasp=T_grasp, T_world_tcp_pregrasp=T_pre,
                               T_tool_tcp=np.linalg.inv(T_world_tool_settled) @ T_grasp, width_m=width, part=part,
                               q_grasp=sol.q, info={"q_pregrasp": sol_pre.q, "s_m": s, "sign": sign, **info}))
    if not plans:
        return GraspCheck(s, False, width_m=width, failure="ik_failed", check="ik", refusal=Refusal(
            RefusalCode.IK_FAILED, f"no inverse-kinematics solution for {kind} grasp at {np.round(p, 3).tolist()}"))
    return GraspCheck(s, True, "", width, "", tuple(plans))

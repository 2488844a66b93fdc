"""What the presentation planner is asked (:class:`PresentationRequest`), what it derives
from that once per search (:class:`_Setup`: the grasps worth trying, their lift poses, the
handover locations, the receiver's handle and body) and the tally of its refusals
(:class:`_Tally`) (:mod:`robot_handover.planning.presentation`)."""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Callable

import numpy as np
from numpy.typing import NDArray

from robot_handover.geometry import angle_between_rotations
from robot_handover.kinematics.ik import DampedLeastSquaresIK
from robot_handover.planning.plans import GraspPlan
from robot_handover.planning.presentation.config import PresentationConfig
from robot_handover.planning.presentation.hand_clearance import _handle_geometry
from robot_handover.planning.presentation.orientation import _hull_and_handle
from robot_handover.planning.presentation_refusals import no_grasp_refusal, out_of_reach_refusal
from robot_handover.planning.receiver_hand import HandleGeometry, default_receiver_body
from robot_handover.refusal import Refusal
from robot_handover.tools.model import ToolModel

Array = NDArray[np.float64]

#: Refusals on the way kept in a plan's info (``refused_on_way_reasons``).
_N_REASONS = 6


@dataclass(frozen=True, eq=False)
class PresentationRequest:
    """The arguments of :func:`~robot_handover.planning.presentation.search.plan_presentation`
    (documented there), as one value: the tool and its grasps, the use orientations, the
    handover location, the robot (IK, base, shoulder, joint speeds) and the receiver (palm,
    body), the strategy's rules and the planner's settings."""

    tool: ToolModel
    T_world_tool_desk: Array
    grasps: list[GraspPlan]
    R_world_use: Array
    p_world_handover: Array
    table_height_m: float
    ik: DampedLeastSquaresIK
    strategy: str
    level: str = ""
    config: PresentationConfig = PresentationConfig()
    admissible: Callable[[Array, Array], bool] | None = None
    p_world_shoulder: Array | None = None
    max_reach_m: float = 0.85
    constraints: dict | None = None
    q_home: Array | None = None
    p_world_base: Array | None = None
    admissible_on_way: Callable[[Array], bool] | None = None
    dq_max: Array | None = None
    p_world_palm: Array | None = None
    p_world_receiver_body: Array | None = None


@dataclass(frozen=True, eq=False)
class _Setup:
    """What one search derives from its request before trying candidates.

    Attributes:
        req: the request; cfg: its settings; cfg_retract: the same with the wrist kept
            ``present_wrist_singular_rad`` from its singularity (the retreat's check).
        cons / z_only: the transport's constraints (a copy) and whether it turns in place only.
        dq_lim: joint speed limits (6,) [rad/s]; p_h: the handover location (3,) [m].
        R_use: the use orientations (K, 3, 3); hull_tool (N, 3) [m] and c_tool_handle (3,)
            [m]: the tool's hull and handle centre in the tool frame.
        T_tool_tcps: each grasp's tool-in-gripper transform (4, 4); distinct: the indices
            of the grasps that differ from every earlier one.
        handle / p_body: the receiver's view of the handle and its body (3,) [m] (None
            without a palm or a handle).
        locations: the handover location and its raised copies within reach (3,) [m] each.
        lifts: the lift pose and configuration of each grasp tried (None: no IK), cached.
    """

    req: PresentationRequest
    cfg: PresentationConfig
    cfg_retract: PresentationConfig
    cons: dict
    z_only: bool
    dq_lim: Array
    p_h: Array
    R_use: Array
    hull_tool: Array
    c_tool_handle: Array
    T_tool_tcps: list[Array]
    distinct: list[int]
    handle: HandleGeometry | None
    p_body: Array | None
    locations: list[Array]
    lifts: dict[int, tuple[Array, Array] | None] = field(default_factory=dict)

    def lift(self, gi: int) -> tuple[Array, Array] | None:
        """The TCP pose (4, 4) ``lift_height_m`` above grasp ``gi`` and its IK configuration
        (6,) [rad], seeded by the grasp's; None without an IK solution (cached)."""
        if gi not in self.lifts:
            g = self.req.grasps[gi]
            T_l = g.T_world_tcp_grasp.copy()
            T_l[2, 3] += self.cfg.lift_height_m
            sol = self.req.ik.solve(T_l, [q for q in (g.q_grasp,) if q is not None] or None)
            self.lifts[gi] = (T_l, sol.q) if sol.ok else None
        return self.lifts[gi]

    def width_m(self, gi: int) -> float:
        """The tool's width between the pads at grasp ``gi`` [m]."""
        return float(self.req.grasps[gi].width_m)


@dataclass(eq=False)
class _Tally:
    """The refusals of one search: orientations breaking the strategy's rule (``refused``),
    IK failures per handover location (``fails_loc``) with the last (``last``), candidates
    refused at the presentation or on the way (``way_refused``) with the last
    (``last_way``) and the first ``_N_REASONS`` of them (``way_reasons``, kept in the plan's
    info)."""

    fails_loc: list[int]
    refused: int = 0
    way_refused: int = 0
    way_reasons: list[str] = field(default_factory=list)
    last: str = ""
    last_way: str = ""

    def refuse_way(self, why: str, where: str | None = None) -> None:
        """Count a candidate refused for ``why``; with ``where`` (deviation, candidate and
        grasp), keep the reason among the first ``_N_REASONS``."""
        self.way_refused += 1
        self.last_way = why
        if where is not None and len(self.way_reasons) < _N_REASONS:
            self.way_reasons.append(f"{where}: {why}")


def _request_refusal(req: PresentationRequest) -> Refusal | None:
    """Why the request cannot be planned at all (the handover location beyond the arm's
    reach from the shoulder, no grasp), or None."""
    out_of_reach = out_of_reach_refusal(req.p_world_handover, req.p_world_shoulder, req.max_reach_m)
    if out_of_reach is not None:
        return out_of_reach
    if not req.grasps:
        return no_grasp_refusal("no grasp to present from")
    return None


def _setup(req: PresentationRequest) -> _Setup:
    """The search's :class:`_Setup` for ``req`` (which has grasps)."""
    cfg = req.config
    cons = dict(req.constraints or {})
    dq_lim = np.full(6, np.pi) if req.dq_max is None else np.asarray(req.dq_max, float)
    p_h = np.asarray(req.p_world_handover, float)
    R_use = np.asarray(req.R_world_use, float).reshape(-1, 3, 3)
    H, c_h = _hull_and_handle(req.tool)
    # The tool-in-gripper transform held during the transport: the grasp's own
    # ``T_tool_tcp`` (a grasp planner that predicts how the tool settles in the pads gives
    # the settled one), which for a rigid grasp is T_world_tool_desk^-1 T_world_ee_grasp.
    T_tool_tcps = [np.asarray(g.T_tool_tcp, float) for g in req.grasps]
    hg = _handle_geometry(req.tool) if req.p_world_palm is not None else None
    return _Setup(req, cfg, replace(cfg, wrist_singular_rad=cfg.present_wrist_singular_rad), cons,
                  bool(cons.get("z_rotation_only")), dq_lim, p_h, R_use, H, c_h, T_tool_tcps,
                  _distinct_grasps(T_tool_tcps, cfg), hg, _receiver_body(req, hg), _locations(req, p_h))


def _distinct_grasps(T_tool_tcps: list[Array], cfg: PresentationConfig) -> list[int]:
    """Indices of the grasps (tool-in-gripper transforms (4, 4)) that differ from every
    earlier kept one by ``distinct_grasp_m`` or ``distinct_grasp_rad``."""
    distinct: list[int] = []
    for gi, T in enumerate(T_tool_tcps):
        if not any(np.linalg.norm(T[:3, 3] - T_tool_tcps[j][:3, 3]) < cfg.distinct_grasp_m
                   and angle_between_rotations(T[:3, :3], T_tool_tcps[j][:3, :3]) < cfg.distinct_grasp_rad
                   for j in distinct):
            distinct.append(gi)
    return distinct


def _receiver_body(req: PresentationRequest, handle: HandleGeometry | None) -> Array | None:
    """The receiver's upper body (3,) [m]: as given, else behind the palm
    (``receiver_hand.default_receiver_body``); None without a handle to hold."""
    if handle is None:
        return None
    if req.p_world_receiver_body is not None:
        return np.asarray(req.p_world_receiver_body, float)
    return default_receiver_body(req.p_world_palm, np.zeros(3) if req.p_world_base is None else req.p_world_base,
                                 req.table_height_m)


def _locations(req: PresentationRequest, p_h: Array) -> list[Array]:
    """The handover location ``p_h`` (3,) [m], then the same raised by each of
    ``handover_raise_m`` within the arm's reach from the shoulder."""
    locations = [p_h]
    for dz in req.config.handover_raise_m:
        p_up = p_h + np.array([0.0, 0.0, dz])
        if req.p_world_shoulder is None or float(np.linalg.norm(p_up - req.p_world_shoulder)) <= req.max_reach_m:
            locations.append(p_up)
    return locations

"""The whole choice of a tool for a task (paper 004 §II, §III-F, §III-G).

For a task the robot cannot do bare-handed (``ToolNeed`` from the cascaded search of
eq 6), each candidate object's cloud is segmented (handle, stick, head), its skeleton's
OPD compared with the hand's for that skill (eq 1, match when ``d > 1 - epsilon``), and
its stick checked for the augmentation (``l_T > L`` for Task A, eq 8; ``w_T < w_c`` and
``l_T > L`` for Task B, eq 9). Among the suitable ones, the best functional match wins;
on a tie, the smallest augmentation (the beta term of eq 4). Every outcome that hands
back no tool names why.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Sequence

import numpy as np

from robot_handover.planning.tool_use.augmentation import (
    StickConfig,
    ToolSegmentation,
    segment_tool,
    sufficient_length,
    sufficient_width,
)
from robot_handover.planning.tool_use.clouds import ObjectCloud
from robot_handover.planning.tool_use.hand_feature import hand_feature
from robot_handover.planning.tool_use.opd import OPDConfig, compute_opd, match_score, rasterise, skeleton_points

#: Reasons a selection can end with.
REASONS = ("tool_chosen", "no_tool_needed", "no_candidate", "all_unsuitable", "unreachable_with_longest_tool")


@dataclass(frozen=True)
class ToolNeed:
    """What the bare hand lacks for a task.

    Attributes:
        skill: the prior skill the task calls for.
        needed: whether a tool is needed at all (``Delta_min != 0``).
        length_shortfall_m: ``L`` (eq 8): how far the controlled point must reach beyond
            the hand [m]; for Task B the depth past the channel's mouth.
        channel_width_m: ``w_c`` for Task B, None for Task A.
        delta_min_m: ``Delta_min`` (eq 6): ``L`` for Task A, ``w_c - w_h`` for Task B [m].
        max_length_m: the longest stick the arm can still use [m] (beyond it the hand
            would have to come inside the arm's inner reach limit), None for no bound.
    """

    skill: str
    needed: bool
    length_shortfall_m: float
    channel_width_m: float | None = None
    delta_min_m: float = 0.0
    max_length_m: float | None = None


@dataclass(frozen=True)
class CandidateScore:
    """One candidate's assessment.

    Attributes:
        name: the cloud's name; d, d_x, d_z: functionality scores (see ``MatchScore``).
        shape_match: ``d > 1 - epsilon``.
        length_m, width_m: ``l_T``, ``w_T`` of its stick [m].
        size_ok: the stick gives the augmentation.
        suitable: shape and size both.
        why_not: empty when suitable, else the failed checks.
    """

    name: str
    d: float
    d_x: float
    d_z: float
    shape_match: bool
    length_m: float
    width_m: float
    size_ok: bool
    suitable: bool
    why_not: str


@dataclass(frozen=True)
class Selection:
    """Result of a selection.

    Attributes:
        reason: one of :data:`REASONS`.
        message: a sentence naming the outcome and its cause.
        chosen: index into the candidate list of the chosen tool, or None.
        candidates: every candidate's scores, in input order.
        segmentation: the chosen tool's segmentation (grasp point, axis, head), or None.
    """

    reason: str
    message: str
    chosen: int | None
    candidates: tuple[CandidateScore, ...] = field(default_factory=tuple)
    segmentation: ToolSegmentation | None = None

    @property
    def chosen_name(self) -> str | None:
        return None if self.chosen is None else self.candidates[self.chosen].name


def assess_candidate(
    cloud: ObjectCloud, need: ToolNeed, opd_config: OPDConfig = OPDConfig(), stick_config: StickConfig = StickConfig()
) -> tuple[CandidateScore, ToolSegmentation]:
    """Functionality and augmentation of one candidate for ``need``."""
    seg = segment_tool(cloud, stick_config)
    mask, origin = rasterise(seg.uv_body, opd_config.cell_m)
    skel = skeleton_points(mask, origin, opd_config.cell_m)
    desc = compute_opd(skel, opd_config)
    ms = match_score(hand_feature(need.skill, opd_config).opd, desc, opd_config)
    why = []
    if not ms.match:
        why.append(f"shape d={ms.d:.2f} <= 1-eps={1 - opd_config.epsilon:.2f}")
    size_ok = sufficient_length(seg.length_m, need.length_shortfall_m)
    if not size_ok:
        why.append(f"stick l_T={seg.length_m:.3f} m <= L={need.length_shortfall_m:.3f} m")
    if need.max_length_m is not None and seg.length_m >= need.max_length_m:
        size_ok = False
        why.append(f"stick l_T={seg.length_m:.3f} m >= L_max={need.max_length_m:.3f} m (the hand would come inside the arm's inner reach)")
    if need.channel_width_m is not None and not sufficient_width(seg.width_m, need.channel_width_m):
        size_ok = False
        why.append(f"stick w_T={seg.width_m:.3f} m >= w_c={need.channel_width_m:.3f} m")
    if not seg.handle_found:
        why.append("no handle cluster")
    suitable = ms.match and size_ok and seg.handle_found
    return (
        CandidateScore(cloud.name, ms.d, ms.d_x, ms.d_z, ms.match, seg.length_m, seg.width_m, size_ok, suitable, "; ".join(why)),
        seg,
    )


def select_tool(
    need: ToolNeed,
    clouds: Sequence[ObjectCloud],
    opd_config: OPDConfig = OPDConfig(),
    stick_config: StickConfig = StickConfig(),
) -> Selection:
    """Choose the tool for ``need`` among the presented candidates, or say why none."""
    if not need.needed:
        return Selection("no_tool_needed", f"{need.skill}: the task is within the hand's constraints (Delta_min = 0)", None)
    if len(clouds) == 0:
        return Selection("no_candidate", f"{need.skill}: a tool is needed (L={need.length_shortfall_m:.3f} m) but no candidate object is presented", None)
    scored = [assess_candidate(c, need, opd_config, stick_config) for c in clouds]
    cands = tuple(s for s, _ in scored)
    ok = [i for i, c in enumerate(cands) if c.suitable]
    if not ok:
        longest = max(c.length_m for c in cands)
        if longest <= need.length_shortfall_m:
            return Selection(
                "unreachable_with_longest_tool",
                f"{need.skill}: the target lies L={need.length_shortfall_m:.3f} m beyond the hand, longer than the longest "
                f"candidate's stick ({longest:.3f} m)",
                None,
                cands,
            )
        return Selection(
            "all_unsuitable",
            f"{need.skill}: none of {len(cands)} candidates has both the shape and the size: "
            + " | ".join(f"{c.name}: {c.why_not}" for c in cands),
            None,
            cands,
        )
    best = max(ok, key=lambda i: (round(cands[i].d, 3), -cands[i].length_m))
    c = cands[best]
    return Selection(
        "tool_chosen",
        f"{need.skill}: chose {c.name} (d={c.d:.2f}, l_T={c.length_m:.3f} m, w_T={c.width_m:.3f} m)",
        best,
        cands,
        scored[best][1],
    )

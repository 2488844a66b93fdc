"""Why a planner or a perception stage refused: a typed code and the human text.

A planner that finds no grasp or no presentation, or a perception stage that cannot
produce a value that may be used, answers with a :class:`Refusal`: a :class:`RefusalCode`
that code reads (``refusal.code is RefusalCode.TOO_FLAT``) and the ``detail`` people
read. The results and plans keep their ``reason`` string, derived from the refusal
(``str(refusal)``), so that what is printed and recorded stays as it was.

The codes are a ``StrEnum`` whose values are the tags the records have always shown
("pose_ambiguous", "too_flat", ...): a code compares equal to its tag and is written to
JSON as it. A perception stage's reason leads with its tag (``"pose_ambiguous: a
near-symmetric pose costs only ..."``, or the bare tag when there is no detail); a
planner's reason is its detail alone (``"tool 'spoon': where it fits the gripper it lies
too flat ..."``) — :attr:`RefusalCode.tagged` says which.

This module imports nothing from the project: every layer may use it.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import StrEnum


class RefusalCode(StrEnum):
    """What a planner or a perception stage refused for (each member is its tag)."""

    # Perception stages (robot_handover.perception): the reason leads with the tag.
    #: The depth image holds no finite, positive value.
    EMPTY_DEPTH = "empty_depth"
    #: No valid point fell inside the workspace box.
    EMPTY_WORKSPACE = "empty_workspace"
    #: RANSAC found no plane with enough inliers (no table in view).
    NO_TABLE = "no_table_plane"
    #: Nothing remained above the table after background subtraction.
    NO_OBJECT = "object_not_in_view"
    #: The best candidate is larger than the tool: it touches another object.
    TOUCHING = "touching_objects"
    #: Registration finished but failed the fitness / RMSE / free-space / support gates.
    POSE_UNRELIABLE = "pose_unreliable"
    #: Poses of a near-symmetric tool the view cannot tell apart: no pose is used.
    POSE_AMBIGUOUS = "pose_ambiguous"
    #: The object's cluster is too small or too short for a part profile.
    CLUSTER_TOO_SMALL = "cluster_too_small"
    #: The hand is not tracked.
    HAND_LOST = "hand_lost"
    #: The hand observation is older than the allowed latency.
    HAND_STALE = "hand_stale"

    # Grasp planners (robot_handover.planning): the reason is the detail alone.
    #: The tool has no handle part.
    NO_HANDLE = "no_handle"
    #: The tool has nothing but handle parts: no place to grasp away from the handle.
    ONLY_HANDLE = "only_handle"
    #: The tool stands: its primary axis is too steep for a top-down grasp.
    STANDS = "stands"
    #: No section beyond the handle is one piece of even width under the pads, or none exists.
    NO_SECTION = "no_section"
    #: Where the tool fits the gripper it lies too flat for the pads to hold its sides.
    TOO_FLAT = "too_flat"
    #: The gripper cannot squeeze hard enough there to keep the tool from turning out of
    #: the pads (its weight's lever about the closing axis, ``planning.grasp_hold``).
    WOULD_TURN = "would_turn"
    #: The tool is wider than the gripper opens (or than its finger tips allow) where it is grasped.
    TOO_WIDE = "too_wide"
    #: No inverse-kinematics solution for the grasp's pre-grasp or grasp pose.
    IK_FAILED = "ik_failed"
    #: No grasp passes the checks (the detail says which refused); on a presentation plan:
    #: no grasp to present from (``values["grasp_code"]`` names the grasp's refusal, when typed).
    NO_GRASP = "no_grasp"
    #: The safe strategy's keypoints (grasp, danger) give no grasp (001 §IV-D: e.g. no
    #: section next to the handle, or the danger straight above the grasp point).
    NO_KEYPOINT_GRASP = "no_keypoint_grasp"

    # Handover strategies and presentation planners (robot_handover.planning): the reason
    # is the detail alone.
    #: A task-oriented strategy was given no receiver's task.
    NO_TASK = "no_task"
    #: No usable skill for the task with this tool (an unknown task included).
    NO_SKILL = "no_skill"
    #: The handover location is beyond the arm's reach from the shoulder.
    OUT_OF_REACH = "out_of_reach"
    #: No inverse-kinematics solution for a presentation pose.
    PRESENT_IK_FAILED = "present_ik_failed"
    #: Presentations with an IK solution exist, but each is refused at the presentation (the
    #: arm's configuration, the wrist, the receiver's hand), on the way there or on the retreat.
    NO_TRACKABLE_WAY = "no_trackable_way"
    #: Every orientation within the allowed deviation breaks the strategy's rule (the hazard rule).
    BREAKS_RULE = "breaks_rule"

    @property
    def tagged(self) -> bool:
        """Whether this code's reason leads with the tag (the perception stages')."""
        return self in _TAGGED


#: The codes whose reasons lead with their tag: the perception stages'.
_TAGGED = frozenset({
    RefusalCode.EMPTY_DEPTH, RefusalCode.EMPTY_WORKSPACE, RefusalCode.NO_TABLE, RefusalCode.NO_OBJECT,
    RefusalCode.TOUCHING, RefusalCode.POSE_UNRELIABLE, RefusalCode.POSE_AMBIGUOUS, RefusalCode.CLUSTER_TOO_SMALL,
    RefusalCode.HAND_LOST, RefusalCode.HAND_STALE,
})


@dataclass(frozen=True)
class Refusal:
    """A refusal: its ``code``, the human ``detail`` and the numbers it was decided on.

    Attributes:
        code: what was refused for.
        detail: the human text; for a tagged code the part after ``"tag: "`` ("" for the
            bare tag), for a planner's code the whole reason.
        values: the quantities the check compared, by name with the unit in it (e.g.
            ``{"flip_margin": 0.004}``, ``{"contact_height_m": 0.003}``); informative only.
    """

    code: RefusalCode
    detail: str = ""
    values: dict[str, float | str] = field(default_factory=dict, compare=False)

    def __str__(self) -> str:
        """The reason as printed and recorded: ``"tag: detail"`` / ``"tag"`` for a tagged
        code, the detail alone for a planner's."""
        if not self.code.tagged:
            return self.detail
        return f"{self.code.value}: {self.detail}" if self.detail else self.code.value


def reason_of(refusal: Refusal | None, reason: str = "") -> str:
    """The reason string of a result: ``reason`` when given (a combined text), else the
    refusal's text, else ""."""
    if reason or refusal is None:
        return reason
    return str(refusal)

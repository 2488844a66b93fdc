"""Presentation configuration (paper 000 §II-E) and the handover position (001 §V-B).

The presented orientation of the tool is its start orientation of use,
``R_world_tool_usage = R_world_manipulandum R_manipulandum_tool_usage`` (from the skill,
:func:`robot_handover.skills.usage.skill_for`), so the receiver begins the task with
minimal in-hand adjustment. The tool is held rigidly, so the end-effector pose follows
from the fixed tool-in-gripper transform fixed at the grasp,

    T_world_ee = T_world_tool_present T_tool_ee,   T_tool_ee = T_world_tool_desk^-1 T_world_ee_grasp

(the paper writes the same relation the other way round, ``T_tool.present = T_ee.candidate
T_tool^ee``). Among the orientations the contact-pose class allows (the symmetry
candidates), the planner keeps the IK-feasible one with the smallest rotation from a use
orientation; candidates of equal deviation are ordered by the rotation they need from
the tool's orientation at the grasp (less arm motion). When no exact candidate is
reachable (or admissible, see ``admissible``), rotations of the candidates about the
world axes by growing angles (``deviation_step_rad`` up to ``max_deviation_rad``) are
tried in that order; the paper is silent on this case.

**Reachability of the way there** (the paper is silent; without it a candidate that is
IK-feasible at the end may need the wrist to pass its singularity on the way, and the
arm then lags its target). At each deviation level the IK-feasible candidates (up to
``n_ranked``) are ranked by the joint-space distance (largest joint change, as the
episode times a joint move) from the lift configuration, and each is accepted only if
the episode's motion to it tracks: the path is sampled (``path_samples`` points) as the
episode moves — a slerp/straight line from the lift pose to the presentation, or, with
``constraints["z_rotation_only"]``, first the re-orientation in place above the grasp
point and then a pure translation — and followed from the lift configuration with the
control-rate IK step (``ik.step``, as the episode's tracker); the candidate is refused
when the tracking residual exceeds ``path_tol_m`` / ``path_tol_rad``, when the wrist
comes within ``wrist_singular_rad`` of its singularity (q5 = 0 or pi), when the joint
speed the min-jerk timing asks for exceeds the arm's limit, or when the tool's lowest
point dips below the table on the way.

The handover position is where the receiver's hand will hold the tool: the handle
centre goes to the configured handover location or to the point on the base→palm line
at the safety distance (001 §V-B, :func:`robot_handover.planning.handle_first.handover_point`),
raised when needed so that the tool's lowest point clears the table. When no candidate
of a deviation level works there, the same location raised by ``handover_raise_m`` is
tried before the next deviation level (the use orientation is worth more than the height;
001's distance to the palm is horizontal and kept).

**The receiver's hand** (paper 000 is silent; 001 §V-B keeps the robot off the person):
the hand's volume, placed on the handle by the receiver's own rule
(:mod:`robot_handover.planning.receiver_hand`, the same functions the cell uses), is kept
``hand_gap_m`` from the robot's collision geometry at the presentation (approach and
closing), over the last samples of the way there and on the retreat with the gripper open,
which starts where the release left the TCP (``release_and_retract_way``: an along-axis
grasp opens with the hand's finger held in place, :mod:`robot_handover.planning.release_opening`).

The package, one concept a module:

- :mod:`~robot_handover.planning.presentation.config`: :class:`PresentationConfig`;
- :mod:`~robot_handover.planning.presentation.orientation`: the orientations tried and the
  tool placed at the handover location;
- :mod:`~robot_handover.planning.presentation.ways`: the TCP's ways there and back;
- :mod:`~robot_handover.planning.presentation.way_check`: the checks of a way, the
  joint-space turn;
- :mod:`~robot_handover.planning.presentation.robot_geometry`: the robot's bodies and
  collision geoms as the IK model poses them;
- :mod:`~robot_handover.planning.presentation.hand_clearance` and
  :mod:`~robot_handover.planning.presentation.waiting_hand`: the receiver's hand kept clear;
- :mod:`~robot_handover.planning.presentation.present_checks`: the checks of a candidate
  at the presentation itself;
- :mod:`~robot_handover.planning.presentation.request`: :class:`PresentationRequest` (the
  planner's arguments as one value) and what a search derives from it;
- :mod:`~robot_handover.planning.presentation.search`: :func:`plan_presentation`.
"""

# The package's names, and the private ones other modules and tests use.
from robot_handover.planning.presentation.config import PresentationConfig
from robot_handover.planning.presentation.orientation import handle_centre_tool, place_tool
from robot_handover.planning.presentation.ways import (
    release_and_retract_way,
    retract_way,
    retreat_points,
    way_kinds,
    way_name,
    way_to_presentation,
)
from robot_handover.planning.presentation.robot_geometry import (
    _ABOVE_TABLE,
    _HAND_CLEAR_ROOTS,
    _PAD_BODY_OFFSET_M,
    body_points,
    gripper_meets_arm,
    mujoco_body_id,
    robot_boxes,
    spheres_to_boxes,
    spheres_to_robot,
    tool_meets_arm,
)
from robot_handover.planning.presentation.hand_clearance import (
    gripper_limit_at,
    hand_robot_gap,
    hand_samples_world,
    palm_target,
)
from robot_handover.planning.presentation.way_check import check_joint_turn, check_way
from robot_handover.planning.presentation.request import PresentationRequest
from robot_handover.planning.presentation.search import plan_presentation, plan_presentation_for

__all__ = [
    PresentationConfig,
    "body_points",
    "check_joint_turn",
    "check_way",
    "gripper_limit_at",
    "gripper_meets_arm",
    "hand_robot_gap",
    "hand_samples_world",
    "handle_centre_tool",
    "mujoco_body_id",
    "palm_target",
    "place_tool",
    "plan_presentation",
    "plan_presentation_for",
    "release_and_retract_way",
    "retract_way",
    "retreat_points",
    "robot_boxes",
    "spheres_to_boxes",
    "spheres_to_robot",
    "tool_meets_arm",
    "way_kinds",
    "way_name",
    "way_to_presentation",
]

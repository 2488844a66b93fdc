"""The failure taxonomy of an episode. The first failure ends the episode and is recorded.

============================ =====================================================
``perception_failed``        the tool could not be located (or its pose is unreliable)
``grasp_infeasible``         no grasp fits the gripper or is kinematically possible
``ik_failed``                a planned robot pose has no inverse-kinematics solution
``unreachable``              the handover location is outside the robot's reach
``grasp_failed``             the gripper closed but does not hold the tool after lifting
``dropped``                  the tool left the gripper before the receiver held it
``pulled_out``               the receiver drew the tool out of the gripper before the robot
                             let go (it holds the tool: no drop, but no handover either)
``contact_with_receiver``    a robot link touched the receiver's hand or body
``contact_over_limit``       that contact pressed above the ISO/TS 15066 body-model limit
                             of the region it touched (``sim.contact_limits``)
``receiver_lost``            the receiver's hand stopped being tracked for too long
``transport_refused``        the transport controller rejected the planned motion
``timeout``                  a phase did not finish within its time limit
``released_without_receiver``  the gripper opened while nobody held the tool
``no_gesture``               the receiver never asked for the tool (no open palm); tool held
``receiver_cannot_grasp``    the receiver's hand closed on what it was offered but its
                             contacts do not pinch it (it cannot hold it there)
``robot_fault``              the robot's own state went stale (the joint state stopped
                             updating): the arm stops where it is, the tool held
``gripper_fault``            the gripper did not open when told to: the arm stops, the
                             tool still gripped, instead of retreating with it
``sensor_fault``             the wrist force reading drifted from the tool's measured
                             weight with nobody near the tool (a release on it could let
                             go with nobody holding): the arm stops, the tool held
============================ =====================================================
"""

from __future__ import annotations

from enum import StrEnum


class Failure(StrEnum):
    """An episode's failure reason (the table above). A ``StrEnum``: each member is its
    string value, so records, JSON and comparisons with the plain names keep working."""

    PERCEPTION_FAILED = "perception_failed"
    GRASP_INFEASIBLE = "grasp_infeasible"
    IK_FAILED = "ik_failed"
    UNREACHABLE = "unreachable"
    GRASP_FAILED = "grasp_failed"
    DROPPED = "dropped"
    PULLED_OUT = "pulled_out"
    CONTACT_WITH_RECEIVER = "contact_with_receiver"
    CONTACT_OVER_LIMIT = "contact_over_limit"
    RECEIVER_LOST = "receiver_lost"
    TRANSPORT_REFUSED = "transport_refused"
    TIMEOUT = "timeout"
    RELEASED_WITHOUT_RECEIVER = "released_without_receiver"
    NO_GESTURE = "no_gesture"
    RECEIVER_CANNOT_GRASP = "receiver_cannot_grasp"
    ROBOT_FAULT = "robot_fault"
    GRIPPER_FAULT = "gripper_fault"
    SENSOR_FAULT = "sensor_fault"

    def __repr__(self) -> str:
        # As its plain name, so that tallies keyed by reason print as they are written.
        return repr(self.value)


#: The reasons' names, in the table's order.
FAILURES: tuple[str, ...] = tuple(f.value for f in Failure)


def failure(reason: Failure | str) -> Failure:
    """``reason`` as a :class:`Failure`; an unknown name raises ValueError listing the known."""
    try:
        return Failure(reason)
    except ValueError:
        raise ValueError(f"unknown failure reason {reason!r}; known: {FAILURES}") from None


class EpisodeFailure(Exception):
    """Raised inside an episode to end it with ``reason`` (a :class:`Failure` or its name)."""

    def __init__(self, reason: Failure | str, detail: str = "") -> None:
        self.reason = failure(reason)
        super().__init__(f"{self.reason}: {detail}" if detail else str(self.reason))
        self.detail = detail

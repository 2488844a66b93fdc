"""The failure taxonomy of an episode. The first failure ends the episode and is recorded.

============================ =====================================================
``perception_failed``        the tool could not be located (or its pose is unreliable)
``grasp_infeasible``         no grasp fits the gripper or is kinematically possible
``ik_failed``                a planned robot pose has no inverse-kinematics solution
``unreachable``              the handover location is outside the robot's reach
``grasp_failed``             the gripper closed but does not hold the tool after lifting
``dropped``                  the tool left the gripper before the receiver held it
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
============================ =====================================================
"""

from __future__ import annotations

FAILURES: tuple[str, ...] = (
    "perception_failed",
    "grasp_infeasible",
    "ik_failed",
    "unreachable",
    "grasp_failed",
    "dropped",
    "contact_with_receiver",
    "contact_over_limit",
    "receiver_lost",
    "transport_refused",
    "timeout",
    "released_without_receiver",
    "no_gesture",
    "receiver_cannot_grasp",
    "robot_fault",
    "gripper_fault",
)


class EpisodeFailure(Exception):
    """Raised inside an episode to end it with ``reason`` (one of :data:`FAILURES`)."""

    def __init__(self, reason: str, detail: str = "") -> None:
        if reason not in FAILURES:
            raise ValueError(f"unknown failure reason {reason!r}; known: {FAILURES}")
        super().__init__(f"{reason}: {detail}" if detail else reason)
        self.reason = reason
        self.detail = detail

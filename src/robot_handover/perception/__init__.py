"""perception layer: point clouds, segmentation, registration, affordance keypoints, hand tracking.

Entry points: :func:`robot_handover.perception.registration.perceive_tool` (pose of a known
tool from one RGB-D frame), :func:`robot_handover.perception.keypoints.detect_affordances`
(danger / handle / grasp keypoints of an unknown object) and
:func:`robot_handover.perception.hand.hand_state` (the receiver's hand).
"""

"""Constants of an episode shared by its parts (runner, lift, carry, hand-off)."""

#: Peak over mean speed of a minimum-jerk profile (15/8): a move of length L at peak
#: speed v takes 1.875 L / v (defined with the profile, in ``geometry``).
from robot_handover.geometry import MIN_JERK_PEAK  # noqa: F401  (the episode's parts import it from here)

G = 9.81
#: Largest share of a joint's speed limit the joint-space lift and turn may use (the lift's
#: speeds and the turn's added; the arm follows joint commands exactly, no IK in the loop).
SPEED_SHARE_JOINT_TURN = 0.9
#: The opened gripper starts its retreat at this share of the full opening, once the pads
#: also clear the part they held by ``OPEN_CLEAR_PER_SIDE_M`` a side [-, m].
OPEN_ENOUGH_SHARE = 0.8
OPEN_CLEAR_PER_SIDE_M = 0.01
#: The carry's load median counts ticks whose commanded TCP acceleration is below this
#: [m/s^2] (:meth:`Episode._steady_carry`).
STEADY_ACCEL_M_S2 = 0.5

#: Oldest joint state the robot moves on [s] (5 control periods): older, the state has stopped
#: updating and every command would be computed from where the arm no longer is.
STALE_JOINT_STATE_S = 0.01

#: With a fixed compute budget, the charge for timing a motion on-line (the lift and turn's
#: joint-speed check, 10-30 ms measured on the 2-core workstation) [s].
MOTION_TIMING_BUDGET_S = 0.03

#: The release interlock's hand: at most this many fingers seen straight and pointing away
#: (``perception.hand.finger_extended``) count as a hand that holds [-]. One, for a hand
#: holding a handle with its index along it.
MAX_EXTENDED_FINGERS_HOLDING = 1

"""The simulated person who receives the tool: an articulated hand that holds by contact
(``hand_model``), the person's own view of a handle and of the giver near it (``handle``,
``giver_view``) and rules of where and how to take it (``behaviour``), receiver profiles
drawn from documented distributions (``population``) and the load its hand carries
(``load``); the physical person as its cell steps it, hand, rules and load together
(``physical_hand``); the proxy hand's shape and its own rule for taking a handle (``proxy_hand``,
``proxy_grasp``); where a receiver expects the handover (``handover_place``).

The person is a measuring instrument of the robot: nothing here imports the robot's
``planning``, ``control`` or ``episode`` layers (``tests/test_layers.py``).
"""

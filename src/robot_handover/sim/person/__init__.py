"""The simulated person who receives the tool: an articulated hand that holds by contact
(``hand_model``), the person's own view of a handle and rules of where and how to take it
(``handle``, ``behaviour``), receiver profiles drawn from documented distributions
(``population``) and the load its hand carries (``load``).

The person is a measuring instrument of the robot: nothing here imports the robot's
``planning``, ``control`` or ``episode`` layers (``tests/test_layers.py``).
"""

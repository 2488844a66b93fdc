"""Old home of the tool-use robot's kinematics, now
:mod:`robot_handover.episode.tool_use.kinematics`; its names stay importable from here.
A re-export only (tests/test_layers.py keeps it so)."""

from robot_handover.episode.tool_use.kinematics import Q_SEEDS, TableAwareIK, reach_ik, robot_kinematics  # noqa: F401

"""The names of the handover strategies of :mod:`robot_handover.planning.strategies` (layer 7).

A module of names only, so that the command line and the part registry
(:data:`robot_handover.eval.parts_registry.PLANNERS`) list the strategies without
importing the planners; :mod:`~robot_handover.planning.strategies` checks that its
planners are exactly these.
"""

from __future__ import annotations

#: The strategies, in the order the registry lists them: ``task`` (paper 000), ``auto``
#: (000 with 001's hazard rule), ``safe`` (001), ``typical`` (000 Fig. 4's baseline).
STRATEGIES: tuple[str, ...] = ("task", "auto", "safe", "typical")
#: The strategies that cannot plan without the receiver's task (000's task orientation).
TASK_ORIENTED_STRATEGIES: tuple[str, ...] = ("task", "auto")

"""robot-handover: a robot hands a tool to a person so that the person can use it at once.

Layers (a lower one never imports a higher one): geometry, tools, perception, skills,
planning, control, robot, sim, episode, eval, cli. See DESIGN.md in the repository.
"""

__version__ = "0.1.0"

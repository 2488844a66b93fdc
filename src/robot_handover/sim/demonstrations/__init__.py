"""Tool-use demonstrations in MuJoCo: manipulandum scenes and scripted demonstrators (layer 8)."""

from robot_handover.sim.demonstrations.recorder import DemoConfig, record_demonstration, record_demonstrations

__all__ = ["DemoConfig", "record_demonstration", "record_demonstrations"]

"""Robot fixture: the world starts from the mounted UR5e + 2F-85 of
:mod:`robot_handover.robot.description` (its spec is the scene's root)."""

from __future__ import annotations

from dataclasses import dataclass, field

import mujoco

from robot_handover.robot.description import RobotMount, build_robot_spec


@dataclass(frozen=True)
class RobotParams:
    """The robot and the physics step of its world.

    Attributes:
        mount: where the base stands (position [m], yaw [rad]).
        timestep_s: physics step [s].
    """

    mount: RobotMount = field(default_factory=RobotMount)
    timestep_s: float = 0.002


def robot_world(params: RobotParams = RobotParams()) -> mujoco.MjSpec:
    """A new world spec holding the mounted robot; the other fixtures add to it."""
    spec = build_robot_spec(params.mount)
    spec.option.timestep = params.timestep_s
    return spec

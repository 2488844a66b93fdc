"""Names for the replaceable parts of an episode: transports, releases, receivers, locators.

Each entry builds a fresh object from the scenario configuration. Optional parts
import lazily, so a missing extra only fails when that part is asked for.
"""

from __future__ import annotations

from typing import Callable

from robot_handover.control.parts import MinJerkTransport, ThresholdRelease
from robot_handover.errors import UnknownNameError
from robot_handover.sim import receiver as rx

def _dmp(setting: str) -> Callable:
    def make(cfg):
        from robot_handover.control.dmp_transport import DMPTransport, DMPTransportConfig

        return DMPTransport(DMPTransportConfig(setting=setting, dt_s=cfg.cell.scene.timestep_s))

    return make


TRANSPORTS: dict[str, Callable] = {
    "minjerk": lambda cfg: MinJerkTransport(),
    "dmp-nr": _dmp("NR"),
    "dmp-r1": _dmp("R1"),
    "dmp-r2": _dmp("R2"),
}


def _grip_force(params: str, sensing: str) -> Callable:
    def make(cfg):
        from robot_handover.control.grip_actuation import ForceGripActuator
        from robot_handover.control.load_estimation import WristForceLoadEstimator
        from robot_handover.control.release import GripForceRelease, GripForceReleaseConfig

        grip = GripForceReleaseConfig.human() if params == "human" else GripForceReleaseConfig.experiment()
        if sensing != "wrist":
            raise UnknownNameError(f"load sensing {sensing!r} is not available in the cell; use 'wrist'")
        return GripForceRelease(grip, WristForceLoadEstimator(), ForceGripActuator())

    return make


def _baseline(kind: str) -> Callable:
    def make(cfg):
        from robot_handover.control import release_baselines as rb
        from robot_handover.control.grip_actuation import ForceGripActuator

        if kind == "timer":
            return rb.TimerRelease(ForceGripActuator())
        if kind == "force-threshold":
            return rb.ForceThresholdRelease(ForceGripActuator())
        raise KeyError(kind)

    return make


RELEASES: dict[str, Callable] = {
    "threshold": lambda cfg: ThresholdRelease(),
    "grip-force": _grip_force("human", "wrist"),
    "grip-force-experiment": _grip_force("experiment", "wrist"),
    "timer": _baseline("timer"),
    "force-threshold": _baseline("force-threshold"),
}
def _perturbed(name: str) -> Callable:
    def make(cfg):
        from robot_handover.sim.behaviours_perturbed import make_behaviour

        return rx.StartOnLift(make_behaviour(name))

    return make


RECEIVERS: dict[str, Callable] = {
    "reach-grasp-pull": lambda cfg: rx.ReachGraspPull(),
    **{name: _perturbed(name) for name in ("straight", "stop", "push", "withdraw", "box")},
}


def _handle_first(cfg):
    from robot_handover.planning.planner import HandleFirstPlanner

    return HandleFirstPlanner(cfg.episode.grasp)


def _strategy(name: str) -> Callable:
    """A strategy of :mod:`robot_handover.planning.strategies`; the scenario option
    ``manipulandum`` (a 4x4 nested list, ``T_world_manipulandum``) gives the manipulandum
    pose of level III."""

    def make(cfg):
        from robot_handover.planning.strategies import make_strategy

        return make_strategy(name, cfg.options.get("manipulandum"))

    return make


#: Handover planners (strategies). Each builds a fresh ``HandoverPlanner``.
PLANNERS: dict[str, Callable] = {
    "handle-first": _handle_first,
    "task": _strategy("task"),
    "auto": _strategy("auto"),
    "safe": _strategy("safe"),
    "typical": _strategy("typical"),
}


def _ground_truth(cfg):
    from robot_handover.sim.truth import GroundTruthLocator

    return GroundTruthLocator()


def _rgbd(cfg):
    from robot_handover.sim.truth import rgbd_locator

    return rgbd_locator(cfg.cell)


LOCATORS: dict[str, Callable] = {
    "truth": _ground_truth,
    "rgbd": _rgbd,
}


def _make(table: dict[str, Callable], kind: str, name: str, cfg):
    if name not in table:
        raise UnknownNameError(f"unknown {kind} {name!r}; known: {sorted(table)}")
    return table[name](cfg)


def make_transport(name: str, cfg):
    return _make(TRANSPORTS, "transport", name, cfg)


def make_release(name: str, cfg):
    return _make(RELEASES, "release", name, cfg)


def make_receiver(name: str, cfg):
    return _make(RECEIVERS, "receiver behaviour", name, cfg)


def make_planner(name: str, cfg):
    return _make(PLANNERS, "planner", name, cfg)


def make_locator(name: str, cfg):
    return _make(LOCATORS, "perception", name, cfg)

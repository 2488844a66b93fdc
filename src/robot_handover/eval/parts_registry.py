"""Names for the replaceable parts of an episode: transports, releases, receivers, locators.

Each entry builds a fresh object from the scenario configuration. Optional parts
import lazily, so a missing extra only fails when that part is asked for.
"""

from __future__ import annotations

from typing import Callable

from robot_handover.control.parts import MinJerkTransport, ThresholdRelease
from robot_handover.sim import receiver as rx

TRANSPORTS: dict[str, Callable] = {
    "minjerk": lambda cfg: MinJerkTransport(),
}
RELEASES: dict[str, Callable] = {
    "threshold": lambda cfg: ThresholdRelease(),
}
RECEIVERS: dict[str, Callable] = {
    "reach-grasp-pull": lambda cfg: rx.ReachGraspPull(),
}


def _handle_first(cfg):
    from robot_handover.planning.planner import HandleFirstPlanner

    return HandleFirstPlanner(cfg.episode.grasp)


#: Handover planners (strategies). Each builds a fresh ``HandoverPlanner``.
PLANNERS: dict[str, Callable] = {
    "handle-first": _handle_first,
}


def _ground_truth(cfg):
    from robot_handover.sim.truth import GroundTruthLocator

    return GroundTruthLocator()


LOCATORS: dict[str, Callable] = {
    "truth": _ground_truth,
}


def _make(table: dict[str, Callable], kind: str, name: str, cfg):
    if name not in table:
        raise KeyError(f"unknown {kind} {name!r}; known: {sorted(table)}")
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

"""Scenarios: a registry of named handover set-ups, each with a ``default_config()``,
and the function that runs one in the simulated cell and writes its record.

A scenario's configuration is one frozen dataclass (:class:`ScenarioConfig`); it
is saved resolved in every record and can be rebuilt from it
(:func:`config_from_dict`), so ``handover replay`` re-runs an episode exactly.

The parts, their names importable from here too: the configuration
(:mod:`~robot_handover.eval.scenario_config`), its JSON form
(:mod:`~robot_handover.eval.config_io`), the presets (:mod:`~robot_handover.eval.presets`),
the run (:mod:`~robot_handover.eval.scenario_run`) and the metrics it adds
(:mod:`~robot_handover.eval.scenario_metrics`).
"""

from __future__ import annotations

from dataclasses import replace
from typing import Callable

from robot_handover.episode.runner import EpisodeConfig
from robot_handover.errors import UnknownNameError
# The parts (their names importable from here too).
from robot_handover.eval.config_io import config_from_dict, config_to_dict
from robot_handover.eval.presets import FULL_PACE, PRESETS, apply_preset, baseline, full_system
from robot_handover.eval.scenario_config import ScenarioConfig, with_seed
from robot_handover.eval.scenario_metrics import _in_hand_metrics, _transfer_metrics, tool_accel_m_s2
from robot_handover.eval.scenario_run import RunOutput, resolve, run_scenario
from robot_handover.sim.cell import CellConfig
from robot_handover.sim.knock import KnockConfig


SCENARIOS: dict[str, Callable[[], ScenarioConfig]] = {}


def scenario(name: str):
    """Register ``default_config`` under ``name``."""

    def deco(fn: Callable[[], ScenarioConfig]):
        SCENARIOS[name] = fn
        return fn

    return deco


@scenario("demo")
def _demo() -> ScenarioConfig:
    """The default handover: a screwdriver, the whole chain (:func:`full_system`)."""
    return full_system(ScenarioConfig(name="demo"))


@scenario("out-of-reach")
def _out_of_reach() -> ScenarioConfig:
    """The receiver stands out of the robot's reach: the episode must end ``unreachable``."""
    cell = CellConfig(hand_rest_m=(0.6, 1.45, 0.95), hand_rest_range_m=(0.0, 0.0, 0.0))
    return full_system(ScenarioConfig(name="out-of-reach", cell=cell, episode=EpisodeConfig(transfer_timeout_s=2.0)))


#: The ``bump`` scenario's knock on the tool [N] (half-sine, 50 ms, within 30 deg of up).
BUMP_KNOCK_N = 20.0


@scenario("bump")
def _bump() -> ScenarioConfig:
    """The whole chain with an injected bump: the receiver rests its open hand on the handle
    for 1-1.5 s before it closes (``gesture-hesitates``), and 0.25-0.45 s after the robot
    first holds the tool presented and at rest, a knock of :data:`BUMP_KNOCK_N` hits the tool
    (``CellConfig.knock``; delay and direction drawn per seed). The release is armed then
    (the hand at the handle, the arm still) and must not let go on the knock:
    ``metrics.released_on_bump`` says whether it did."""
    cell = CellConfig(knock=KnockConfig(peak_force_n=BUMP_KNOCK_N))
    return replace(full_system(ScenarioConfig(name="bump", cell=cell)), receiver="gesture-hesitates")


def default_config(name: str) -> ScenarioConfig:
    """The default configuration of scenario ``name``; the error lists the known ones."""
    if name not in SCENARIOS:
        raise UnknownNameError(f"unknown scenario {name!r}; known scenarios: {sorted(SCENARIOS)}")
    return SCENARIOS[name]()

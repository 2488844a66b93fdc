"""A scenario's configuration: one frozen dataclass (:class:`ScenarioConfig`) that defines
an episode, saved resolved in every record (``eval.config_io``), and the seed's check
(:func:`with_seed`). The registry of named scenarios is :mod:`robot_handover.eval.scenarios`.
"""

from __future__ import annotations

import operator
from dataclasses import dataclass, field, replace

from robot_handover.episode.runner import EpisodeConfig
from robot_handover.errors import ConfigError
from robot_handover.sim.cell import CellConfig


@dataclass(frozen=True)
class ScenarioConfig:
    """Everything that defines one episode.

    Attributes:
        name: scenario name in the registry.
        tool: a library tool name, a Workshop Tools folder or a mesh file.
        seed: varies the tool's pose on the table and the receiver (see CellConfig ranges).
        transport / release / receiver / perception / planner / hand_tracker: names in
            :mod:`parts_registry`.
        preset: the preset the parts came from ("full" or "baseline", see :data:`PRESETS`);
            a part set by name afterwards overrides it.
        cell: the cell and its randomisation ranges. episode: timing and geometry;
            ``episode.task`` "designated" means the tool's designated task (000 level I).
        hand: the receiver's hand, "proxy" or "physical" (``sim.cell.HANDS``); with
            "physical", ``receiver`` names the person's profile (``sim.person.population``).
        faults: faults injected between the cell and the robot (``sim.faults``: spec strings
            such as "ft-bias-drift" or "hand-lost@lift+0.8:0.8"); empty: none.
    """

    name: str = "demo"
    tool: str = "screwdriver"
    seed: int = 0
    transport: str = "minjerk"
    release: str = "threshold"
    receiver: str = "reach-grasp-pull"
    perception: str = "truth"
    planner: str = "handle-first"
    cell: CellConfig = CellConfig()
    episode: EpisodeConfig = EpisodeConfig()
    options: dict = field(default_factory=dict)
    hand: str = "proxy"
    hand_tracker: str = "truth"
    preset: str = "baseline"
    faults: tuple[str, ...] = ()


def with_seed(cfg: ScenarioConfig, seed: int) -> ScenarioConfig:
    """``cfg`` with ``seed``, which draws the tool's pose on the table and the receiver
    (``CellConfig``'s ranges).

    Raises:
        ConfigError: a seed that is not a non-negative integer (a float, a string, a bool).
    """
    if isinstance(seed, bool):
        raise ConfigError(f"seed must be a non-negative integer, got {seed!r}")
    try:
        value = operator.index(seed)
    except TypeError:
        raise ConfigError(f"seed must be a non-negative integer, got {seed!r}") from None
    if value < 0:
        raise ConfigError(f"seed must be a non-negative integer, got {seed!r}")
    return replace(cfg, seed=value)

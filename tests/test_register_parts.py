"""A part of one's own, registered by name (``register_release``, ``register_transport``,
``register_part``), is built and run by the episode like a shipped one."""

from __future__ import annotations

from dataclasses import replace

import pytest

import robot_handover as rh
from robot_handover.control.parts import MinJerkTransport, ThresholdRelease
from robot_handover.errors import ConfigError, UnknownNameError
from robot_handover.eval import parts_registry as parts


@pytest.fixture
def clean_registries():
    """Every registry as it was before the test (the names the test added removed)."""
    before = {kind: dict(table) for kind, table in parts.REGISTRIES.items()}
    yield
    for kind, table in parts.REGISTRIES.items():
        table.clear()
        table.update(before[kind])


class CountingRelease(ThresholdRelease):
    """The load-threshold release, counting the ticks the episode asked it."""

    built: list["CountingRelease"] = []

    def __init__(self) -> None:
        super().__init__()
        self.steps = 0
        self.released_by = "counting"
        CountingRelease.built.append(self)

    def step(self, inp):
        self.steps += 1
        return super().step(inp)


def test_a_registered_release_and_transport_are_built_fresh_by_name(clean_registries) -> None:
    cfg = rh.default_config("demo")
    rh.register_release("counting", lambda c: CountingRelease())
    rh.register_transport("slow-minjerk", lambda c: MinJerkTransport())
    a, b = parts.make_release("counting", cfg), parts.make_release("counting", cfg)
    assert isinstance(a, CountingRelease) and a is not b
    assert isinstance(parts.make_transport("slow-minjerk", cfg), MinJerkTransport)
    assert "counting" in parts.RELEASES and "slow-minjerk" in parts.TRANSPORTS


def test_a_name_is_registered_once_unless_replaced(clean_registries) -> None:
    with pytest.raises(ConfigError, match="release 'threshold' is already registered.*replace=True"):
        rh.register_release("threshold", lambda c: CountingRelease())
    assert isinstance(parts.make_release("threshold", rh.default_config("demo")), ThresholdRelease)
    rh.register_release("threshold", lambda c: CountingRelease(), replace=True)
    assert isinstance(parts.make_release("threshold", rh.default_config("demo")), CountingRelease)


@pytest.mark.parametrize("name", ["", "my release", "a,b", 3, None])
def test_a_name_the_command_line_could_not_give_is_refused(clean_registries, name) -> None:
    with pytest.raises(ConfigError, match="non-empty string without whitespace or commas"):
        rh.register_release(name, lambda c: CountingRelease())


def test_a_factory_must_be_callable_and_the_kind_known(clean_registries) -> None:
    with pytest.raises(ConfigError, match="must be callable"):
        rh.register_release("mine", CountingRelease())
    with pytest.raises(UnknownNameError, match="unknown part kind 'gripper'.*'release'"):
        rh.register_part("gripper", "mine", lambda c: None)
    assert "mine" not in parts.RELEASES


def test_an_unknown_part_lists_the_registered_names(clean_registries) -> None:
    rh.register_release("mine", lambda c: CountingRelease())
    with pytest.raises(UnknownNameError, match=r"unknown release 'theirs'; known: \[.*'mine'"):
        parts.make_release("theirs", rh.default_config("demo"))


@pytest.mark.slow
def test_the_episode_runs_a_registered_release(clean_registries) -> None:
    """One baseline episode with the registered release: the episode asked it every tick of
    the transfer (500 Hz) until it let go, and the record names it."""
    CountingRelease.built.clear()
    rh.register_release("counting", lambda c: CountingRelease())
    cfg = replace(rh.apply_preset(rh.default_config("demo"), "baseline"), release="counting")
    run = rh.run_scenario(rh.with_seed(cfg, 0), plots=False)
    assert run.result.success, run.result.failure_detail
    assert run.record["config"]["scenario"]["release"] == "counting"
    assert len(CountingRelease.built) == 1
    dt = cfg.cell.scene.timestep_s
    transfer = next(p for p in run.result.phases if p["name"] == "transfer")
    # One step per control tick from the release's reset to its release: at least its hold
    # time, at most the transfer up to the release (the tare and settling come first).
    steps_s = CountingRelease.built[0].steps * dt
    hold_s = CountingRelease.built[0].config.hold_s
    assert hold_s <= steps_s <= run.result.metrics["release_time_s"] - transfer["start_s"] + dt
    assert [e["by"] for e in run.result.events if e["event"] == "released"] == ["counting"]


def test_with_seed_takes_a_non_negative_integer() -> None:
    cfg = rh.default_config("demo")
    assert rh.with_seed(cfg, 7).seed == 7
    import numpy as np

    assert rh.with_seed(cfg, np.int64(3)).seed == 3
    for bad in (-1, 1.5, "3", True):
        with pytest.raises(ConfigError, match="seed must be a non-negative integer"):
            rh.with_seed(cfg, bad)

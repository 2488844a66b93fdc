"""One name per part: every part registered in ``eval/parts_registry.py`` is accepted by
``handover demo`` (and ``batch``) and listed in their ``--help``, from the registry itself.
Parse only: nothing is run."""

from __future__ import annotations

import re

import pytest

from robot_handover.cli.commands import demo as demo_cmd
from robot_handover.cli.main import build_parser
from robot_handover.eval import parts_registry as parts

#: (kind, name) for every registered part.
REGISTERED = [(kind, name) for kind, table in parts.REGISTRIES.items() for name in sorted(table)]


@pytest.fixture(scope="module")
def parser():
    return build_parser()


def _subparser(parser, command: str):
    sub = next(a for a in parser._actions if a.__class__.__name__ == "_SubParsersAction")
    return sub.choices[command]


def test_every_registry_of_the_module_is_listed_and_has_a_demo_option() -> None:
    """A table of part factories added to the module without an entry in ``REGISTRIES`` (and
    so without a command-line option) is caught here."""
    tables = [v for n, v in vars(parts).items()
              if n.isupper() and isinstance(v, dict) and v and all(callable(f) for f in v.values())]
    assert len(tables) == len(parts.REGISTRIES) >= 6
    assert all(any(t is r for r in parts.REGISTRIES.values()) for t in tables)
    assert set(demo_cmd.PART_OPTIONS) == set(parts.REGISTRIES)


@pytest.mark.parametrize("command", ["demo", "batch"])
@pytest.mark.parametrize("kind, name", REGISTERED)
def test_a_registered_name_parses_and_reaches_the_scenario(parser, command: str, kind: str, name: str) -> None:
    option = demo_cmd.PART_OPTIONS[kind]
    args = parser.parse_args([command, option, name])
    dest = next(a.dest for a in _subparser(parser, command)._actions if option in a.option_strings)
    assert getattr(args, dest) == name
    cfg = demo_cmd._config(args)  # the configuration the run would use (not run)
    assert getattr(cfg, dest) == name


@pytest.mark.parametrize("command", ["demo", "batch"])
def test_help_lists_every_registered_name_under_its_option(parser, monkeypatch, command: str) -> None:
    monkeypatch.setenv("COLUMNS", "80")
    sub = _subparser(parser, command)
    for kind, option in demo_cmd.PART_OPTIONS.items():
        action = next(a for a in sub._actions if option in a.option_strings)
        help_text = " ".join(action.help.split())
        for name in parts.REGISTRIES[kind]:
            # the whole name, not a prefix of a longer one (grip-force in grip-force-compliant)
            assert re.search(rf"(?<![\w-]){re.escape(name)}(?![\w-])", help_text), (option, name, help_text)
    text = " ".join(sub.format_help().split())
    for kind, name in REGISTERED:
        assert re.search(rf"(?<![\w-]){re.escape(name)}(?![\w-])", text), (kind, name)


def test_help_keeps_hyphenated_names_whole() -> None:
    """The help formatter wraps between words only: a name is never split at its hyphens."""
    import argparse

    text = "release controller: grip-force-compliant-accel-guard-only, threshold"
    fmt = demo_cmd.HelpFormatter("handover demo")
    assert "grip-force-compliant-accel-guard-only," in fmt._split_lines(text, 40)
    # argparse's own wrapping splits it at a hyphen at this width
    assert "grip-force-compliant-accel-guard-only," not in argparse.HelpFormatter._split_lines(fmt, text, 40)


def test_the_fixed_choices_are_the_library_names(parser) -> None:
    """``--preset`` and ``--hand`` keep literal choices (the parser stays light); they must
    be the presets of ``eval.scenarios`` and the hands of ``sim.cell``."""
    from robot_handover.eval.scenarios import PRESETS
    from robot_handover.sim.cell import HANDS

    sub = _subparser(parser, "demo")
    choices = {a.dest: a.choices for a in sub._actions if a.choices}
    assert set(choices["preset"]) == set(PRESETS)
    assert set(choices["hand"]) == set(HANDS)


# -- the lists that derive from a part's registry -----------------------------------------------


def _nested(parser, *path: str):
    for command in path:
        parser = _subparser(parser, command)
    return parser


def _option_help(sub, option: str) -> str:
    return " ".join(next(a for a in sub._actions if option in a.option_strings).help.split())


def _whole(name: str, text: str) -> bool:
    return re.search(rf"(?<![\w-]){re.escape(name)}(?![\w-])", text) is not None


def test_the_strategies_are_one_list() -> None:
    """The planner registry, the strategies' makers and the strategy names agree."""
    from robot_handover.planning.strategies import STRATEGIES, make_strategy
    from robot_handover.planning.strategy_names import STRATEGIES as NAMES, TASK_ORIENTED_STRATEGIES

    assert STRATEGIES == NAMES
    assert [n for n in parts.PLANNERS if n in STRATEGIES] == list(STRATEGIES)
    assert all(make_strategy(n).name == n for n in STRATEGIES)
    assert set(TASK_ORIENTED_STRATEGIES) <= set(STRATEGIES)
    assert set(parts.TASK_REQUIRED_PLANNERS) <= set(parts.TASK_PLANNERS) <= set(parts.PLANNERS)
    assert set(parts.TASK_PLANNERS) | set(parts.PLANNERS_WITHOUT_TASK) == set(parts.PLANNERS)
    assert demo_cmd.TASK_PLANNERS == parts.TASK_PLANNERS  # importable from the command as before


@pytest.mark.parametrize("name", parts.PLANNERS)
def test_plan_accepts_every_strategy_of_the_registry_and_only_those(parser, name: str) -> None:
    from robot_handover.planning.strategy_names import STRATEGIES

    sub = _nested(parser, "plan")
    if name in STRATEGIES:
        assert parser.parse_args(["plan", "--tool", "spoon", "--strategy", name]).strategy == name
        assert _whole(name, " ".join(sub.format_help().split()))
    else:  # handle-first and auto-fallback are episode planners, not strategies ``plan`` reports
        with pytest.raises(SystemExit):
            parser.parse_args(["plan", "--tool", "spoon", "--strategy", name])


def test_study_presentation_lists_every_strategy(parser) -> None:
    from robot_handover.eval.studies.presentation_study import PresentationStudyConfig
    from robot_handover.planning.strategy_names import STRATEGIES

    help_text = _option_help(_nested(parser, "study", "presentation"), "--strategies")
    assert all(_whole(n, help_text) for n in STRATEGIES)
    assert PresentationStudyConfig().strategies == STRATEGIES


def test_the_dmp_transports_and_the_perturbed_receivers_come_from_their_registries(parser) -> None:
    """Each DMP setting of 002 Table 1 is a transport, each perturbed receiver scenario a
    receiver; the transport studies default to all of them and list them in their help."""
    from robot_handover.control.coupling import SETTINGS
    from robot_handover.eval.studies import transport_cell_study as tcs
    from robot_handover.eval.studies.transport_study_config import TransportStudyConfig
    from robot_handover.sim.behaviours_perturbed import SCENARIOS

    assert [n for n in parts.TRANSPORTS if n.startswith("dmp-")] == [parts.dmp_transport_name(s) for s in SETTINGS]
    assert set(SCENARIOS) <= set(parts.RECEIVERS)
    assert tcs.SETTINGS == TransportStudyConfig().settings == tuple(SETTINGS)
    assert tcs.SCENARIOS == TransportStudyConfig().scenarios == tuple(SCENARIOS)
    args = parser.parse_args(["study", "transport"])
    assert tuple(args.settings) == tuple(SETTINGS) and tuple(args.scenarios) == tuple(SCENARIOS)
    for path in (("study", "transport"), ("study", "transport-cell")):
        text = " ".join(_nested(parser, *path).format_help().split())
        assert all(_whole(n, text) for n in (*SETTINGS, *SCENARIOS)), path


def _part_fields(cfg) -> dict[str, str]:
    return {"transport": cfg.transport, "release": cfg.release, "receiver behaviour": cfg.receiver,
            "planner": cfg.planner, "perception": cfg.perception, "hand tracker": cfg.hand_tracker}


def test_every_part_name_a_scenario_preset_or_study_uses_is_registered() -> None:
    """The defaults of the scenario configuration, the presets, every named scenario, the
    system study's variants and the benchmark's part configurations name registered parts."""
    from robot_handover.eval.benchmark.splits import ALTERNATIVES, PART_CONFIGS
    from robot_handover.eval.scenario_config import ScenarioConfig
    from robot_handover.eval.scenarios import PRESETS, SCENARIOS, default_config
    from robot_handover.eval.studies.system_study import VARIANTS

    configs = [ScenarioConfig(), *(p(ScenarioConfig()) for p in PRESETS.values()),
               *(default_config(n) for n in SCENARIOS)]
    configs += [f(default_config("demo")) for f in VARIANTS.values()]
    for cfg in configs:
        for kind, name in _part_fields(cfg).items():
            assert name in parts.REGISTRIES[kind], (cfg.name, kind, name)
    assert set(ALTERNATIVES) <= set(PART_CONFIGS)
    assert set(parts.PLAIN_TAKE_RECEIVERS) <= set(parts.RECEIVERS)

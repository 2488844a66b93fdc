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

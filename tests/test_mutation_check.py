"""The mutation check's mutants still name code that exists (``bench/mutation_check.py``):
each text occurs exactly once in its module and each named test file exists, so the check
keeps flipping what it says it flips as the code changes."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _load():
    spec = importlib.util.spec_from_file_location("mutation_check", ROOT / "bench" / "mutation_check.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_every_mutant_names_one_place_and_existing_tests() -> None:
    mc = _load()
    assert len(mc.MUTANTS) >= 10
    for module, old, new, tests in mc.MUTANTS:
        text = (ROOT / "src" / "robot_handover" / module).read_text()
        assert text.count(old) == 1, (module, old)
        assert old != new
        assert all((ROOT / t).is_file() for t in tests), tests


def test_out_of_range_mutant_is_refused(capsys) -> None:
    mc = _load()
    with pytest.raises(SystemExit) as exc:
        mc.main(["99"])
    assert exc.value.code == 2
    assert "out of range" in capsys.readouterr().err

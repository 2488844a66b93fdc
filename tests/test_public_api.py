"""The package's public names: each resolves, and ``import robot_handover`` stays light."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

import robot_handover

SRC = Path(__file__).resolve().parents[1] / "src"


def _python(code: str) -> str:
    env = {**os.environ, "PYTHONPATH": str(SRC), "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}
    return subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True,
                          timeout=120).stdout


def test_all_is_sorted_without_repeats_and_names_no_private_name() -> None:
    names = robot_handover.__all__
    assert names == sorted(set(names))
    assert not [n for n in names if n.startswith("_")]


@pytest.mark.parametrize("name", robot_handover.__all__)
def test_every_public_name_resolves_to_its_module_object(name: str) -> None:
    import importlib

    value = getattr(robot_handover, name)
    module = robot_handover._EXPORTS[name]
    assert value is getattr(importlib.import_module(module), name)
    assert getattr(value, "__name__", name) == name  # a class or function under its own name
    assert name in dir(robot_handover)


def test_an_unknown_name_is_an_attribute_error_listing_the_public_names() -> None:
    with pytest.raises(AttributeError, match="no attribute 'run_scenaro'.*run_scenario"):
        robot_handover.run_scenaro  # noqa: B018
    assert not hasattr(robot_handover, "Episode")  # not public: reached through its layer


def test_import_robot_handover_imports_neither_mujoco_nor_a_layer() -> None:
    """Run in a fresh interpreter: the package itself imports nothing heavy."""
    out = _python("import json, sys; import robot_handover; "
                  "print(json.dumps(sorted(m for m in sys.modules if m.split('.')[0] in "
                  "('mujoco', 'open3d', 'trimesh', 'scipy', 'numpy', 'robot_handover'))))")
    assert json.loads(out) == ["robot_handover"]


def test_a_protocol_imports_mujoco_only_when_it_is_used() -> None:
    """The lazy import really happens on first use (and the test above is not vacuous)."""
    out = _python("import sys; import robot_handover as rh; before = 'mujoco' in sys.modules; "
                  "rh.ReleasePolicy; print(before, 'mujoco' in sys.modules, 'robot_handover.control.parts' in sys.modules)")
    assert out.split() == ["False", "True", "True"]


def test_the_protocols_are_the_ones_the_parts_implement() -> None:
    """A shipped part offers every method of its protocol (structural typing, checked by name)."""
    from robot_handover.control.parts import MinJerkTransport, ThresholdRelease
    from robot_handover.planning.planner import HandleFirstPlanner

    for cls, proto in ((MinJerkTransport, robot_handover.TransportController),
                       (ThresholdRelease, robot_handover.ReleasePolicy),
                       (HandleFirstPlanner, robot_handover.HandoverPlanner)):
        methods = [m for m in vars(proto) if not m.startswith("_") and callable(getattr(proto, m))]
        assert methods, proto
        assert all(callable(getattr(cls, m, None)) for m in methods), (cls, methods)

"""The scripts in ``examples/`` run as a user runs them: each in its own interpreter, headless,
with arguments that keep it short; its exit status and a line of its output are checked."""

from __future__ import annotations

import ast
import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"

#: Each example: its arguments ("{out}" is a fresh folder), a pattern one line of its
#: output must match, and whether it simulates (the slow marker: ~15-50 s each).
CASES: dict[str, tuple[list[str], str, bool]] = {
    "01_demo.py": (["{out}", "--seed", "0"], r"^success: True$", True),
    "02_custom_release.py": (["--seed", "0"], r"^release: firm-take; success: True$", True),
    "03_study.py": (["--seeds", "0"], r"^2/2 handed over$", True),
    "04_plan_only.py": (["--tool", "stubby_screwdriver", "--task", "screw"],
                        r"^tool stubby_screwdriver, task screw, strategy task, level I: feasible$", False),
}


def _run(name: str, args: list[str], out: Path, timeout_s: float = 300.0) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": str(ROOT / "src"), "MUJOCO_GL": "egl", "PYOPENGL_PLATFORM": "egl"}
    argv = [a.replace("{out}", str(out)) for a in args]
    return subprocess.run([sys.executable, str(EXAMPLES / name), *argv], env=env, cwd=out.parent,
                          capture_output=True, text=True, timeout=timeout_s)


def test_every_example_is_covered_and_says_what_it_shows_and_how_to_run_it() -> None:
    names = sorted(p.name for p in EXAMPLES.glob("*.py"))
    assert names == sorted(CASES)
    for name in names:
        doc = ast.get_docstring(ast.parse((EXAMPLES / name).read_text())) or ""
        assert "Shows:" in doc and f"python examples/{name}" in doc, name
        assert re.fullmatch(r"\d\d_[a-z_]+\.py", name), name


PARAMS = [pytest.param(name, args, pattern, marks=[pytest.mark.slow] if slow else [], id=name)
          for name, (args, pattern, slow) in CASES.items()]


@pytest.mark.parametrize("name, args, pattern", PARAMS)
def test_example_runs(tmp_path: Path, name: str, args: list[str], pattern: str) -> None:
    out = tmp_path / "out"
    p = _run(name, args, out)
    assert p.returncode == 0, f"{name} exited {p.returncode}\n{p.stdout[-2000:]}\n{p.stderr[-2000:]}"
    assert re.search(pattern, p.stdout, re.MULTILINE), p.stdout
    if name == "01_demo.py":  # the record went where it was told
        rec = json.loads((out / "episode.json").read_text())
        assert rec["success"] and (out / "trace.npz").is_file()
        assert f"cycle time: {rec['metrics']['cycle_time_s']:.2f} s" in p.stdout

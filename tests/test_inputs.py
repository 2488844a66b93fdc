"""Inputs checked at the boundary: each bad input of the hostile-user run is a clear
error (a HandoverError or argparse's exit 2) or a correct result, never a traceback or
a silent wrong result; bugs still show their tracebacks."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from robot_handover.cli.commands._inputs import check_video_path, parse_seeds
from robot_handover.cli.main import default_gl_backend, main
from robot_handover.errors import (
    ConfigError,
    HandoverError,
    RecordError,
    SkillFileError,
    ToolNotFoundError,
    UnknownNameError,
)
from robot_handover.skills.io import load_skill, save_skill
from robot_handover.skills.usage import learned_skill_path, shipped_skills_dir, skill_path, skills_dir

SRC = Path(__file__).resolve().parents[1] / "src"
SHIPPED = shipped_skills_dir()


def _copy_skill(tmp_path: Path, task: str = "screw") -> Path:
    """A writable copy of a shipped skill (JSON + NPZ); returns the JSON path."""
    jp = tmp_path / f"{task}.json"
    jp.write_bytes((SHIPPED / f"{task}.json").read_bytes())
    (tmp_path / f"{task}.npz").write_bytes((SHIPPED / f"{task}.npz").read_bytes())
    return jp


# -- the exception tree and the command's error policy --------------------------------


def test_error_tree_keeps_the_builtin_bases_callers_catch() -> None:
    assert issubclass(ConfigError, ValueError) and issubclass(RecordError, ValueError)
    assert issubclass(ToolNotFoundError, KeyError) and issubclass(UnknownNameError, HandoverError)
    assert str(UnknownNameError("unknown task 'x'")) == "unknown task 'x'"  # no KeyError quotes


def test_the_error_module_imports_nothing_of_the_project() -> None:
    """Every layer raises these, so the module sits below all of them."""
    import ast

    import robot_handover.errors as errors_mod

    tree = ast.parse(Path(errors_mod.__file__).read_text())
    mods = [n.module for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)]
    mods += [a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names]
    assert not [m for m in mods if m and m.startswith("robot_handover")]


def test_project_errors_are_one_line_and_bugs_are_tracebacks(monkeypatch, capsys) -> None:
    import robot_handover.cli.main as cli

    def bad_input(args):
        raise ConfigError("--thing must be > 0, got -1")

    def bug(args):
        return {}["missing"]

    args = cli.build_parser().parse_args(["tools", "list"])
    monkeypatch.setattr(cli, "build_parser", lambda: _FixedParser(args, bad_input))
    assert cli.main([]) == 2
    assert "--thing must be > 0, got -1" in capsys.readouterr().err
    monkeypatch.setattr(cli, "build_parser", lambda: _FixedParser(args, bug))
    with pytest.raises(KeyError):
        cli.main([])
    monkeypatch.setattr(cli, "build_parser", lambda: _FixedParser(args, _interrupt))
    assert cli.main([]) == 130


def _interrupt(args):
    raise KeyboardInterrupt


def _interrupt_turned_into_a_type_error(args):
    """What numpy does with a Ctrl-C that lands while it resolves a comparison's dtypes."""
    try:
        # To the main thread itself (a process-wide signal may land on a C library's thread,
        # and the handler then runs only once that thread has been scheduled: under load,
        # after a short busy loop had ended); waited for up to 5 s.
        signal.pthread_kill(threading.main_thread().ident, signal.SIGINT)
        deadline = time.monotonic() + 5.0
        while time.monotonic() < deadline:
            time.sleep(0.001)
    except KeyboardInterrupt:
        raise TypeError("Cannot compare structured arrays unless they have a common dtype") from None
    raise AssertionError("SIGINT was not delivered")


def test_an_interrupt_that_surfaces_as_another_exception_is_still_an_interrupt(monkeypatch, capsys) -> None:
    import robot_handover.cli.main as cli

    args = cli.build_parser().parse_args(["tools", "list"])
    monkeypatch.setattr(cli, "build_parser", lambda: _FixedParser(args, _interrupt_turned_into_a_type_error))
    inherited = signal.getsignal(signal.SIGINT)
    if inherited is signal.SIG_IGN:
        # Started ignoring SIGINT (nohup, a background job): the command keeps ignoring it on
        # purpose, so the interactive case is set up for this test.
        signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        before = signal.getsignal(signal.SIGINT)
        assert cli.main([]) == 130
        assert "interrupted" in capsys.readouterr().err
        assert signal.getsignal(signal.SIGINT) is before  # the previous handler is back
    finally:
        signal.signal(signal.SIGINT, inherited)


class _FixedParser:
    """A parser stand-in that returns ``args`` with ``func`` replaced."""

    def __init__(self, args, func) -> None:
        self.args, self.func = args, func

    def parse_args(self, argv):
        self.args.func = self.func
        return self.args


def test_an_unreadable_mesh_is_one_line_not_a_traceback(tmp_path, capsys) -> None:
    bad = tmp_path / "empty.stl"
    bad.write_text("solid x\nendsolid\n")
    assert main(["tools", "show", str(bad)]) == 2
    assert "empty.stl" in capsys.readouterr().err


# -- seeds ------------------------------------------------------------------------------


@pytest.mark.parametrize("text", ["5-3", "", " ", "a-b", "1,,2", "1,1", "-1", "3.5", "0-", "-", "1-2-3", "0-100000000"])
def test_bad_seed_sets_are_errors(text) -> None:
    with pytest.raises(ConfigError):
        parse_seeds(text)


def test_good_seed_sets() -> None:
    assert parse_seeds("0-2") == [0, 1, 2] and parse_seeds("7") == [7] and parse_seeds("1, 4,7") == [1, 4, 7]


def test_batch_with_a_reversed_range_is_an_error_not_0_of_0(tmp_path, capsys) -> None:
    assert main(["batch", "--seeds", "5-3", "--out", str(tmp_path / "b")]) == 2
    assert "empty range" in capsys.readouterr().err and not (tmp_path / "b").exists()


@pytest.mark.parametrize("seed", ["-1", "abc", "1.5", "99999999999"])
def test_non_integer_or_negative_demo_seed_is_a_usage_error(seed, capsys) -> None:
    with pytest.raises(SystemExit) as e:
        main(["demo", "--seed", seed])
    assert e.value.code == 2 and "seed" in capsys.readouterr().err


# -- tasks, video -------------------------------------------------------------------------


def test_unknown_task_is_refused_with_the_known_ones(tmp_path, capsys) -> None:
    assert main(["demo", "--task", "juggle", "--out", str(tmp_path / "r")]) == 2
    err = capsys.readouterr().err
    assert "juggle" in err and "screw" in err and "pull-back" in err
    assert not (tmp_path / "r").exists()


def test_task_with_a_planner_that_ignores_it_is_refused(tmp_path, capsys) -> None:
    assert main(["demo", "--preset", "baseline", "--task", "screw", "--out", str(tmp_path / "r")]) == 2
    assert "plans without a task" in capsys.readouterr().err


def test_video_path_must_be_a_video(tmp_path, capsys) -> None:
    assert main(["demo", "--video", str(tmp_path / "x.txt"), "--out", str(tmp_path / "r")]) == 2
    err = capsys.readouterr().err
    assert "x.txt" in err and ".mp4" in err and not (tmp_path / "r").exists()
    (tmp_path / "d.mp4").mkdir()
    with pytest.raises(ConfigError, match="is a folder"):
        check_video_path(tmp_path / "d.mp4")
    (tmp_path / "v.mp4").write_bytes(b"")
    with pytest.raises(ConfigError, match="exists"):
        check_video_path(tmp_path / "v.mp4")
    assert check_video_path(tmp_path / "v.mp4", overwrite=True) == tmp_path / "v.mp4"


# -- skill files --------------------------------------------------------------------------


def test_skill_with_an_unknown_task_is_refused(tmp_path, capsys) -> None:
    jp = _copy_skill(tmp_path)
    doc = json.loads(jp.read_text())
    doc["task"] = "juggle"
    jp.write_text(json.dumps(doc))
    with pytest.raises(SkillFileError, match="juggle"):
        load_skill(jp)
    assert main(["skills", "transfer", "--skill", str(jp), "--tool", "stubby_screwdriver"]) == 2
    assert "not a known task" in capsys.readouterr().err


def test_truncated_skill_npz_is_a_clear_error(tmp_path) -> None:
    jp = _copy_skill(tmp_path)
    npz = jp.with_suffix(".npz")
    data = npz.read_bytes()
    for cut in (len(data) // 2, 100, 0):
        npz.write_bytes(data[:cut])
        with pytest.raises(SkillFileError, match="truncated or corrupt"):
            load_skill(jp)


def test_skill_arrays_out_of_range_are_refused(tmp_path) -> None:
    jp = _copy_skill(tmp_path)
    npz = jp.with_suffix(".npz")
    with np.load(npz) as z:
        arrays = {k: z[k] for k in z.files}
    arrays["contact_indices"] = arrays["contact_indices"] + len(arrays["source_points_tool"])
    with open(npz, "wb") as f:
        np.savez_compressed(f, **arrays)
    with pytest.raises(SkillFileError, match="contact_indices"):
        load_skill(jp)


def test_skill_round_trips_and_save_is_atomic(tmp_path) -> None:
    skill = load_skill(SHIPPED / "screw.json")
    out = save_skill(skill, tmp_path / "s.json")
    again = load_skill(out)
    assert again.task == "screw" and np.array_equal(again.source_points_tool, skill.source_points_tool)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.json", "s.npz"]


def test_skills_learn_writes_to_the_user_store_not_the_package(tmp_path, monkeypatch, capsys) -> None:
    monkeypatch.delenv("HANDOVER_SKILLS_DIR", raising=False)
    monkeypatch.setenv("XDG_DATA_HOME", str(tmp_path / "data"))
    assert skills_dir() == tmp_path / "data" / "robot-handover" / "skills"
    assert skill_path("screw") == SHIPPED / "screw.json"  # nothing learned yet: the shipped skill
    before = {p.name: p.stat().st_mtime_ns for p in SHIPPED.iterdir()}
    assert main(["skills", "learn", "screw", "--demos", "2", "--seed", "1"]) == 0
    assert learned_skill_path("screw").is_file() and skill_path("screw") == learned_skill_path("screw")
    assert str(learned_skill_path("screw")) in capsys.readouterr().out
    assert {p.name: p.stat().st_mtime_ns for p in SHIPPED.iterdir()} == before


def test_skills_learn_out_is_checked_before_learning(tmp_path, capsys) -> None:
    existing = _copy_skill(tmp_path)
    assert main(["skills", "learn", "screw", "--out", str(existing)]) == 2
    assert "exists" in capsys.readouterr().err
    assert main(["skills", "learn", "screw", "--out", str(tmp_path / "s.txt")]) == 2
    assert "suffix" in capsys.readouterr().err


def test_malformed_manipulandum_pose_is_a_clear_error(capsys) -> None:
    assert main(["skills", "transfer", "screw", "stubby_screwdriver", "--manip-pose", "0 0 zero 1 0 0 0"]) == 2
    assert "--manip-pose" in capsys.readouterr().err


# -- environment ----------------------------------------------------------------------------


def test_headless_gl_backend_is_chosen_without_a_display() -> None:
    assert default_gl_backend({}, "linux") in ("egl", "osmesa")
    assert default_gl_backend({"DISPLAY": ":0"}, "linux") is None
    assert default_gl_backend({"MUJOCO_GL": "glfw"}, "linux") is None
    assert default_gl_backend({}, "darwin") is None


def _env_without_gl() -> dict:
    env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "PYOPENGL_PLATFORM", "DISPLAY", "WAYLAND_DISPLAY")}
    env["PYTHONPATH"] = str(SRC)
    return env


def test_the_command_sets_mujoco_gl_before_mujoco_is_imported() -> None:
    code = ("import sys, os; import robot_handover.cli.main; "
            "print(os.environ.get('MUJOCO_GL'), 'mujoco' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], env=_env_without_gl(), capture_output=True, text=True, check=True)
    backend, imported = out.stdout.split()
    assert backend in ("egl", "osmesa") and imported == "False"


def test_broken_pipe_ends_quietly() -> None:
    """``handover tools list --json | head``: the reader is gone before the output."""
    p = subprocess.Popen([sys.executable, "-m", "robot_handover.cli.main", "tools", "list", "--no-workshop", "--json"],
                         env=_env_without_gl(), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                         preexec_fn=lambda: signal.signal(signal.SIGPIPE, signal.SIG_IGN))
    p.stdout.close()
    err = p.stderr.read().decode()
    p.wait(timeout=60)
    assert "Traceback" not in err and "BrokenPipe" not in err, err
    assert p.returncode == 141


# -- studies survive a trial that cannot be set up --------------------------------------------


def test_tool_use_trial_that_cannot_be_set_up_is_recorded_and_the_study_goes_on(tmp_path, monkeypatch) -> None:
    from robot_handover.eval.studies import tool_use_study as tus
    from robot_handover.sim.tool_use.tools import random_tool_set

    cfg = tus.ToolUseStudyConfig(n_tool_sets=3, n_no_tool=1, seed=4242, execute=False)

    def row(kind: str, i: int, needed: bool, correct: bool) -> tuple[dict, dict]:
        """A finished trial's row as ``run_trial`` writes it without execution."""
        r = dict(kind=kind, trial=i, skill=tus.SKILLS[i % 4], needed=needed, L_hand_m=0.0, L_m=0.0, L_max_m="",
                 delta_min_m=0.0, channel_w_m="", chosen="no_tool_needed", chosen_shape="", correct=correct, scores="")
        return r, dict(o=np.zeros(3), g=np.zeros(3), w_c=None, skill=r["skill"], kind=kind, scores=[])

    def trial(kind, i, c, video=False):
        if kind == "no_tool":
            return row(kind, i, False, True)
        if i == 1:
            # What seed 4242's tool trial 16 drew (``study tool-use --no-execute --seed 4242
            # --tool-sets 24 --no-tool 10`` used to end there, exit 2, with no table): a
            # shortfall no stick can bridge within the reach limit.
            random_tool_set(np.random.default_rng(0), "pull_back", 1.540, cfg.candidates_per_set, -0.04)
        if i == 2:
            raise RuntimeError("simulated crash")  # an unexpected failure
        return row(kind, i, True, False)

    monkeypatch.setattr(tus, "run_trial", trial)
    summary = tus.run_study(cfg, tmp_path, progress=lambda s: None)
    assert summary["trials_run"] == 2 and summary["trials_not_run"] == 2
    failures = json.loads((tmp_path / "trial_failures.json").read_text())
    assert [(f["kind"], f["trial"]) for f in failures] == [("setup", 1), ("error", 2)]
    assert "no usable stick length" in failures[0]["reason"] and "RuntimeError" in failures[1]["traceback"]
    table = (tmp_path / "table.md").read_text()
    assert "not_run_setup" in table and "not_run_error" in table
    assert summary["tool_choice_correct"] == 0.0 and summary["no_tool_never_asked"] == 1.0

"""Records that survive: atomic files with the record last, ``--out`` checked before the
run, one run per folder, versioned records checked on replay, and an interrupted
``demo``/``batch`` (SIGINT from outside, at a random moment) leaving only complete records
that ``batch --resume`` completes."""

from __future__ import annotations

import json
import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from robot_handover.cli.main import main
from robot_handover.errors import RecordError
from robot_handover.eval import record as rec_mod
from robot_handover.eval.record import (
    LOCK_NAME,
    RECORD_VERSION,
    OutDirLock,
    check_out_dir,
    complete_record,
    load_record,
    write_record,
)
from robot_handover.eval.scenarios import config_to_dict, default_config, run_scenario

SRC = Path(__file__).resolve().parents[1] / "src"
#: Out of reach: a complete record (trace, config) in about a second of simulation.
# The baseline preset ends at planning without ticking (no perception or planning time to
# charge): the quickest episode with a record.
FAST = ["--scenario", "out-of-reach", "--preset", "baseline"]


@pytest.fixture(scope="module")
def fast_run():
    """One short episode (receiver out of reach): its result and resolved configuration."""
    cfg = default_config("out-of-reach")
    run = run_scenario(cfg, None, plots=False)
    return run.result, config_to_dict(cfg)


def _leftovers(folder: Path) -> list[str]:
    """Temporary files or a lock left in ``folder`` (recursively)."""
    return sorted(str(p.relative_to(folder)) for p in folder.rglob("*") if ".tmp-" in p.name or p.name == LOCK_NAME)


def test_record_is_versioned_and_lists_only_the_plots_it_wrote(tmp_path, fast_run) -> None:
    result, scen = fast_run
    rec = write_record(result, scen, tmp_path / "r", plots=True)
    assert rec["record_version"] == RECORD_VERSION
    on_disk = json.loads((tmp_path / "r" / "episode.json").read_text())
    assert on_disk["record_version"] == RECORD_VERSION and on_disk["plots"] == rec["plots"]
    # plots were asked for: some were written, and the record lists exactly those on disk
    assert on_disk["plots"] and set(on_disk["plots"]) == {p.name for p in (tmp_path / "r").glob("*.png")}
    assert _leftovers(tmp_path) == []


def test_demo_prints_only_files_that_exist(tmp_path, capsys) -> None:
    """``demo --scenario out-of-reach`` used to print three plots it never wrote."""
    out = tmp_path / "oor"
    assert main(["demo", *FAST, "--out", str(out)]) == 1
    line = next(ln for ln in capsys.readouterr().out.splitlines() if ln.startswith("record: "))
    folder, _, names = line[len("record: "):].partition("/episode.json")
    listed = ["episode.json", *[n.strip() for n in names.split(",") if n.strip()]]
    assert Path(folder) == out
    for name in listed:
        assert (out / name).is_file(), name
    assert set(listed) == {p.name for p in out.iterdir()}


def test_interrupted_write_leaves_no_record(tmp_path, fast_run, monkeypatch) -> None:
    """Ctrl-C after the trace is written and before the record: no episode.json, no
    orphan trace, no temporary file."""
    result, scen = fast_run
    result.trace.setdefault("t", np.zeros(3))

    def interrupted(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr(rec_mod, "_write_plots", interrupted)
    with pytest.raises(KeyboardInterrupt):
        write_record(result, scen, tmp_path / "r", plots=True)
    assert sorted(p.name for p in (tmp_path / "r").iterdir()) == []


def test_out_that_is_a_file_is_refused_before_the_run(tmp_path, capsys) -> None:
    f = tmp_path / "result.json"
    f.write_text("keep me")
    t0 = time.perf_counter()
    assert main(["demo", "--out", str(f)]) == 2
    assert time.perf_counter() - t0 < 5.0  # refused at once, not after a whole episode
    assert "is an existing file" in capsys.readouterr().err and f.read_text() == "keep me"


def test_folder_with_a_record_needs_overwrite(tmp_path, capsys) -> None:
    out = tmp_path / "r"
    assert main(["demo", *FAST, "--out", str(out)]) == 1
    first = (out / "episode.json").read_text()
    assert main(["demo", *FAST, "--out", str(out)]) == 2
    assert "already holds a record" in capsys.readouterr().err
    assert (out / "episode.json").read_text() == first
    assert main(["demo", *FAST, "--seed", "1", "--out", str(out), "--overwrite"]) == 1
    assert load_record(out)["config"]["scenario"]["seed"] == 1


def test_a_second_run_into_the_same_folder_is_refused(tmp_path) -> None:
    with OutDirLock(tmp_path / "r"):
        with pytest.raises(RecordError, match="another run"):
            with OutDirLock(tmp_path / "r"):
                pass
    assert not (tmp_path / "r" / LOCK_NAME).exists()


def test_a_lock_left_by_a_dead_process_is_taken_over(tmp_path) -> None:
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    (tmp_path / "r").mkdir()
    import socket

    (tmp_path / "r" / LOCK_NAME).write_text(f"{socket.gethostname()} {dead.pid}\n")
    with OutDirLock(tmp_path / "r") as lock:
        assert lock.path.read_text().split()[1] == str(os.getpid())


def test_check_out_dir_refuses_a_path_under_a_file(tmp_path) -> None:
    (tmp_path / "f").write_text("")
    with pytest.raises(RecordError, match="is a file"):
        check_out_dir(tmp_path / "f" / "sub")


def _stored(tmp_path: Path, fast_run, **changes) -> Path:
    result, scen = fast_run
    write_record(result, scen, tmp_path / "r", plots=False)
    p = tmp_path / "r" / "episode.json"
    doc = json.loads(p.read_text())
    for k, v in changes.items():
        if k == "seed":
            doc["config"]["scenario"]["seed"] = v
        else:
            doc[k] = v
    p.write_text(json.dumps(doc))
    return p


def test_replay_refuses_an_unknown_record_version(tmp_path, fast_run, capsys) -> None:
    p = _stored(tmp_path, fast_run, record_version=99)
    assert main(["replay", str(p)]) == 2
    assert "record_version 99" in capsys.readouterr().err


def test_replay_refuses_a_non_integer_seed(tmp_path, fast_run, capsys) -> None:
    p = _stored(tmp_path, fast_run, seed="three")
    assert main(["replay", str(p)]) == 2
    assert "seed must be a non-negative integer" in capsys.readouterr().err


def test_replay_warns_on_unknown_keys_and_replays(tmp_path, fast_run, capsys) -> None:
    p = _stored(tmp_path, fast_run, frobnicate=1)
    assert main(["replay", str(p)]) == 0
    err = capsys.readouterr().err
    assert "frobnicate" in err and "warning" in err


def test_truncated_trace_is_not_a_complete_record(tmp_path, fast_run) -> None:
    result, scen = fast_run
    write_record(result, scen, tmp_path / "r", plots=False)
    assert complete_record(tmp_path / "r", scen) is not None
    other = {**scen, "seed": scen["seed"] + 1}
    assert complete_record(tmp_path / "r", other) is None  # another configuration
    data = (tmp_path / "r" / "trace.npz").read_bytes()
    (tmp_path / "r" / "trace.npz").write_bytes(data[: len(data) // 2])
    assert complete_record(tmp_path / "r", scen) is None


# -- interrupting real runs ----------------------------------------------------------


def _spawn(args: list[str]) -> subprocess.Popen:
    env = {**os.environ, "PYTHONPATH": str(SRC), "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}
    # A child of a shell job may inherit SIGINT ignored; restore the default so Python
    # turns it into KeyboardInterrupt as it would for Ctrl-C in a terminal.
    return subprocess.Popen([sys.executable, "-m", "robot_handover.cli.main", *args], env=env, text=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))


def _interrupt_after(p: subprocess.Popen, started: Path, delay_s: float, timeout_s: float = 60.0) -> tuple[int, str]:
    """Wait until ``started`` exists (the command is past its start-up), then ``delay_s``,
    then SIGINT; returns the exit status and standard error."""
    t0 = time.perf_counter()
    while not started.exists() and p.poll() is None and time.perf_counter() - t0 < timeout_s:
        time.sleep(0.02)
    time.sleep(delay_s)
    if p.poll() is None:
        p.send_signal(signal.SIGINT)
    _, err = p.communicate(timeout=timeout_s)
    return p.returncode, err


def _assert_only_complete(folder: Path) -> list[Path]:
    """Every ``episode.json`` under ``folder`` is a complete record; no trace, plot or
    temporary file without one; returns the record folders."""
    assert _leftovers(folder) == []
    done = []
    for d in [folder, *[p for p in folder.iterdir() if p.is_dir()]]:
        files = {p.name for p in d.iterdir() if p.is_file()} - {"batch.json", "summary.json", "summary.md"}
        if "episode.json" in files:
            assert complete_record(d) is not None, d
            done.append(d)
        else:
            assert files == set(), f"{d} holds {files} without a record"
    return done


def test_sigint_during_demo_leaves_a_complete_record_or_none(tmp_path) -> None:
    seed = int(os.environ.get("HANDOVER_TEST_SEED", time.time_ns() % 2**31))
    delay = random.Random(seed).uniform(0.0, 8.0)
    out = tmp_path / "demo"
    rc, err = _interrupt_after(_spawn(["demo", "--out", str(out)]), out / LOCK_NAME, delay)
    msg = f"SIGINT {delay:.2f} s after start (HANDOVER_TEST_SEED={seed}); rc {rc}; {err[-400:]}"
    assert rc in (0, 1, 130), msg
    assert "Traceback" not in err, msg
    done = _assert_only_complete(out) if out.exists() else []
    if rc != 130:  # finished before the signal: its record is complete
        assert done == [out], msg


def test_sigint_during_batch_keeps_finished_seeds_and_resume_completes(tmp_path, capsys) -> None:
    seed = int(os.environ.get("HANDOVER_TEST_SEED", time.time_ns() % 2**31))
    delay = random.Random(seed).uniform(0.0, 3.0)
    out = tmp_path / "batch"
    args = ["batch", *FAST, "--seeds", "0-2", "--out", str(out)]
    rc, err = _interrupt_after(_spawn(args), out / "batch.json", delay)
    msg = f"SIGINT {delay:.2f} s after start (HANDOVER_TEST_SEED={seed}); rc {rc}; {err[-400:]}"
    assert rc in (0, 130) and "Traceback" not in err, msg
    done = _assert_only_complete(out)
    summary = json.loads((out / "summary.json").read_text())
    assert sorted(r["seed"] for r in summary["rows"]) == sorted(int(d.name[4:]) for d in done), msg
    finished = {r["seed"] for r in summary["rows"]}
    assert summary["complete"] == (finished == {0, 1, 2}), msg
    assert summary["pending_seeds"] == [s for s in (0, 1, 2) if s not in finished], msg
    assert rc == 130 or summary["complete"], msg
    kept = {d.name: (d / "episode.json").read_text() for d in done}
    assert main([*args, "--resume"]) == 0, msg
    final = json.loads((out / "summary.json").read_text())
    assert final["complete"] and final["episodes"] == 3 and [r["seed"] for r in final["rows"]] == [0, 1, 2]
    assert len(_assert_only_complete(out)) == 3
    for name, text in kept.items():  # finished seeds are kept, not re-run
        assert (out / name / "episode.json").read_text() == text
    err = capsys.readouterr().err
    assert err.count(": kept") == len(kept)


def test_resume_keeps_a_seed_run_with_measured_compute_charges(tmp_path, capsys) -> None:
    """A finished seed's record holds the compute durations it measured (for replay); a
    resume asking for the same configuration keeps it instead of running it again."""
    out = tmp_path / "b"
    assert main(["batch", *FAST, "--seeds", "0", "--out", str(out)]) == 0
    text = (out / "seed000" / "episode.json").read_text()
    assert json.loads(text)["config"]["scenario"]["episode"]["compute_charges_s"]  # measured, recorded
    capsys.readouterr()
    assert main(["batch", *FAST, "--seeds", "0-1", "--out", str(out), "--resume"]) == 0
    assert "seed 0: kept" in capsys.readouterr().err
    assert (out / "seed000" / "episode.json").read_text() == text


def test_resume_keeps_a_seed_whose_task_was_resolved(tmp_path, capsys) -> None:
    """The full chain asks for the tool's "designated" task and records the task it resolved
    to ("screw"); a resume compares the record with the resolved request and keeps the seed."""
    out = tmp_path / "b"
    args = ["batch", "--scenario", "out-of-reach", "--seeds", "0", "--out", str(out)]
    assert main(args) == 0
    text = (out / "seed000" / "episode.json").read_text()
    assert json.loads(text)["config"]["scenario"]["episode"]["task"] == "screw"
    capsys.readouterr()
    assert main([*args, "--resume"]) == 0
    assert "seed 0: kept" in capsys.readouterr().err
    assert (out / "seed000" / "episode.json").read_text() == text


def test_resume_refuses_another_configuration(tmp_path, capsys) -> None:
    out = tmp_path / "b"
    assert main(["batch", *FAST, "--seeds", "0", "--out", str(out)]) == 0
    assert main(["batch", *FAST, "--seeds", "0", "--out", str(out)]) == 2  # a second batch into it
    assert "already holds a record" in capsys.readouterr().err
    assert main(["batch", *FAST, "--seeds", "0", "--tool", "knife", "--out", str(out), "--resume"]) == 2
    assert "another configuration" in capsys.readouterr().err


def test_a_video_is_claimed_only_when_it_exists(tmp_path, capsys) -> None:
    """An episode that ends at planning renders at most the frames of the time its planning
    was charged: the command names the video only when the file exists ("video: none"
    otherwise), and leaves no temporary video behind."""
    out = tmp_path / "r"
    assert main(["demo", *FAST, "--out", str(out), "--video", str(tmp_path / "v.mp4")]) == 1
    said = capsys.readouterr().out
    assert ("video: none" in said) != (tmp_path / "v.mp4").exists()
    assert _leftovers(tmp_path) == []

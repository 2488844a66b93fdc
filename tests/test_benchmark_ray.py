"""The benchmark on Ray: rows do not depend on the number of workers, and a worker that
dies loses only its running episode (rerun). Skips where Ray is not installed."""

from __future__ import annotations

import pytest

from robot_handover.eval.benchmark import runner as R

ray = pytest.importorskip("ray", reason="Ray is not installed (pip install 'robot-handover[distributed]')")

from test_benchmark import short_episodes  # noqa: E402


def test_one_and_two_workers_give_identical_rows_and_a_dead_worker_is_rerun(tmp_path, monkeypatch):
    eps = short_episodes()
    one = R.run_benchmark(eps, tmp_path / "one", workers=1, progress=False)
    crash = tmp_path / "crash-markers"
    crash.mkdir()
    victim = eps[2]  # the longest of the three
    (crash / (R._safe_name(victim.episode_id) + ".crash")).write_text("")
    # The worker running the victim dies (os._exit) as it starts it: Ray reruns it.
    monkeypatch.setenv(R.CRASH_ONCE_ENV, str(crash))
    two = R.run_benchmark(eps, tmp_path / "two", workers=2, progress=False, retries=2)
    assert [p.name for p in crash.iterdir()] == [R._safe_name(victim.episode_id) + ".crashed"]
    assert [R.comparable(r) for r in one] == [R.comparable(r) for r in two]
    assert len({r["worker"] for r in two}) >= 2  # the rows came from more than one process

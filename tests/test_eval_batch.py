"""The batch logic of ``eval.batch`` on made-up records: rows, the tally, ``summary.md``,
the manifest and the ``--resume`` checks (no episode is run)."""

from __future__ import annotations

import json

import pytest

from robot_handover.errors import RecordError
from robot_handover.eval.batch import (
    BatchRow,
    batch_manifest,
    check_batch_out,
    summarise,
    summary_markdown,
    write_summary,
)


def _record(success: bool, failure: str | None = None, wall: float | None = 2.0) -> dict:
    metrics = {"episode_sim_time_s": 8.0, "real_time_factor": None if wall is None else 8.0 / wall,
               "peak_wrist_force_n": 3.25, "min_robot_receiver_distance_m": 0.071}
    if wall is not None:
        metrics["episode_wall_time_s"] = wall
    return {"success": success, "failure": failure, "failure_detail": None if success else "why", "metrics": metrics}


def test_a_row_keeps_the_summary_columns_in_order() -> None:
    row = BatchRow.from_record(3, _record(False, "dropped", wall=None))
    assert list(row.as_dict()) == ["seed", "success", "failure", "detail", "wall_s", "sim_s", "rtf",
                                   "peak_wrist_force_n", "min_distance_m"]
    assert row.failure == "dropped" and row.detail == "why" and row.wall_s is None and row.rtf is None


def test_the_tally_counts_failures_and_the_seeds_not_run() -> None:
    rows = [BatchRow.from_record(0, _record(True)), BatchRow.from_record(1, _record(False, "dropped", wall=4.0)),
            BatchRow.from_record(2, _record(False, "dropped", wall=None))]
    s = summarise("demo", "knife", [0, 1, 2, 3], rows, interrupted=True)
    assert (s.successes, s.episodes, s.complete, s.pending_seeds) == (1, 3, False, [3])
    assert s.failures == {"dropped": 2} and s.median_wall_s == 3.0 and s.median_real_time_factor == 3.0
    d = s.as_dict()
    assert list(d)[:4] == ["record_version", "scenario", "tool", "seeds"] and d["rows"][1]["seed"] == 1
    md = summary_markdown(s).splitlines()
    assert md[0] == "# demo: knife, 1/3 succeeded (interrupted: 1 of 4 seeds not run; finish with --resume)"
    assert md[4] == "| 0 | ok | 2.0 | 8.0 | 4.00 | 3.2 | 7.1 |"
    assert md[6] == "| 2 | dropped | n/a | 8.0 | n/a | 3.2 | 7.1 |"
    assert summarise("demo", "knife", [0], rows[:1], interrupted=False).complete


def test_the_summary_files(tmp_path) -> None:
    s = summarise("demo", "knife", [0], [BatchRow.from_record(0, _record(True))], interrupted=False)
    write_summary(tmp_path, s)
    assert json.loads((tmp_path / "summary.json").read_text()) == json.loads(json.dumps(s.as_dict()))
    assert (tmp_path / "summary.md").read_text() == summary_markdown(s)


def test_resume_needs_the_same_batch(tmp_path) -> None:
    base = {"name": "demo", "tool": "knife"}
    with pytest.raises(RecordError, match="no batch.json"):
        check_batch_out(tmp_path, base, resume=True, overwrite=False)
    (tmp_path / "batch.json").write_text(json.dumps(batch_manifest(base, [0, 1])))
    check_batch_out(tmp_path, base, resume=True, overwrite=False)
    with pytest.raises(RecordError, match="another configuration"):
        check_batch_out(tmp_path, {**base, "tool": "spoon"}, resume=True, overwrite=False)
    (tmp_path / "batch.json").write_text("{")
    with pytest.raises(RecordError, match="not valid JSON"):
        check_batch_out(tmp_path, base, resume=True, overwrite=False)

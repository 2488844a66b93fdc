"""The study scaffold (:mod:`robot_handover.eval.study`): a toy study run by the one
runner writes every file, resumes after a kill without running a trial twice, records a
failing trial and goes on; the CLI lists every registered study."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import pytest

from robot_handover.eval.study import STUDIES, Study, read_rows, run_study


@dataclass(frozen=True)
class ToyConfig:
    """Attributes: seeds (one trial each), scale (the row's value per seed)."""

    seeds: tuple[int, ...] = (0, 1, 2)
    scale: float = 2.0


class ToyStudy(Study):
    """One trial per seed: ``value = scale * seed``; ``fail`` holds seeds that raise on
    their first attempt (``kill``: as KeyboardInterrupt, the study stops) or always."""

    name = "toy"
    config_type = ToyConfig

    def __init__(self, fail: dict[int, str] | None = None) -> None:
        self.fail = dict(fail or {})
        self.ran: list[int] = []

    def trials(self, config: ToyConfig) -> list[dict]:
        return [{"seed": s} for s in config.seeds]

    def run_trial(self, config: ToyConfig, trial: dict) -> dict:
        seed = trial["seed"]
        self.ran.append(seed)
        how = self.fail.get(seed)
        if how == "kill":
            del self.fail[seed]
            raise KeyboardInterrupt
        if how == "error":
            raise RuntimeError(f"seed {seed} broke")
        return {**trial, "value": config.scale * seed}

    def summarise(self, config: ToyConfig, rows: list[dict]) -> dict:
        ok = [r for r in rows if "status" not in r]
        return {"trials": len(rows), "ran": len(ok), "total": sum(r["value"] for r in ok)}

    def table(self, summary: dict) -> str:
        return f"| trials | ran | total |\n|---|---|---|\n| {summary['trials']} | {summary['ran']} | " \
               f"{summary['total']:.1f} |\n"

    def plots(self, rows: list[dict], summary: dict, out_dir: Path, *, config=None) -> list[Path]:
        path = out_dir / "toy.txt"
        path.write_text(f"{summary['total']}\n")
        return [path]


def test_the_runner_writes_every_file(tmp_path) -> None:
    calls = []
    summary = run_study(ToyStudy(), ToyConfig(), tmp_path, progress=lambda d, t, s: calls.append((d, t, s)))
    assert summary == {"trials": 3, "ran": 3, "total": 6.0}
    assert json.loads((tmp_path / "config.json").read_text()) == {"study": "toy", "seeds": [0, 1, 2], "scale": 2.0}
    assert [r["value"] for r in read_rows(tmp_path / "rows.jsonl")] == [0.0, 2.0, 4.0]
    assert json.loads((tmp_path / "results.json").read_text()) == summary
    assert "| 3 | 3 | 6.0 |" in (tmp_path / "table.md").read_text()
    assert (tmp_path / "toy.txt").read_text() == "6.0\n"
    assert not (tmp_path / "trial_failures.json").exists()
    assert calls == [(1, 3, "0"), (2, 3, "1"), (3, 3, "2")]


def test_a_killed_study_resumes_without_running_a_trial_twice(tmp_path) -> None:
    study = ToyStudy(fail={2: "kill"})  # killed in the third trial's first attempt
    with pytest.raises(KeyboardInterrupt):
        run_study(study, ToyConfig(), tmp_path)
    assert [r["seed"] for r in read_rows(tmp_path / "rows.jsonl")] == [0, 1]
    assert not (tmp_path / "results.json").exists()
    summary = run_study(study, ToyConfig(), tmp_path)
    assert study.ran == [0, 1, 2, 2]  # seed 2 again (it never finished), 0 and 1 not
    assert summary == {"trials": 3, "ran": 3, "total": 6.0}
    assert [r["seed"] for r in read_rows(tmp_path / "rows.jsonl")] == [0, 1, 2]


def test_a_row_cut_short_by_a_kill_is_run_again(tmp_path) -> None:
    study = ToyStudy()
    run_study(study, ToyConfig(), tmp_path)
    rows_path = tmp_path / "rows.jsonl"
    text = rows_path.read_text()
    rows_path.write_text(text[: text.rfind("\n", 0, len(text) - 1) + 6])  # two rows and half of the third
    summary = run_study(study, ToyConfig(), tmp_path)
    assert study.ran == [0, 1, 2, 2]
    assert summary["total"] == 6.0
    assert [json.loads(line)["seed"] for line in rows_path.read_text().splitlines()] == [0, 1, 2]


def test_a_failing_trial_is_a_row_and_the_study_goes_on(tmp_path) -> None:
    study = ToyStudy(fail={1: "error"})
    labels = []
    summary = run_study(study, ToyConfig(), tmp_path, progress=lambda d, t, s: labels.append(s))
    assert summary == {"trials": 3, "ran": 2, "total": 4.0}
    rows = read_rows(tmp_path / "rows.jsonl")
    assert rows[1]["seed"] == 1 and rows[1]["status"] == "not_run_error"
    assert rows[1]["reason"] == "RuntimeError: seed 1 broke" and "Traceback" in rows[1]["traceback"]
    assert "status" not in rows[0] and "status" not in rows[2]
    assert labels[1] == "1: not_run_error"
    failures = json.loads((tmp_path / "trial_failures.json").read_text())
    assert [(f["seed"], f["kind"]) for f in failures] == [(1, "error")]
    # A rerun does not retry it (its row is there) and says the same.
    assert run_study(study, ToyConfig(), tmp_path) == summary and study.ran == [0, 1, 2]


def test_a_rerun_with_fewer_trials_summarises_only_its_own(tmp_path) -> None:
    run_study(ToyStudy(), ToyConfig(), tmp_path)
    study = ToyStudy()
    assert run_study(study, ToyConfig(seeds=(1, 2)), tmp_path) == {"trials": 2, "ran": 2, "total": 6.0}
    assert study.ran == []


def test_every_registered_study_is_a_study_and_a_sub_command(capsys) -> None:
    from robot_handover.cli.main import main

    with pytest.raises(SystemExit):
        main(["study", "--help"])
    text = capsys.readouterr().out
    assert set(STUDIES) == {"faults", "perception", "presentation", "system", "tool-use", "transfer", "transport",
                            "transport-cell"}
    for name in STUDIES:
        assert f"\n    {name} " in text, name  # a sub-command
        assert STUDIES.help(name) in text  # the listing of the scaffold's studies
        study = STUDIES[name]
        assert isinstance(study, Study) and study.name == name

"""One scaffold for the batch studies: a study declares its trials, how one trial runs
and how its rows are summarised; :func:`run_study` does the rest the same way for every
study.

A study (:class:`Study`) declares

* ``name``: its ``handover study <name>`` sub-command;
* ``trials(config)``: each trial's identifying columns (a dict of JSON scalars), in the
  order they run;
* ``run_trial(config, trial)``: one trial's row (a JSON-able dict that holds the trial's
  identifying columns);
* ``summarise(config, rows)``: the study's results (the ``results.json`` document);
* ``table(summary)``: ``table.md`` (markdown) from those results;
* optionally ``plots(rows, summary, out_dir, config=...)`` (its figures and any files of
  its own), ``config_document(config)`` (what ``config.json`` holds: by default the
  study's name and its configuration's fields), ``failed_row(trial, failure)`` (the
  study's own columns of a trial that did not run) and ``label(trial, row)`` (the
  progress line).

:func:`run_study` writes into ``out_dir``:

* ``config.json``: :meth:`Study.config_document` through :func:`config_to_dict`, the one
  converter of configurations to JSON;
* ``rows.jsonl``: one row per trial, appended (and synced) as each trial finishes; a rerun
  into the same folder reads it back and skips every trial whose identifying columns are
  there (a last line cut short by a kill is dropped, so that trial runs again);
* ``table.md``, ``results.json`` and the study's plots; ``trial_failures.json`` (the
  tracebacks) when a trial failed.

The rows summarised are those of the configuration's trials, in trial order, each as it
reads back from ``rows.jsonl``: a resumed run and a fresh one give the same results, and
rows of trials the configuration no longer has are left out.

A trial that raises is recorded, not the end of the study (:func:`guarded`): its row is
its identifying columns, the study's :meth:`Study.failed_row` columns, ``status``
(``"not_run_setup"`` or ``"not_run_error"``), ``reason`` and ``traceback``; the rows of
trials that ran have no ``status`` unless the study gives them one (tool-use: ``"ok"``). Progress is one signature for every study:
``progress(done, total, label)`` after each trial run, ``done`` counting the trials up to
this one (those resumed from the rows included) out of ``total``.

:data:`STUDIES` lists the studies on this scaffold by name; a study's module is imported
only when the study is looked up, so listing them (``handover study --help``) stays cheap.
"""

from __future__ import annotations

import importlib
import json
import os
from abc import ABC, abstractmethod
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any, Callable

import numpy as np

from robot_handover.eval.config_io import config_to_dict
from robot_handover.eval.studies.trials import TrialFailure, guarded, write_failures

#: ``progress(done, total, label)``: trials done so far (resumed ones included), all the
#: study's trials, one line about the trial just run.
Progress = Callable[[int, int, str], None]

ROWS_FILE = "rows.jsonl"


class Study(ABC):
    """A batch study on the shared scaffold (see the module's docstring).

    Attributes:
        name: the ``handover study`` sub-command.
        config_type: the study's configuration, a (frozen) dataclass.
    """

    name: str = ""
    config_type: type = object

    @abstractmethod
    def trials(self, config) -> list[dict]:
        """Each trial's identifying columns, in the order they run."""

    @abstractmethod
    def run_trial(self, config, trial: dict) -> dict:
        """One trial's row (holds ``trial``'s columns)."""

    @abstractmethod
    def summarise(self, config, rows: list[dict]) -> dict:
        """The study's results (``results.json``) from the rows of ``config``'s trials, in
        trial order."""

    @abstractmethod
    def table(self, summary: dict) -> str:
        """``table.md``: the results as markdown."""

    def plots(self, rows: list[dict], summary: dict, out_dir: Path, *, config=None) -> list[Path]:
        """Write the study's figures (and any further files of its own) into ``out_dir``;
        the paths written (none by default). ``config``: the study's configuration, for a
        figure that re-runs a trial to draw its time series (rows hold no traces)."""
        return []

    def config_document(self, config) -> dict:
        """What ``config.json`` holds (dataclasses allowed anywhere; the runner converts):
        by default the study's name and its configuration's fields."""
        return {"study": self.name, **config_to_dict(config)}

    def failed_row(self, trial: dict, failure: TrialFailure) -> dict:
        """The study's own columns for a trial that raised (``status``, ``reason`` and
        ``traceback`` are added by the runner); none by default."""
        return {}

    def label(self, trial: dict, row: dict) -> str:
        """The progress line after ``trial`` gave ``row``."""
        what = " ".join(str(v) for v in trial.values())
        return f"{what}: {row['status']}" if "status" in row else what


def trial_key(columns: list[str], row: dict) -> str:
    """The identity of a trial: the values of its identifying ``columns`` in ``row`` (a
    trial or a row read back), as a string equal for both."""
    return json.dumps([config_to_dict(row.get(k)) for k in columns], default=str)


def read_rows(path: Path) -> list[dict]:
    """The rows in ``path`` (none when it does not exist). A last line without its newline
    (the write was cut short) is dropped and the file cut back to the last whole row, so
    that the next append starts on a line of its own."""
    path = Path(path)
    if not path.exists():
        return []
    text = path.read_text()
    if text and not text.endswith("\n"):
        text = text[: text.rfind("\n") + 1]
        write_atomic(path, text)
    return [json.loads(line) for line in text.splitlines() if line.strip()]


def append_row(path: Path, row: dict) -> dict:
    """Append ``row`` to ``path`` as one JSON line, written in one call and synced to disk;
    returns the row as it reads back (so that a resumed run summarises the same values)."""
    line = json.dumps(row, default=_json_scalar)
    with open(path, "a") as f:
        f.write(line + "\n")
        f.flush()
        os.fsync(f.fileno())
    return json.loads(line)


def _json_scalar(v: Any) -> Any:
    """A numpy scalar as its Python value (``json.dumps``'s ``default``); else its ``str``."""
    return v.item() if isinstance(v, np.generic) else str(v)


def write_atomic(path: Path, text: str) -> Path:
    """Write ``text`` to ``path`` through a temporary file and a rename."""
    from robot_handover.eval.record import atomic_write_text  # the episode's stack: imported when used

    return atomic_write_text(Path(path), text)


def write_csv(path: Path, rows: list[dict], empty_header: tuple[str, ...] = ()) -> Path:
    """``rows`` as CSV at ``path``: one column per key (in the order the keys first appear),
    ``empty_header`` when there are no rows."""
    import csv

    keys = list(dict.fromkeys(k for r in rows for k in r)) or list(empty_header)
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=keys)
        w.writeheader()
        w.writerows(rows)
    return Path(path)


def trial_row(study: Study, config, trial: dict) -> dict:
    """Run one trial under :func:`guarded`: its row, or the row of its failure
    (:meth:`Study.failed_row`, ``status``, ``reason``, ``traceback``)."""
    row, failure = guarded(study.run_trial, config, trial)
    if failure is None:
        return row
    return {**trial, **study.failed_row(trial, failure), **failure.as_row(), "traceback": failure.traceback}


def _write_failures(out: Path, trials: list[dict], rows: list[dict]) -> None:
    """``trial_failures.json`` from the failed rows (removed when none failed)."""
    failures = [({k: r.get(k) for k in t}, TrialFailure(r["status"].removeprefix("not_run_"), r.get("reason", ""),
                                                         r.get("traceback", "")))
                for t, r in zip(trials, rows) if str(r.get("status", "")).startswith("not_run_")]
    write_failures(out / "trial_failures.json", failures)


def run_study(study: Study, config, out_dir: Path, progress: Progress | None = None) -> dict:
    """Run every trial of ``study`` under ``config`` not yet in ``out_dir/rows.jsonl`` and
    write the study's files (see the module's docstring); returns :meth:`Study.summarise`."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    rows_path = out / ROWS_FILE
    write_atomic(out / "config.json", json.dumps(config_to_dict(study.config_document(config)), indent=2, default=str))
    trials = study.trials(config)
    columns = list(trials[0]) if trials else []
    done = {trial_key(columns, r): r for r in read_rows(rows_path)}
    for n, trial in enumerate(trials, 1):
        key = trial_key(columns, trial)
        if key in done:
            continue
        row = append_row(rows_path, trial_row(study, config, trial))
        done[key] = row
        if progress is not None:
            progress(n, len(trials), study.label(trial, row))
    rows = [done[trial_key(columns, t)] for t in trials]
    _write_failures(out, trials, rows)
    summary = study.summarise(config, rows)
    write_atomic(out / "table.md", study.table(summary))
    write_atomic(out / "results.json", json.dumps(summary, indent=2, default=float))
    study.plots(rows, summary, out, config=config)
    return summary


class StudyRegistry(Mapping):
    """The studies on the scaffold by name, each imported when first looked up.

    ``entries`` maps a name to ``(module, attribute, help)``: where the :class:`Study`
    instance is and one line about it (shown without importing the study).
    """

    def __init__(self, entries: dict[str, tuple[str, str, str]]) -> None:
        self._entries = dict(entries)
        self._loaded: dict[str, Study] = {}

    def __getitem__(self, name: str) -> Study:
        if name not in self._loaded:
            module, attr, _ = self._entries[name]
            study = getattr(importlib.import_module(module), attr)
            if study.name != name:
                raise RuntimeError(f"study {module}.{attr} is named {study.name!r}, registered as {name!r}")
            self._loaded[name] = study
        return self._loaded[name]

    def __iter__(self) -> Iterator[str]:
        return iter(self._entries)

    def __len__(self) -> int:
        return len(self._entries)

    def help(self, name: str) -> str:
        """One line about study ``name`` (no import)."""
        return self._entries[name][2]


#: Every study on the scaffold: ``handover study <name>``.
STUDIES: StudyRegistry = StudyRegistry({
    "faults": ("robot_handover.eval.studies.fault_study", "STUDY",
               "the whole system under injected faults (held, stopped, released, dropped)"),
    "system": ("robot_handover.eval.studies.system_study", "STUDY",
               "the whole system, the baseline and each part's ablation in the cell"),
    "perception": ("robot_handover.eval.studies.perception_study", "STUDY",
                   "RGB-D perception of tools: pose error, gates, latency, handle keypoints (000 §II-B, 001 §IV)"),
    "presentation": ("robot_handover.eval.studies.presentation_study", "STUDY",
                     "task-oriented grasp and presentation vs typical/safe handovers (papers 000, 001)"),
    "tool-use": ("robot_handover.eval.studies.tool_use_study", "STUDY",
                 "tool recognition and use without tool learning (paper 004)"),
    "transfer": ("robot_handover.eval.studies.transfer_study", "STUDY",
                 "object transfer: grip-force release vs simple rules (paper 003)"),
    "transport": ("robot_handover.eval.studies.transport_study", "STUDY",
                  "reactive DMP transport under perturbed receivers (paper 002)"),
    "transport-cell": ("robot_handover.eval.studies.transport_cell_study", "STUDY",
                       "reactive DMP transport, whole episodes in the MuJoCo cell (paper 002)"),
})

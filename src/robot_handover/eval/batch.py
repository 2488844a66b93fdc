"""A scenario over many seeds: one record folder per seed, a manifest, a tally (layer 11).

A batch folder holds ``batch.json`` (the manifest: the configuration every seed shares
and the seeds), one record folder ``seedNNN/`` per seed (:func:`run_scenario`) and
``summary.json`` / ``summary.md`` (:func:`summarise`, :func:`summary_markdown`). With
``resume`` a seed whose complete record matches the configuration is kept, not run again.

    >>> rows = [BatchRow(0, True, None, None, 1.0, 8.0, 8.0, 3.2, 0.3)]
    >>> summarise("demo", "screwdriver", [0, 1], rows, interrupted=False).pending_seeds
    [1]
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Iterator

import numpy as np

from robot_handover.errors import RecordError
from robot_handover.eval.record import (
    RECORD_VERSION,
    as_json_data,
    check_out_dir,
    clear_record,
    complete_record,
)
from robot_handover.eval.scenario_config import ScenarioConfig


@dataclass(frozen=True)
class BatchRow:
    """One seed's outcome in the summary.

    Attributes:
        seed: the scenario seed. success: the episode succeeded.
        failure: the failure code, or None. detail: the failure's detail, or None.
        wall_s: episode wall-clock time [s]. sim_s: simulated time [s].
        rtf: real-time factor (sim / wall). peak_wrist_force_n: peak wrist force [N].
        min_distance_m: minimum robot-receiver distance [m]. (None where not measured.)
    """

    seed: int
    success: bool
    failure: str | None
    detail: str | None
    wall_s: float | None
    sim_s: float | None
    rtf: float | None
    peak_wrist_force_n: float | None
    min_distance_m: float | None

    @classmethod
    def from_record(cls, seed: int, rec: dict) -> "BatchRow":
        """The row of the episode record ``rec`` of ``seed``."""
        m = rec["metrics"]
        return cls(seed, rec["success"], rec["failure"], rec["failure_detail"], m.get("episode_wall_time_s"),
                   m.get("episode_sim_time_s"), m.get("real_time_factor"), m.get("peak_wrist_force_n"),
                   m.get("min_robot_receiver_distance_m"))

    def as_dict(self) -> dict:
        """The row as ``summary.json`` keeps it (the fields in order)."""
        return asdict(self)


@dataclass(frozen=True)
class SeedOutcome:
    """One seed of a batch done (:func:`iter_batch`).

    Attributes:
        index: position of the seed in the batch (0-based). seed: the seed.
        row: its summary row. record: its episode record (a dict).
        kept: True when a complete record from an earlier run was kept (``resume``).
    """

    index: int
    seed: int
    row: BatchRow
    record: dict
    kept: bool


@dataclass(frozen=True)
class BatchSummary:
    """The tally of a batch's finished seeds (``summary.json``).

    Attributes:
        scenario, tool: the shared configuration's name and tool. seeds: all seeds asked.
        successes: successful episodes. episodes: finished episodes.
        complete: every seed finished and the batch not interrupted.
        pending_seeds: seeds not finished. failures: failure code -> count.
        median_wall_s: median episode wall time [s] (None: none measured).
        median_real_time_factor: median real-time factor (None: none measured).
        rows: the finished seeds' rows, in run order.
    """

    scenario: str
    tool: str
    seeds: list[int]
    successes: int
    episodes: int
    complete: bool
    pending_seeds: list[int]
    failures: dict[str, int]
    median_wall_s: float | None
    median_real_time_factor: float | None
    rows: list[BatchRow]

    def as_dict(self) -> dict:
        """``summary.json``'s content: the record version, then the fields in order."""
        d = {"record_version": RECORD_VERSION, **{k: getattr(self, k) for k in self.__dataclass_fields__}}
        d["rows"] = [r.as_dict() for r in self.rows]
        return d


def batch_manifest(base_dict: dict, seeds: list[int]) -> dict:
    """``batch.json``: the configuration every seed shares (``base_dict``, without the seed) and the seeds."""
    return {"record_version": RECORD_VERSION, "kind": "batch", "config": base_dict, "seeds": seeds}


def check_batch_out(out: Path, base_dict: dict, resume: bool, overwrite: bool) -> None:
    """Check that ``out`` may take the batch: fresh or ``overwrite`` (see
    :func:`~robot_handover.eval.record.check_out_dir`), or with ``resume`` a batch run with
    the same configuration ``base_dict``.

    Raises:
        RecordError: with ``resume``, no ``batch.json`` in ``out``, an unreadable one, or one
            of another configuration (the folder named).
    """
    if not resume:
        check_out_dir(out, overwrite)
        return
    path = out / "batch.json"
    if not path.is_file():
        raise RecordError(f"--resume: {out} holds no batch (no batch.json); run without --resume first")
    try:
        old = json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise RecordError(f"--resume: {path} is not valid JSON ({exc})") from None
    if not isinstance(old, dict) or old.get("config") != as_json_data(base_dict):
        raise RecordError(f"--resume: the batch in {out} was run with another configuration (see {path}); "
                          "give the same options, or a new --out")


def iter_batch(base: ScenarioConfig, seeds: list[int], out: Path, resume: bool = False,
               overwrite: bool = False) -> Iterator[SeedOutcome]:
    """Run ``base`` with each seed into ``out/seedNNN`` (no plots), yielding each seed's
    outcome as it finishes; with ``resume`` a seed whose complete record matches its
    configuration is kept. With ``resume`` or ``overwrite`` a seed's folder is cleared
    before it runs. An interrupt (Ctrl-C) propagates from the seed running."""
    from robot_handover.eval.scenarios import config_to_dict, run_scenario

    recorded_as = _recorded_config(base) if resume else None
    for i, seed in enumerate(seeds):
        cfg = replace(base, seed=seed)
        folder = out / f"seed{seed:03d}"
        rec = complete_record(folder, config_to_dict(recorded_as(cfg))) if recorded_as is not None else None
        if rec is not None:
            yield SeedOutcome(i, seed, BatchRow.from_record(seed, rec), rec, kept=True)
            continue
        if resume or overwrite:
            clear_record(folder)
        rec = run_scenario(cfg, folder, plots=False).record
        yield SeedOutcome(i, seed, BatchRow.from_record(seed, rec), rec, kept=False)


def _recorded_config(base: ScenarioConfig):
    """``cfg -> cfg`` as its record keeps it (``scenario_run.resolve``: the designated task
    named, the physical person's profile): a kept record is compared with that, not with the
    request (a default demo asks for "designated" and records "screw", so no seed was kept)."""
    from robot_handover.eval.scenario_run import resolve
    from robot_handover.planning.tool_prep import TOOL_OPTIONS, prepare_tool

    tool = prepare_tool(base.tool, **{k: base.options[k] for k in TOOL_OPTIONS if k in base.options})
    return lambda cfg: resolve(cfg, tool)


def summarise(scenario: str, tool: str, seeds: list[int], rows: list[BatchRow], interrupted: bool) -> BatchSummary:
    """The tally of the finished ``rows`` of a batch over ``seeds``."""
    reasons: dict[str, int] = {}
    for r in rows:
        if not r.success:
            reasons[r.failure] = reasons.get(r.failure, 0) + 1
    walls = [r.wall_s for r in rows if r.wall_s is not None]
    rtfs = [r.rtf for r in rows if r.rtf is not None]
    done = {r.seed for r in rows}
    return BatchSummary(scenario=scenario, tool=tool, seeds=seeds, successes=sum(r.success for r in rows),
                        episodes=len(rows), complete=not interrupted and len(rows) == len(seeds),
                        pending_seeds=[s for s in seeds if s not in done], failures=reasons,
                        median_wall_s=float(np.median(walls)) if walls else None,
                        median_real_time_factor=float(np.median(rtfs)) if rtfs else None, rows=list(rows))


def fmt_value(v: float | None, scale: float = 1.0, fmt: str = ".1f") -> str:
    """``v * scale`` formatted with ``fmt``, or "n/a" for None."""
    return "n/a" if v is None else format(v * scale, fmt)


def summary_markdown(summary: BatchSummary) -> str:
    """``summary.md``: a title with the tally (and the seeds not run) and one table row per seed."""
    s = summary
    title = f"# {s.scenario}: {s.tool}, {s.successes}/{s.episodes} succeeded"
    if s.pending_seeds:
        title += f" (interrupted: {len(s.pending_seeds)} of {len(s.seeds)} seeds not run; finish with --resume)"
    lines = [title, "", "| seed | outcome | wall [s] | sim [s] | RTF | peak wrist force [N] | min distance [cm] |",
             "|---|---|---|---|---|---|---|"]
    for r in s.rows:
        lines.append(f"| {r.seed} | {'ok' if r.success else r.failure} | {fmt_value(r.wall_s)} | {fmt_value(r.sim_s)} | "
                     f"{fmt_value(r.rtf, fmt='.2f')} | {fmt_value(r.peak_wrist_force_n)} | "
                     f"{fmt_value(r.min_distance_m, 100)} |")
    return "\n".join(lines) + "\n"


def write_summary(out: Path, summary: BatchSummary) -> None:
    """``summary.json`` and ``summary.md`` of ``summary`` in ``out`` (each written atomically)."""
    from robot_handover.eval.record import atomic_write_json, atomic_write_text

    atomic_write_json(out / "summary.json", summary.as_dict())
    atomic_write_text(out / "summary.md", summary_markdown(summary))


def run_batch(base: ScenarioConfig, seeds: list[int], out: Path, resume: bool = False,
              overwrite: bool = False) -> BatchSummary:
    """The whole batch: check ``out``, write the manifest, run every seed
    (:func:`iter_batch`), write and return the summary."""
    from robot_handover.eval.record import OutDirLock, atomic_write_json
    from robot_handover.eval.scenarios import config_to_dict

    base_dict = {k: v for k, v in config_to_dict(base).items() if k != "seed"}
    check_batch_out(out, base_dict, resume, overwrite)
    with OutDirLock(out):
        atomic_write_json(out / "batch.json", batch_manifest(base_dict, seeds))
        rows = [o.row for o in iter_batch(base, seeds, out, resume, overwrite)]
        summary = summarise(base.name, base.tool, seeds, rows, interrupted=False)
        write_summary(out, summary)
    return summary

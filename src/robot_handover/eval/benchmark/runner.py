"""The benchmark runner: episodes as independent tasks, one JSON line per result.

``--workers 1`` (no ``--address``) runs the episodes one after the other in this
process; more workers, or ``--address`` for a running Ray cluster, run them as Ray
tasks (the ``distributed`` extra, imported only then). Each finished episode is
appended to ``results.jsonl`` as one line (written in one ``write`` and fsynced, so
an interrupted run leaves whole lines, and at worst one torn last line, which the
next run drops). Running the same command again resumes: episodes whose id is
already in the results are skipped. A worker process that dies loses only the
episode it was running; Ray reruns it (``max_retries``).

Rows hold the episode's resolved scenario configuration, its outcome, the
protocol's checks and the metrics; wall-clock fields (:data:`WALL_FIELDS`) are the
only ones that depend on the machine or the number of workers.
"""

from __future__ import annotations


import json
import os
import socket
import sys
import time
from dataclasses import asdict
from pathlib import Path
from typing import Callable, Iterable

from robot_handover.eval.benchmark.splits import BenchEpisode
from robot_handover.errors import ConfigError

RESULTS = "results.jsonl"
RUN_FILE = "run.json"
#: Row fields (and metric-name fragments) that measure the machine, not the episode.
WALL_FIELDS: tuple[str, ...] = ("wall_s", "cpu_s", "worker", "finished_at", "attempt")
WALL_METRIC_MARKERS: tuple[str, ...] = ("wall_time", "real_time_factor", "wall_s")
#: Fault injection for the runner's tests: a folder; a worker that starts an episode
#: with a file ``<episode folder name>.crash`` there renames it ``.crashed`` and dies
#: (``os._exit``), as a worker killed by the machine would.
CRASH_ONCE_ENV = "HANDOVER_BENCH_CRASH_ONCE_DIR"


def comparable(row: dict) -> dict:
    """``row`` without the wall-clock fields (for comparing runs across machines/workers)."""
    out = {k: v for k, v in row.items() if k not in WALL_FIELDS}
    out["metrics"] = {k: v for k, v in row.get("metrics", {}).items()
                      if not any(m in k for m in WALL_METRIC_MARKERS)}
    return out


def _safe_name(episode_id: str) -> str:
    return "".join(ch if ch.isalnum() or ch in "-_.=" else "_" for ch in episode_id.replace("/", "__"))


def episode_dir(run_dir: Path, episode_id: str) -> Path:
    """The folder of one episode's record (``episode.json``, ``trace.npz``)."""
    return Path(run_dir) / "episodes" / _safe_name(episode_id)


def run_episode(ep: BenchEpisode, run_dir: str | None) -> dict:
    """Run one benchmark episode and return its result row (the task a worker runs).

    Writes the record (without plots) to :func:`episode_dir` when ``run_dir`` is given.
    An exception inside the episode becomes a row with ``error`` set (the run goes on).
    """
    crash_dir = os.environ.get(CRASH_ONCE_ENV)
    if crash_dir:
        marker = Path(crash_dir) / (_safe_name(ep.episode_id) + ".crash")
        if marker.exists():
            marker.rename(marker.with_suffix(".crashed"))
            os._exit(3)
    from robot_handover.eval.benchmark.protocol import evaluate
    from robot_handover.eval.scenarios import config_to_dict, run_scenario
    from robot_handover.tools.registry import get_tool

    t0, c0 = time.perf_counter(), time.process_time()
    cfg = ep.scenario()
    row = {"episode_id": ep.episode_id, "split": ep.spec.split, "split_version": ep.spec.version,
           "index": ep.spec.index, "parts": asdict(ep.parts), "spec": asdict(ep.spec),
           "scenario": config_to_dict(cfg)}
    out_dir = episode_dir(Path(run_dir), ep.episode_id) if run_dir is not None else None
    try:
        out = run_scenario(cfg, out_dir=out_dir, plots=False)
        verdict = evaluate(out.record, out.result.trace, get_tool(cfg.tool))
        row.update(verdict.to_dict())
        row.update(error=None, episode_success=out.record["success"], failure=out.record["failure"],
                   failure_detail=out.record["failure_detail"], failure_t_s=verdict.failure_time_s(),
                   metrics=out.record["metrics"], phases=out.record["phases"])
    except Exception as exc:  # noqa: BLE001 - one broken episode must not end the benchmark
        row.update(success=False, first_failure="error", checks=[], error=f"{type(exc).__name__}: {exc}",
                   episode_success=False, failure=None, failure_detail="", failure_t_s=None, metrics={}, phases=[])
    row["record_dir"] = None if out_dir is None else str(out_dir.relative_to(run_dir))
    row["wall_s"] = time.perf_counter() - t0
    row["cpu_s"] = time.process_time() - c0  # this process's CPU time: the episode's cost on an idle core
    row["worker"] = f"{socket.gethostname()}:{os.getpid()}"
    row["finished_at"] = time.time()
    return row


# ----------------------------------------------------------------------------- results file


def read_results(path: Path) -> list[dict]:
    """The whole rows of a results file (a torn last line is ignored)."""
    path = Path(path)
    if not path.is_file():
        return []
    rows = []
    for line in path.read_text().splitlines():
        try:
            rows.append(json.loads(line))
        except json.JSONDecodeError:
            continue
    return rows


class ResultsFile:
    """Appends one JSON line per result: one ``write`` of the whole line, then fsync."""

    def __init__(self, path: Path) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._drop_torn_tail()
        self.fd = os.open(self.path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)

    def _drop_torn_tail(self) -> None:
        if not self.path.is_file():
            return
        data = self.path.read_bytes()
        if data and not data.endswith(b"\n"):
            keep = data.rfind(b"\n") + 1
            with open(self.path, "r+b") as f:
                f.truncate(keep)
                f.flush()
                os.fsync(f.fileno())

    def append(self, row: dict) -> None:
        line = (json.dumps(row, sort_keys=True, allow_nan=False, default=_json_default) + "\n").encode()
        os.write(self.fd, line)
        os.fsync(self.fd)

    def close(self) -> None:
        os.close(self.fd)


def _json_default(o):
    import numpy as np

    if isinstance(o, (np.floating, np.integer, np.bool_)):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(f"not JSON-serialisable: {type(o).__name__}")


def _write_run_file(run_dir: Path, run_info: dict) -> None:
    """Write (or check against) the run's configuration: a resumed run must be the same run."""
    path = run_dir / RUN_FILE
    if path.is_file():
        old = json.loads(path.read_text())
        if old.get("episodes") != run_info["episodes"]:
            raise ConfigError(f"{run_dir} holds a different benchmark run (splits, part configurations or subset "
                             f"differ: {old.get('args')}); use another --out folder")
        return
    tmp = path.with_suffix(".tmp")
    tmp.write_text(json.dumps(run_info, indent=2))
    os.replace(tmp, path)


# ----------------------------------------------------------------------------- progress


class Progress:
    """A progress bar with ETA: tqdm when installed, else one line on stderr per result."""

    def __init__(self, total: int, done: int, enabled: bool = True) -> None:
        self.total, self.done, self.enabled = total, done, enabled
        self.t0, self.new = time.perf_counter(), 0
        self.bar = None
        if enabled:
            try:
                from tqdm import tqdm

                self.bar = tqdm(total=total, initial=done, unit="ep", dynamic_ncols=True, file=sys.stderr)
            except ImportError:
                self.bar = None

    def update(self, row: dict) -> None:
        self.done += 1
        self.new += 1
        if not self.enabled:
            return
        status = "ok" if row.get("success") else row.get("first_failure")
        if self.bar is not None:
            self.bar.set_postfix_str(f"{row['episode_id'][-48:]} {status}")
            self.bar.update(1)
            return
        rate = self.new / max(time.perf_counter() - self.t0, 1e-9)
        eta = (self.total - self.done) / max(rate, 1e-9)
        print(f"[{self.done}/{self.total}] {row['episode_id']} {status} | {rate * 3600:.0f} ep/h, "
              f"ETA {eta / 60:.1f} min", file=sys.stderr, flush=True)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


# ----------------------------------------------------------------------------- Ray


def _import_ray():
    try:
        import ray
    except ImportError:
        raise ImportError("running on more than one worker or on a cluster needs Ray: "
                          "pip install 'robot-handover[distributed]' (or use --workers 1)") from None
    return ray


def check_address(address: str, timeout_s: float = 5.0) -> None:
    """Fail fast when nothing answers at a Ray ``host:port`` (``ray://host:port`` too).

    Raises:
        ValueError: the address is malformed or nothing accepts a connection there.
    """
    if address == "auto":
        return
    hostport = address.split("://", 1)[-1]
    host, _, port = hostport.rpartition(":")
    if not host or not port.isdigit():
        raise ConfigError(f"--address {address!r}: expected host:port (e.g. 10.0.0.5:6379), ray://host:10001 or auto")
    try:
        with socket.create_connection((host, int(port)), timeout=timeout_s):
            pass
    except OSError as exc:
        raise ConfigError(f"no Ray cluster answers at {address!r} ({type(exc).__name__}: {exc}); start one with "
                         "'ray start --head' there or run locally with --workers N") from None


def _ray_rows(pending: list[BenchEpisode], run_dir: Path, workers: int, address: str | None,
              retries: int) -> Iterable[dict]:
    """Run ``pending`` as Ray tasks; yield the rows as they finish."""
    ray = _import_ray()
    if address is not None:
        check_address(address)
        ray.init(address=address, log_to_driver=False)
    else:
        ray.init(num_cpus=workers, include_dashboard=False, log_to_driver=False,
                 runtime_env={"env_vars": {k: os.environ[k] for k in ("PYTHONPATH", "MUJOCO_GL", CRASH_ONCE_ENV)
                                           if k in os.environ}})
    task = ray.remote(num_cpus=1, max_retries=retries)(run_episode)
    try:
        in_flight = {}
        todo = list(pending)
        limit = max(1, int(ray.cluster_resources().get("CPU", workers))) * 2
        while todo or in_flight:
            while todo and len(in_flight) < limit:
                ep = todo.pop(0)
                in_flight[task.remote(ep, str(run_dir))] = ep
            ready, _ = ray.wait(list(in_flight), num_returns=1)
            ep = in_flight.pop(ready[0])
            try:
                yield ray.get(ready[0])
            except (ray.exceptions.WorkerCrashedError, ray.exceptions.RayTaskError,
                    ray.exceptions.NodeDiedError) as exc:
                print(f"episode {ep.episode_id} lost after {retries} retries ({type(exc).__name__}); "
                      "it is not in the results and runs again on resume", file=sys.stderr)
    finally:
        ray.shutdown()


# ----------------------------------------------------------------------------- entry point


def run_benchmark(episodes: list[BenchEpisode], run_dir: Path, workers: int = 1, address: str | None = None,
                  run_info: dict | None = None, progress: bool = True, retries: int = 2,
                  on_row: Callable[[dict], None] | None = None) -> list[dict]:
    """Run every episode not yet in ``run_dir/results.jsonl``; returns all rows of the run.

    Args:
        episodes: the run's episodes (``splits.episodes``). run_dir: the run folder.
        workers: local worker processes (1 and no ``address``: in this process).
        address: a Ray cluster address (``host:port``, ``ray://host:port`` or ``auto``).
        run_info: the run's configuration, written to ``run.json`` (checked on resume).
        retries: reruns of an episode whose worker died (Ray ``max_retries``).
    """
    if workers < 1:
        raise ConfigError(f"--workers must be >= 1, got {workers}")
    ids = [e.episode_id for e in episodes]
    if len(set(ids)) != len(ids):
        raise ConfigError("duplicate episode ids in the run")
    run_dir = Path(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    info = dict(run_info or {})
    info["episodes"] = ids
    _write_run_file(run_dir, info)
    results = ResultsFile(run_dir / RESULTS)
    done = {r["episode_id"] for r in read_results(results.path)}
    pending = [e for e in episodes if e.episode_id not in done]
    bar = Progress(len(episodes), len(episodes) - len(pending), progress)
    try:
        if workers == 1 and address is None:
            rows: Iterable[dict] = (run_episode(e, str(run_dir)) for e in pending)
        else:
            rows = _ray_rows(pending, run_dir, workers, address, retries)
        for row in rows:
            if row["episode_id"] in done:
                continue  # a retried task that had already reported
            results.append(row)
            done.add(row["episode_id"])
            bar.update(row)
            if on_row is not None:
                on_row(row)
    finally:
        bar.close()
        results.close()
    order = {i: k for k, i in enumerate(ids)}
    return sorted((r for r in read_results(run_dir / RESULTS) if r["episode_id"] in order),
                  key=lambda r: order[r["episode_id"]])


def rescore(run_dir: Path) -> list[dict]:
    """Score every row of a run again with the current protocol from the records on disk
    (``episode.json`` + ``trace.npz``), and replace ``results.jsonl`` atomically.
    Rows without a record (an error row) are kept as they are."""
    import numpy as np

    from robot_handover.eval.benchmark.protocol import evaluate
    from robot_handover.tools.registry import get_tool

    run_dir = Path(run_dir)
    rows = read_results(run_dir / RESULTS)
    if not rows:
        raise FileNotFoundError(f"no benchmark results in {run_dir / RESULTS}")
    for row in rows:
        if not row.get("record_dir") or row.get("error"):
            continue
        rec_dir = run_dir / row["record_dir"]
        rec = json.loads((rec_dir / "episode.json").read_text())
        trace = dict(np.load(rec_dir / "trace.npz"))
        verdict = evaluate(rec, trace, get_tool(row["scenario"]["tool"]))
        row.update(verdict.to_dict())
        row["failure_t_s"] = verdict.failure_time_s()
    tmp = run_dir / (RESULTS + ".tmp")
    with open(tmp, "w") as f:
        for row in rows:
            f.write(json.dumps(row, sort_keys=True, allow_nan=False, default=_json_default) + "\n")
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, run_dir / RESULTS)
    return rows

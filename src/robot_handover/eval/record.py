"""The episode record: ``episode.json``, ``trace.npz`` and plots in one folder.

``episode.json`` holds ``record_version`` (:data:`RECORD_VERSION`), ``success``,
``failure`` (null or one reason of :data:`robot_handover.episode.failures.FAILURES`),
``failure_detail``, ``metrics`` (units in the key names), ``phases`` (name, start, end,
duration [s]), ``events``, ``plans``, the resolved ``config`` (enough to replay the
episode with ``handover replay episode.json``), ``plots`` (the PNG files written
beside it) and version information.

Records survive interruptions: every file is written to a temporary name in the
same folder and renamed into place (``os.replace``, atomic on POSIX), the trace and
plots first and ``episode.json`` last, so a folder either holds a complete record or
no ``episode.json`` at all. :func:`check_out_dir` refuses, before a run, an ``--out``
that is a file or already holds a record (unless overwriting), and
:class:`OutDirLock` keeps two runs from writing into one folder.
"""

from __future__ import annotations

import json
import os
import platform
import shutil
import socket
import sys
import tempfile
from datetime import datetime, timezone
from pathlib import Path
from typing import Callable, Iterable

import numpy as np

from robot_handover import __version__
from robot_handover.episode.runner import EpisodeResult
from robot_handover.errors import RecordError

#: Version of the ``episode.json`` layout written by this code.
RECORD_VERSION = 1
#: Versions :func:`load_record` reads; 0 stands for records written before the field
#: existed (robot_handover 0.1.0, the same layout without ``record_version``).
READABLE_RECORD_VERSIONS = (0, 1)
#: Top-level keys of an episode record; others are reported by :func:`unknown_keys`.
RECORD_KEYS = frozenset({"record_version", "success", "failure", "failure_detail", "metrics", "phases", "events",
                         "plans", "config", "versions", "written_at", "plots", "video"})
#: Files that make up an episode record, and those of a batch folder.
RECORD_FILES = ("episode.json", "trace.npz", "phases.png", "distance.png", "wrist_force.png", "tool_use.json")
BATCH_FILES = ("batch.json", "summary.json", "summary.md")
LOCK_NAME = ".handover.lock"


def _jsonable(obj):
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _jsonable(obj.tolist())
    if isinstance(obj, (np.floating,)):
        obj = float(obj)
    if isinstance(obj, (np.integer,)):
        return int(obj)
    if isinstance(obj, (np.bool_,)):
        return bool(obj)
    if isinstance(obj, float) and not np.isfinite(obj):
        return None
    return obj


def as_json_data(obj) -> object:
    """``obj`` as it reads back from JSON (tuples as lists, non-finite floats as None):
    what a stored configuration is compared with."""
    return json.loads(json.dumps(_jsonable(obj)))


# -- atomic files -----------------------------------------------------------------


def temporary_name(path: Path) -> Path:
    """A temporary name beside ``path`` (same folder, so the rename is atomic) that keeps
    its suffix (writers such as ffmpeg choose the format from it)."""
    return path.with_name(f".{path.stem}.tmp-{os.getpid()}{path.suffix}")


def atomic_write(path: Path, write: Callable[[Path], None]) -> Path:
    """Call ``write(tmp)`` on a temporary name beside ``path``, flush it to disk and
    rename it to ``path``; on any exception (Ctrl-C included) the temporary is removed and
    ``path`` is untouched."""
    path = Path(path)
    tmp = temporary_name(path)
    try:
        write(tmp)
        with open(tmp, "rb") as f:
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return path


def atomic_write_text(path: Path, text: str) -> Path:
    """Write ``text`` to ``path`` atomically (see :func:`atomic_write`)."""
    return atomic_write(path, lambda tmp: tmp.write_text(text))


def atomic_write_json(path: Path, doc) -> Path:
    """Write ``doc`` as indented JSON to ``path`` atomically."""
    return atomic_write_text(path, json.dumps(_jsonable(doc), indent=2) + "\n")


def atomic_save_npz(path: Path, arrays: dict[str, np.ndarray]) -> Path:
    """``np.savez_compressed`` to ``path`` atomically (through a file object, so numpy
    does not append a second ``.npz``)."""
    def write(tmp: Path) -> None:
        with open(tmp, "wb") as f:
            np.savez_compressed(f, **arrays)

    return atomic_write(path, write)


# -- output folders ---------------------------------------------------------------


def _holds(folder: Path, names: Iterable[str]) -> list[str]:
    return [n for n in names if (folder / n).exists()]


def check_out_dir(path: Path, overwrite: bool = False, option: str = "--out",
                  holds: Iterable[str] = RECORD_FILES + BATCH_FILES) -> Path:
    """Check, before a run, that ``path`` can receive a record.

    Raises:
        RecordError: ``path`` is an existing file (or its parent is one), or a folder
            that already holds a record (any of ``holds``) and ``overwrite`` is False.
    """
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise RecordError(f"{option} {path} is an existing file; expected a folder for the record (a new or empty one)")
    for parent in path.parents:
        if parent.exists():
            if not parent.is_dir():
                raise RecordError(f"{option} {path}: {parent} is a file, not a folder")
            break
    if path.is_dir() and not overwrite:
        found = _holds(path, holds)
        if found:
            raise RecordError(f"{option} {path} already holds a record ({', '.join(found)}); choose another folder "
                              "or pass --overwrite to replace it")
    return path


def unique_default_dir(base: Path) -> Path:
    """``base``, or ``base-2``, ``base-3``... when a folder of that name exists (two
    runs started in the same second do not share a folder)."""
    if not base.exists():
        return base
    k = 2
    while base.with_name(f"{base.name}-{k}").exists():
        k += 1
    return base.with_name(f"{base.name}-{k}")


def clear_record(folder: Path) -> None:
    """Remove the files of an episode record (``episode.json`` first, so no record ever
    points at a removed trace) from ``folder``; other files are left alone."""
    for name in RECORD_FILES:
        (Path(folder) / name).unlink(missing_ok=True)


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


class OutDirLock:
    """A lock file in a record folder: a second run into the same folder is refused
    while the first runs. A lock left by a process that no longer runs (killed) on this
    host is taken over.

    Use as ``with OutDirLock(folder): ...``; the folder is created.
    """

    def __init__(self, folder: Path) -> None:
        self.folder = Path(folder)
        self.path = self.folder / LOCK_NAME
        self._held = False
        self._created = False

    def __enter__(self) -> "OutDirLock":
        self._created = not self.folder.exists()
        self.folder.mkdir(parents=True, exist_ok=True)
        me = f"{socket.gethostname()} {os.getpid()}"
        for _ in range(2):
            try:
                fd = os.open(self.path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
            except FileExistsError:
                if not self._stale():
                    owner = self.path.read_text(errors="replace").strip() if self.path.exists() else "?"
                    raise RecordError(f"another run (host and pid: {owner}) is writing to {self.folder}; "
                                      f"wait for it or choose another --out (remove {self.path} if that run is gone)") from None
                self.path.unlink(missing_ok=True)
                continue
            with os.fdopen(fd, "w") as f:
                f.write(me + "\n")
            self._held = True
            return self
        raise RecordError(f"could not take the lock {self.path}")

    def _stale(self) -> bool:
        try:
            host, pid = self.path.read_text().split()
            return host == socket.gethostname() and not _pid_alive(int(pid))
        except (OSError, ValueError):
            return False

    def __exit__(self, *exc) -> None:
        if self._held:
            self.path.unlink(missing_ok=True)
            self._held = False
            if self._created and not any(self.folder.iterdir()):
                self.folder.rmdir()  # a run that failed before writing anything leaves no empty folder


# -- episode records --------------------------------------------------------------


def record_dict(result: EpisodeResult, scenario_config: dict) -> dict:
    """The content of ``episode.json`` for ``result`` run with ``scenario_config``."""
    import mujoco

    return _jsonable({
        "record_version": RECORD_VERSION,
        "success": result.success,
        "failure": result.failure,
        "failure_detail": result.failure_detail,
        "metrics": result.metrics,
        "phases": result.phases,
        "events": result.events,
        "plans": result.plans,
        "config": {"scenario": scenario_config, "episode": result.config},
        "versions": {"robot_handover": __version__, "mujoco": mujoco.__version__, "numpy": np.__version__,
                     "python": sys.version.split()[0], "platform": platform.platform()},
        "written_at": datetime.now(timezone.utc).isoformat(timespec="seconds"),
    })


def _write_plots(trace: dict, result: EpisodeResult, out_dir: Path) -> list[str]:
    """Draw the plots in a scratch folder beside the record and rename each into place."""
    from robot_handover.eval.plots import plot_episode

    scratch = Path(tempfile.mkdtemp(prefix=".plots.tmp-", dir=out_dir))
    try:
        names = []
        for p in plot_episode(trace, result, scratch):
            os.replace(p, out_dir / p.name)
            names.append(p.name)
        return names
    finally:
        shutil.rmtree(scratch, ignore_errors=True)


def write_record(result: EpisodeResult, scenario_config: dict, out_dir: Path, plots: bool = True) -> dict:
    """Write ``trace.npz``, (when ``plots``) the PNG plots and last ``episode.json``, each
    atomically; returns the record. Interrupted, it leaves no ``episode.json`` and removes
    the files it had written."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    rec = record_dict(result, scenario_config)
    trace = {k: v for k, v in result.trace.items() if v.dtype != object}
    written: list[str] = []
    try:
        atomic_save_npz(out_dir / "trace.npz", trace)
        written.append("trace.npz")
        rec["plots"] = []
        if plots and trace:
            rec["plots"] = _write_plots(trace, result, out_dir)
            written += rec["plots"]
        atomic_write_json(out_dir / "episode.json", rec)
    except BaseException:
        for name in written:
            (out_dir / name).unlink(missing_ok=True)
        raise
    return rec


def _check_version(rec: dict, path: Path) -> int:
    version = rec.get("record_version", 0)
    if isinstance(version, bool) or not isinstance(version, int) or version not in READABLE_RECORD_VERSIONS:
        raise RecordError(f"{path}: record_version {version!r} is not one this code reads "
                          f"({', '.join(map(str, READABLE_RECORD_VERSIONS))}); written by a newer robot_handover?")
    return version


def _check_fields(rec: dict, path: Path) -> None:
    if not isinstance(rec.get("success"), bool):
        raise RecordError(f"{path}: 'success' must be true or false, got {rec.get('success')!r}")
    if not isinstance(rec.get("metrics", {}), dict):
        raise RecordError(f"{path}: 'metrics' must be an object, got {type(rec.get('metrics')).__name__}")
    cfg = rec.get("config")
    if not isinstance(cfg, dict) or not isinstance(cfg.get("scenario"), dict):
        raise RecordError(f"{path}: the record has no scenario configuration (config.scenario)")
    seed = cfg["scenario"].get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise RecordError(f"{path}: config.scenario.seed must be a non-negative integer, got {seed!r}")


def load_record(path: Path) -> dict:
    """Read and check an ``episode.json`` (or the folder holding one).

    Raises:
        FileNotFoundError: no record there.
        RecordError: not JSON, not an object, an unknown ``record_version``, or a
            malformed ``success``, ``metrics`` or ``config.scenario`` (seed included).
    """
    path = Path(path)
    if path.is_dir():
        path = path / "episode.json"
    if not path.is_file():
        raise FileNotFoundError(f"no episode record at {path}")
    try:
        rec = json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise RecordError(f"{path} is not a valid episode record: {exc}") from exc
    if not isinstance(rec, dict):
        raise RecordError(f"{path} is not a valid episode record: expected a JSON object, got {type(rec).__name__}")
    _check_version(rec, path)
    _check_fields(rec, path)
    return rec


def unknown_keys(rec: dict) -> list[str]:
    """Top-level keys of ``rec`` this code does not know (sorted)."""
    return sorted(set(rec) - RECORD_KEYS)


def complete_record(folder: Path, scenario_config: dict | None = None) -> dict | None:
    """The record in ``folder`` when it is complete (``episode.json`` reads and checks,
    ``trace.npz`` reads in full) and, when ``scenario_config`` is given, was run with that
    configuration; else None."""
    folder = Path(folder)
    try:
        rec = load_record(folder)
    except (OSError, RecordError):
        return None
    try:
        with np.load(folder / "trace.npz", allow_pickle=False) as z:
            for k in z.files:
                z[k]  # reads (and CRC-checks) each array
    except Exception:  # noqa: BLE001 - numpy's reader of a damaged file raises zipfile, zlib, tokenize... errors
        return None
    if scenario_config is not None and not same_scenario(rec["config"]["scenario"], scenario_config):
        return None
    return rec


def same_scenario(recorded: dict, requested: dict) -> bool:
    """Whether a record's scenario configuration is the one ``requested``: equal, except
    that a record run with measured compute charges (``episode.compute_charges_s`` None
    asked, the measured durations written for replay) matches the request without them."""
    recorded = as_json_data(recorded)
    requested = as_json_data(requested)
    rec_ep, req_ep = recorded.get("episode"), requested.get("episode")
    if isinstance(rec_ep, dict) and isinstance(req_ep, dict) and req_ep.get("compute_charges_s") is None:
        recorded = {**recorded, "episode": {**rec_ep, "compute_charges_s": None}}
    return recorded == requested

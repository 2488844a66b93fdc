"""The episode record: ``episode.json``, ``trace.npz`` and plots in one folder.

``episode.json`` holds ``success``, ``failure`` (null or one reason of
:data:`robot_handover.episode.failures.FAILURES`), ``failure_detail``, ``metrics``
(units in the key names), ``phases`` (name, start, end, duration [s]),
``events``, ``plans``, the resolved ``config`` (enough to replay the episode
with ``handover replay episode.json``), and version information.
"""

from __future__ import annotations

import json
import platform
import sys
from datetime import datetime, timezone
from pathlib import Path

import numpy as np

from robot_handover import __version__
from robot_handover.episode.runner import EpisodeResult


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


def record_dict(result: EpisodeResult, scenario_config: dict) -> dict:
    """The content of ``episode.json`` for ``result`` run with ``scenario_config``."""
    import mujoco

    return _jsonable({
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


def write_record(result: EpisodeResult, scenario_config: dict, out_dir: Path, plots: bool = True) -> dict:
    """Write ``episode.json``, ``trace.npz`` and (when ``plots``) the PNG plots; returns the record."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    rec = record_dict(result, scenario_config)
    (out_dir / "episode.json").write_text(json.dumps(rec, indent=2))
    trace = {k: v for k, v in result.trace.items() if v.dtype != object}
    np.savez_compressed(out_dir / "trace.npz", **trace)
    if plots and trace:
        from robot_handover.eval.plots import plot_episode

        rec["plots"] = [str(p.name) for p in plot_episode(trace, result, out_dir)]
        (out_dir / "episode.json").write_text(json.dumps(rec, indent=2))
    return rec


def load_record(path: Path) -> dict:
    """Read an ``episode.json`` (or the folder holding one)."""
    path = Path(path)
    if path.is_dir():
        path = path / "episode.json"
    if not path.is_file():
        raise FileNotFoundError(f"no episode record at {path}")
    try:
        return json.loads(path.read_text())
    except json.JSONDecodeError as exc:
        raise ValueError(f"{path} is not a valid episode record: {exc}") from exc

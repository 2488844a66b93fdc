"""Skill files: save and load a :class:`TaskSkill` (layer 4).

Format (version :data:`SKILL_FORMAT_VERSION`): two files with the same stem.

* ``<stem>.json`` - everything small and human-readable::

      {"format": "robot_handover.skill", "version": 2, "task": "screw",
       "task_type": {"category": ..., "goal_frame": ..., evidence...},
       "source_tool": "screwdriver", "source_part_names": [...], "source_part_roles": [...],
       "contact_pose_class": {"T_goal_tool_start": 4x4, "axis_goal": [3], "point_goal": [3],
                              "kind": "discrete", "angles_rad": [...], "angle_range_rad": [lo, hi]},
       "trajectory": [{"S": [6], "theta": ..., "group": ..., "phase": ..., "duration_s": ...}, ...],
       "T_goal_tool_hover": 4x4, "goal_direction_world": [3], "n_demos": 20, "stats": {...},
       "arrays": "<stem>.npz"}

* ``<stem>.npz`` - the arrays: ``source_points_tool`` (N, 3) [m], ``source_part_index`` (N,),
  ``contact_indices`` (M,), and since version 2 ``functional_points_tool`` (F, 3) [m] (a dense
  sample of the source's functional part for the local alignment). Version 1 files (without
  it) still load; the substitution then uses the functional points of the whole-tool cloud.

Angles in radians, lengths in metres, transforms 4x4 row-major nested lists.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np

from robot_handover.errors import SkillFileError

from robot_handover.skills.types import (
    READABLE_SKILL_VERSIONS,
    SKILL_FORMAT_VERSION,
    ContactArea,
    ContactPoseClass,
    TaskSkill,
    TaskType,
    TrajectorySegment,
)

FORMAT_NAME = "robot_handover.skill"
_REQUIRED_ARRAYS = ("source_points_tool", "source_part_index", "contact_indices")


def _paths(path: str | Path) -> tuple[Path, Path]:
    p = Path(path)
    if p.suffix in (".json", ".npz"):
        p = p.with_suffix("")
    return p.with_suffix(".json"), p.with_suffix(".npz")


def save_skill(skill: TaskSkill, path: str | Path) -> Path:
    """Write ``skill`` to ``<path stem>.json`` + ``.npz``; returns the JSON path."""
    jp, npz = _paths(path)
    jp.parent.mkdir(parents=True, exist_ok=True)
    c = skill.contact_pose_class
    doc = {
        "format": FORMAT_NAME,
        "version": SKILL_FORMAT_VERSION,
        "task": skill.task,
        "task_type": {
            "category": skill.task_type.category,
            "goal_frame": skill.task_type.goal_frame,
            "pose_change_fraction": skill.task_type.pose_change_fraction,
            "frame_spread_world_rad": skill.task_type.frame_spread_world_rad,
            "frame_spread_manip_rad": skill.task_type.frame_spread_manip_rad,
        },
        "source_tool": skill.source_tool,
        "source_part_names": list(skill.source_part_names),
        "source_part_roles": list(skill.source_part_roles),
        "contact_pose_class": {
            "T_goal_tool_start": c.T_goal_tool_start.tolist(),
            "axis_goal": c.axis_goal.tolist(),
            "point_goal": c.point_goal.tolist(),
            "kind": c.kind,
            "angles_rad": list(c.angles_rad),
            "angle_range_rad": list(c.angle_range_rad),
        },
        "trajectory": [
            {"S": s.S.tolist(), "theta": s.theta, "group": s.group, "phase": s.phase, "duration_s": s.duration_s}
            for s in skill.trajectory
        ],
        "T_goal_tool_hover": skill.T_goal_tool_hover.tolist(),
        "goal_direction_world": skill.goal_direction_world.tolist(),
        "n_demos": skill.n_demos,
        "stats": skill.stats,
        "arrays": npz.name,
    }
    arrays = {
        "source_points_tool": skill.source_points_tool,
        "source_part_index": skill.source_part_index,
        "contact_indices": skill.contact_area.indices,
    }
    if skill.functional_points_tool is not None:
        arrays["functional_points_tool"] = skill.functional_points_tool
    # The arrays first, the JSON that names them last, each to a temporary name renamed
    # into place: an interrupted save never leaves a JSON pointing at a partial NPZ.
    _atomic(npz, lambda f: np.savez_compressed(f, **arrays))
    _atomic(jp, lambda f: f.write(json.dumps(doc, indent=1).encode()))
    return jp


def _atomic(path: Path, write) -> None:
    """``write(binary file)`` to a temporary name beside ``path``, then rename it."""
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    try:
        with open(tmp, "wb") as f:
            write(f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def _read_arrays(npz: Path, jp: Path) -> dict[str, np.ndarray]:
    """The arrays of a skill, each read in full (a truncated or corrupt file fails here)."""
    try:
        with np.load(npz, allow_pickle=False) as a:
            missing = [k for k in _REQUIRED_ARRAYS if k not in a.files]
            if missing:
                raise SkillFileError(f"skill arrays {npz} (named by {jp}) lack {', '.join(missing)}")
            return {k: np.asarray(a[k]) for k in a.files}
    except SkillFileError:
        raise
    except Exception as exc:  # noqa: BLE001 - numpy's reader of a damaged file raises zipfile, zlib, tokenize... errors
        raise SkillFileError(f"skill arrays {npz} (named by {jp}) cannot be read, truncated or corrupt? "
                             f"({type(exc).__name__}: {exc})") from exc


def _check_arrays(arr: dict[str, np.ndarray], n_parts: int, where: Path) -> tuple[np.ndarray, ...]:
    """The checked arrays: points (N, 3) finite, part indices (N,) in ``[0, n_parts)``,
    contact indices (M,) in ``[0, N)``, functional points (F, 3) or None."""
    pts = np.asarray(arr["source_points_tool"], dtype=float)
    if pts.ndim != 2 or pts.shape[1] != 3 or len(pts) == 0 or not np.all(np.isfinite(pts)):
        raise SkillFileError(f"{where}: source_points_tool must be finite (N, 3) with N >= 1, got shape {pts.shape}")
    pidx, cidx = arr["source_part_index"], arr["contact_indices"]
    for name, idx, hi in (("source_part_index", pidx, n_parts), ("contact_indices", cidx, len(pts))):
        if idx.ndim != 1 or not np.issubdtype(idx.dtype, np.integer) or (idx.size and (idx.min() < 0 or idx.max() >= hi)):
            raise SkillFileError(f"{where}: {name} must be integers in [0, {hi}), got dtype {idx.dtype}, shape {idx.shape}")
    if len(pidx) != len(pts):
        raise SkillFileError(f"{where}: source_part_index has {len(pidx)} entries for {len(pts)} points")
    fpts = arr.get("functional_points_tool")
    if fpts is not None:
        fpts = np.asarray(fpts, dtype=float)
        if fpts.ndim != 2 or fpts.shape[1] != 3 or not np.all(np.isfinite(fpts)):
            raise SkillFileError(f"{where}: functional_points_tool must be finite (F, 3), got shape {fpts.shape}")
    return pts, pidx.astype(np.int64), cidx.astype(np.int64), fpts


def _read_doc(jp: Path) -> dict:
    """The JSON half, checked for format, version and a known task."""
    from robot_handover.skills.tasks import known_tasks

    try:
        doc = json.loads(jp.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise SkillFileError(f"skill file {jp} is not valid JSON: {exc}") from exc
    if not isinstance(doc, dict) or doc.get("format") != FORMAT_NAME:
        raise SkillFileError(f"{jp} is not a robot_handover skill file (format field "
                             f"{doc.get('format') if isinstance(doc, dict) else None!r})")
    version = doc.get("version")
    if isinstance(version, bool) or version not in READABLE_SKILL_VERSIONS:
        raise SkillFileError(f"{jp}: skill format version {version!r}, this code reads {READABLE_SKILL_VERSIONS}")
    if doc.get("task") not in known_tasks():
        raise SkillFileError(f"{jp}: task {doc.get('task')!r} is not a known task ({', '.join(known_tasks())})")
    arrays = doc.get("arrays")
    if not isinstance(arrays, str) or not arrays.endswith(".npz") or Path(arrays).name != arrays:
        raise SkillFileError(f"{jp}: 'arrays' must name the .npz file beside it, got {arrays!r}")
    return doc


def load_skill(path: str | Path) -> TaskSkill:
    """Read a skill written by :func:`save_skill`.

    Raises:
        FileNotFoundError: the JSON or its NPZ is missing (named).
        SkillFileError (a ValueError): not a skill file, a version this code does not
            read, an unknown task, a truncated or corrupt NPZ, a missing or malformed field.
    """
    jp, _ = _paths(path)
    if not jp.is_file():
        raise FileNotFoundError(f"skill file not found: {jp}")
    doc = _read_doc(jp)
    npz = jp.with_name(doc["arrays"])
    if not npz.is_file():
        raise FileNotFoundError(f"skill arrays not found: {npz} (named by {jp})")
    arr = _read_arrays(npz, jp)
    try:
        return _skill_from(doc, arr, jp)
    except SkillFileError:
        raise
    except (KeyError, TypeError, ValueError, IndexError, AttributeError) as exc:
        raise SkillFileError(f"{jp}: malformed skill field ({type(exc).__name__}: {exc})") from exc


def _skill_from(doc: dict, arr: dict[str, np.ndarray], jp: Path) -> TaskSkill:
    names, roles = tuple(doc["source_part_names"]), tuple(doc["source_part_roles"])
    if len(names) != len(roles) or not names:
        raise SkillFileError(f"{jp}: {len(names)} part names for {len(roles)} part roles")
    pts, pidx, cidx, fpts = _check_arrays(arr, len(names), jp)
    c = doc["contact_pose_class"]
    return TaskSkill(
        task=doc["task"],
        task_type=TaskType(**doc["task_type"]),
        source_tool=doc["source_tool"],
        source_points_tool=pts,
        source_part_index=pidx,
        source_part_names=names,
        source_part_roles=roles,
        contact_area=ContactArea(indices=cidx, points_tool=pts[cidx]),
        contact_pose_class=ContactPoseClass(
            T_goal_tool_start=np.asarray(c["T_goal_tool_start"], dtype=float),
            axis_goal=np.asarray(c["axis_goal"], dtype=float),
            point_goal=np.asarray(c["point_goal"], dtype=float),
            kind=c["kind"],
            angles_rad=tuple(float(x) for x in c["angles_rad"]),
            angle_range_rad=(float(c["angle_range_rad"][0]), float(c["angle_range_rad"][1])),
        ),
        trajectory=tuple(
            TrajectorySegment(
                S=np.asarray(s["S"], dtype=float), theta=float(s["theta"]), group=int(s["group"]),
                phase=s["phase"], duration_s=float(s["duration_s"]),
            )
            for s in doc["trajectory"]
        ),
        T_goal_tool_hover=np.asarray(doc["T_goal_tool_hover"], dtype=float),
        goal_direction_world=np.asarray(doc["goal_direction_world"], dtype=float),
        n_demos=int(doc["n_demos"]),
        stats={k: float(v) for k, v in doc["stats"].items()},
        functional_points_tool=fpts,
    )

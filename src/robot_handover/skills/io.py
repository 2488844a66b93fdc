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
from pathlib import Path

import numpy as np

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
    np.savez_compressed(npz, **arrays)
    jp.write_text(json.dumps(doc, indent=1))
    return jp


def load_skill(path: str | Path) -> TaskSkill:
    """Read a skill written by :func:`save_skill`.

    Raises:
        FileNotFoundError: the JSON or its NPZ is missing (named).
        ValueError: not a skill file, or a version this code does not read.
    """
    jp, _ = _paths(path)
    if not jp.exists():
        raise FileNotFoundError(f"skill file not found: {jp}")
    try:
        doc = json.loads(jp.read_text())
    except json.JSONDecodeError as exc:
        raise ValueError(f"skill file {jp} is not valid JSON: {exc}") from exc
    if not isinstance(doc, dict) or doc.get("format") != FORMAT_NAME:
        raise ValueError(f"{jp} is not a robot_handover skill file (format field {doc.get('format') if isinstance(doc, dict) else None!r})")
    if doc.get("version") not in READABLE_SKILL_VERSIONS:
        raise ValueError(f"{jp}: skill format version {doc.get('version')!r}, this code reads {READABLE_SKILL_VERSIONS}")
    npz = jp.with_name(doc["arrays"])
    if not npz.exists():
        raise FileNotFoundError(f"skill arrays not found: {npz} (named by {jp})")
    with np.load(npz) as a:
        pts = np.asarray(a["source_points_tool"], dtype=float)
        pidx = np.asarray(a["source_part_index"], dtype=np.int64)
        cidx = np.asarray(a["contact_indices"], dtype=np.int64)
        fpts = np.asarray(a["functional_points_tool"], dtype=float) if "functional_points_tool" in a.files else None
    c = doc["contact_pose_class"]
    return TaskSkill(
        task=doc["task"],
        task_type=TaskType(**doc["task_type"]),
        source_tool=doc["source_tool"],
        source_points_tool=pts,
        source_part_index=pidx,
        source_part_names=tuple(doc["source_part_names"]),
        source_part_roles=tuple(doc["source_part_roles"]),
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

"""Perception study: pose of known tools, gates, timings and handle keypoints over random scenes.

For every tool, ``scenes_per_tool`` scenes: the tool in a random stable pose, yaw
and position on the table, a random directional light, and the depth sensor model
(:mod:`robot_handover.sim.depth_model`) with a new seed. Per scene the frame is
perceived with :func:`~robot_handover.perception.registration.perceive_tool`
against a background frame of the empty table, and the object's affordance
keypoints are detected from its cluster alone.

Reported per tool: pose error (translation [mm], rotation [deg] *modulo the
tool's shape symmetry*, see :mod:`robot_handover.perception.symmetry`) as median
and 95th percentile over every registered scene and over the accepted ones; the
acceptance rate; the gate false-accept rate (accepted poses with an error above the
95th-percentile bounds, 15 mm or 10°, over accepted poses); per-stage latency
medians; and the handle-keypoint hit rate (the predicted handle keypoint lies
within ``handle_tolerance_m`` of the tool's surface and its nearest part is a
handle part).
"""

from __future__ import annotations

import os
import time
from dataclasses import asdict, dataclass, field, fields, is_dataclass
from pathlib import Path
from typing import Any, Callable

import numpy as np
import open3d as o3d

from robot_handover.errors import ConfigError
from robot_handover.eval import study as scaffold
from robot_handover.eval.config_io import config_to_dict
from robot_handover.geometry.transforms import T_inv, transform_points
from robot_handover.perception.keypoints import GeometricKeypointDetector, KeypointConfig
from robot_handover.perception.registration import PerceptionConfig, perceive_tool
from robot_handover.perception.segmentation import prepare_background, segment_objects
from robot_handover.perception.symmetry import describe_symmetries, pose_error, tool_symmetries
from robot_handover.refusal import Refusal, RefusalCode
from robot_handover.sim.depth_model import DepthNoiseConfig
from robot_handover.sim.perception_scenes import PerceptionScene, PerceptionSceneConfig, scene_perception_config
from robot_handover.tools.model import ToolModel
from robot_handover.tools.registry import get_tool, list_tools

#: Targets of the issue (pose of a known tool from one 640 x 480 frame).
TARGET_MEDIAN_MM, TARGET_MEDIAN_DEG = 5.0, 3.0
TARGET_P95_MM, TARGET_P95_DEG = 15.0, 10.0
TARGET_TOTAL_MS = 50.0
TARGET_HANDLE_HIT = 0.90


@dataclass(frozen=True)
class PerceptionStudyConfig:
    """What the study runs.

    Attributes:
        tools: tool names for :func:`~robot_handover.tools.registry.get_tool`; empty = every
            procedural tool and, when the data set is present, every Workshop Tools mesh.
        scenes_per_tool: random scenes per tool (the issue asks for ≥ 50).
        seed: master seed (scene poses, lighting, depth noise).
        perception: cloud / segmentation / registration parameters (default: the defaults with
            the workspace box on the scene's table top,
            :func:`~robot_handover.sim.perception_scenes.scene_perception_config`).
        keypoints: the geometric keypoint detector's parameters.
        depth_noise: the depth sensor model.
        use_background: subtract a background frame of the empty table (000 §II-B).
        handle_tolerance_m: a handle keypoint farther than this from the tool surface is a miss.
    """

    tools: tuple[str, ...] = ()
    scenes_per_tool: int = 50
    seed: int = 0
    perception: PerceptionConfig = field(default_factory=scene_perception_config)
    keypoints: KeypointConfig = field(default_factory=KeypointConfig)
    depth_noise: DepthNoiseConfig = field(default_factory=DepthNoiseConfig)
    use_background: bool = True
    handle_tolerance_m: float = 0.02

    def __post_init__(self) -> None:
        if self.scenes_per_tool < 1:
            raise ConfigError(f"scenes_per_tool must be >= 1, got {self.scenes_per_tool}")

    def resolved_tools(self) -> tuple[str, ...]:
        """The tool names actually run."""
        return tuple(self.tools) if self.tools else tuple(list_tools(include_workshop=True))


@dataclass(frozen=True)
class SceneRecord:
    """One scene's outcome (errors NaN where the stage produced nothing).

    ``reason`` is the perception result's reason text, ``refusal`` its typed refusal (None
    when accepted); the summary counts by ``refusal.code``. ``refusal`` is not written to
    results.json (the reason says it there).
    """

    tool: str
    scene: int
    ok: bool
    reason: str
    trans_err_mm: float
    rot_err_deg: float
    fitness: float
    rmse_mm: float
    free_space_violation: float
    t_cloud_ms: float
    t_segmentation_ms: float
    t_registration_ms: float
    t_total_ms: float
    keypoints_ok: bool
    handle_hit: bool
    handle_kp_err_mm: float
    t_keypoints_ms: float
    flip_margin: float = float("nan")
    refusal: Refusal | None = field(default=None, metadata={"recorded": False})


class _PartDistance:
    """Distance of tool-frame points to each part (Open3D raycasting scenes)."""

    def __init__(self, tool: ToolModel) -> None:
        self.roles = [p.role for p in tool.parts]
        self.scenes = []
        for p in tool.parts:
            s = o3d.t.geometry.RaycastingScene()
            s.add_triangles(
                o3d.core.Tensor(np.asarray(p.mesh.vertices, np.float32)), o3d.core.Tensor(np.asarray(p.mesh.faces, np.uint32))
            )
            self.scenes.append(s)

    def __call__(self, points_tool: np.ndarray) -> np.ndarray:
        """(N, n_parts) distances [m]."""
        q = o3d.core.Tensor(np.asarray(points_tool, np.float32).reshape(-1, 3))
        return np.stack([s.compute_distance(q).numpy() for s in self.scenes], axis=1).astype(float)


def _nan_stat(x: list[float], q: float) -> float:
    a = np.asarray([v for v in x if np.isfinite(v)], float)
    return float(np.percentile(a, q)) if a.size else float("nan")


def symmetry_label(syms: tuple[np.ndarray, ...]) -> str:
    """A short description of a tool's shape symmetry."""
    return describe_symmetries(syms)


@dataclass(frozen=True)
class _KeypointOutcome:
    """The keypoint check of one scene: detected, handle hit, error of the handle keypoint
    [mm] (NaN when unknown) and the time the segmentation and the detection took [s]."""

    ok: bool
    hit: bool
    err_mm: float
    t_s: float


def _pose_error(res, T_true: np.ndarray, syms: tuple[np.ndarray, ...]) -> tuple[float, float]:
    """Translation [m] and rotation [rad] error of the located pose modulo the symmetries (NaN
    without a pose)."""
    if np.all(np.isfinite(res.T_world_tool)):
        return pose_error(res.T_world_tool, T_true, syms)
    return float("nan"), float("nan")


def _keypoint_outcome(frame, background, T_true: np.ndarray, detector: GeometricKeypointDetector,
                      parts: _PartDistance, config: PerceptionStudyConfig) -> _KeypointOutcome:
    """Keypoints of the object from its cluster alone (no model), checked against the tool at
    its true pose ``T_true`` (4, 4)."""
    pc = config.perception
    t0 = time.perf_counter()
    seg = segment_objects(frame, background, pc.cloud, pc.segmentation)
    kp_ok, hit, kp_err = False, False, float("nan")
    if not seg.ok:
        return _KeypointOutcome(kp_ok, hit, kp_err, time.perf_counter() - t0)
    aff = detector.detect(seg.candidates[0], seg.plane_world, frame)
    t_kp = time.perf_counter() - t0
    if aff.ok:
        kp_ok = True
        p_tool = transform_points(T_inv(T_true), aff.handle_world)
        d = parts(p_tool[None])[0]
        j = int(np.argmin(d))
        hit = parts.roles[j] == "handle" and d[j] <= config.handle_tolerance_m
        # True handle keypoint: mean of the cluster's points nearest a handle part.
        cl = transform_points(T_inv(T_true), seg.candidates[0].cloud.points_world)
        lab = np.argmin(parts(cl), axis=1)
        hmask = np.array([parts.roles[k] == "handle" for k in lab])
        if hmask.any():
            true_kp = seg.candidates[0].cloud.points_world[hmask].mean(axis=0)
            kp_err = float(np.linalg.norm(true_kp - aff.handle_world) * 1e3)
    return _KeypointOutcome(kp_ok, hit, kp_err, t_kp)


def _scene_record(name: str, i: int, res, dt: float, dr: float, kp: _KeypointOutcome) -> SceneRecord:
    """The record of scene ``i``: the perception result, its pose error (``dt`` [m], ``dr``
    [rad]) and the keypoint check."""
    tm = res.timings_s
    return SceneRecord(
        tool=name, scene=i, ok=res.ok, reason=res.reason, trans_err_mm=dt * 1e3, rot_err_deg=float(np.rad2deg(dr)),
        fitness=res.fitness, rmse_mm=res.rmse_m * 1e3, free_space_violation=res.free_space_violation,
        t_cloud_ms=tm.get("cloud", np.nan) * 1e3, t_segmentation_ms=tm.get("segmentation", np.nan) * 1e3,
        t_registration_ms=tm.get("registration", np.nan) * 1e3, t_total_ms=tm.get("total", np.nan) * 1e3,
        keypoints_ok=kp.ok, handle_hit=bool(kp.hit), handle_kp_err_mm=kp.err_mm, t_keypoints_ms=kp.t_s * 1e3,
        flip_margin=res.flip_margin, refusal=res.refusal,
    )


def run_tool(
    name: str, config: PerceptionStudyConfig, seed: int, progress: Callable[[str], None] | None = None
) -> tuple[list[SceneRecord], str]:
    """All scenes of one tool; returns the records and the tool's symmetry label."""
    tool = get_tool(name)
    syms = tool_symmetries(tool)
    parts = _PartDistance(tool)
    detector = GeometricKeypointDetector(config.keypoints)
    rng = np.random.default_rng(seed)
    scene = PerceptionScene(tool, PerceptionSceneConfig(depth_noise=config.depth_noise))
    records = []
    try:
        scene.set_tool_pose(None)
        bg_frame = scene.render(noise_seed=int(rng.integers(2**31)))
        pc = config.perception
        background = prepare_background(bg_frame, pc.cloud, pc.segmentation) if config.use_background else None
        for i in range(config.scenes_per_tool):
            T_true = scene.sample_tool_pose(rng)
            scene.set_tool_pose(T_true)
            scene.set_lighting(rng)
            frame = scene.render(t=float(i), noise_seed=int(rng.integers(2**31)))
            res = perceive_tool(frame, tool, background, pc)
            dt, dr = _pose_error(res, T_true, syms)
            kp = _keypoint_outcome(frame, background, T_true, detector, parts, config)
            records.append(_scene_record(name, i, res, dt, dr, kp))
            if progress is not None:
                progress(f"{name} scene {i + 1}/{config.scenes_per_tool}")
    finally:
        scene.close()
    return records, symmetry_label(syms)


def summarise(records: list[SceneRecord], symmetry: str) -> dict[str, Any]:
    """Per-tool summary row (see the module docstring)."""
    reg = [r for r in records if np.isfinite(r.trans_err_mm)]
    acc = [r for r in reg if r.ok]
    bad_acc = [r for r in acc if r.trans_err_mm > TARGET_P95_MM or r.rot_err_deg > TARGET_P95_DEG]
    bad_all = [r for r in reg if r.trans_err_mm > TARGET_P95_MM or r.rot_err_deg > TARGET_P95_DEG]
    return {
        "tool": records[0].tool if records else "",
        "symmetry": symmetry,
        "scenes": len(records),
        "registered": len(reg),
        "accepted": len(acc),
        "trans_med_mm": _nan_stat([r.trans_err_mm for r in reg], 50),
        "trans_p95_mm": _nan_stat([r.trans_err_mm for r in reg], 95),
        "rot_med_deg": _nan_stat([r.rot_err_deg for r in reg], 50),
        "rot_p95_deg": _nan_stat([r.rot_err_deg for r in reg], 95),
        "acc_trans_med_mm": _nan_stat([r.trans_err_mm for r in acc], 50),
        "acc_trans_p95_mm": _nan_stat([r.trans_err_mm for r in acc], 95),
        "acc_rot_med_deg": _nan_stat([r.rot_err_deg for r in acc], 50),
        "acc_rot_p95_deg": _nan_stat([r.rot_err_deg for r in acc], 95),
        "bad_poses": len(bad_all),
        "false_accept_rate": len(bad_acc) / len(acc) if acc else float("nan"),
        "bad_rejected": len(bad_all) - len(bad_acc),
        "ambiguous": sum(_code(r) is RefusalCode.POSE_AMBIGUOUS for r in records),
        "t_cloud_ms": _nan_stat([r.t_cloud_ms for r in records], 50),
        "t_segmentation_ms": _nan_stat([r.t_segmentation_ms for r in records], 50),
        "t_registration_ms": _nan_stat([r.t_registration_ms for r in records], 50),
        "t_total_ms": _nan_stat([r.t_total_ms for r in records], 50),
        "t_keypoints_ms": _nan_stat([r.t_keypoints_ms for r in records], 50),
        "handle_hit_rate": float(np.mean([r.handle_hit for r in records])) if records else float("nan"),
        "handle_kp_err_med_mm": _nan_stat([r.handle_kp_err_mm for r in records], 50),
        "reasons": sorted({str(_code(r)) for r in records if r.refusal is not None}),
    }


def _code(r: SceneRecord) -> RefusalCode | None:
    """The record's refusal code, or None when the pose was accepted."""
    return r.refusal.code if r.refusal is not None else None


def format_table(rows: list[dict[str, Any]]) -> str:
    """A Markdown table of the summary rows, with the targets in the header."""
    head = (
        "| tool | symmetry | n | accepted | t med / p95 [mm] | r med / p95 [deg] | accepted: t med / p95, r med / p95 "
        "| bad poses (rejected) | false-accept | cloud / seg / reg / total [ms] | handle hit | handle kp err [mm] "
        "| rejected as ambiguous |\n"
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|\n"
    )
    lines = []
    for r in rows:
        lines.append(
            f"| {r['tool']} | {r['symmetry']} | {r['scenes']} | {r['accepted']} | {r['trans_med_mm']:.1f} / {r['trans_p95_mm']:.1f} "
            f"| {r['rot_med_deg']:.2f} / {r['rot_p95_deg']:.1f} | {r['acc_trans_med_mm']:.1f} / {r['acc_trans_p95_mm']:.1f}, "
            f"{r['acc_rot_med_deg']:.2f} / {r['acc_rot_p95_deg']:.1f} | {r['bad_poses']} ({r['bad_rejected']}) "
            f"| {100 * r['false_accept_rate']:.1f} % | {r['t_cloud_ms']:.1f} / {r['t_segmentation_ms']:.1f} / "
            f"{r['t_registration_ms']:.1f} / {r['t_total_ms']:.1f} | {100 * r['handle_hit_rate']:.0f} % | {r['handle_kp_err_med_mm']:.1f} | {r['ambiguous']} |"
        )
    foot = (
        f"\nTargets: median ≤ {TARGET_MEDIAN_MM:.0f} mm and ≤ {TARGET_MEDIAN_DEG:.0f}°, p95 ≤ {TARGET_P95_MM:.0f} mm and "
        f"≤ {TARGET_P95_DEG:.0f}°; total ≤ {TARGET_TOTAL_MS:.0f} ms median; handle hit ≥ {100 * TARGET_HANDLE_HIT:.0f} %. "
        "Rotation errors are modulo the tool's shape symmetry. A bad pose is one above the p95 bounds; "
        "false-accept = accepted bad poses / accepted poses. Rejected as ambiguous: a near-symmetric "
        "pose (flipped over, turned end for end) cost almost as little as the chosen one.\n"
    )
    return head + "\n".join(lines) + "\n" + foot


def _jsonable(x: Any) -> Any:
    if is_dataclass(x):
        hidden = {f.name for f in fields(x) if not f.metadata.get("recorded", True)}
        return {k: _jsonable(v) for k, v in asdict(x).items() if k not in hidden}
    if isinstance(x, dict):
        return {k: _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, (np.floating, np.integer, np.bool_)):
        return x.item()
    if isinstance(x, float) and not np.isfinite(x):
        return None
    return x


def plot_study(records: list[SceneRecord], rows: list[dict[str, Any]], path: Path) -> Path:
    """Per-tool pose-error distributions, stage latencies and handle hit rates (PNG)."""
    os.environ.setdefault("MPLBACKEND", "Agg")
    import matplotlib.pyplot as plt

    tools = [r["tool"] for r in rows]
    fig, ax = plt.subplots(1, 4, figsize=(20, max(4, 0.35 * len(tools) + 2)))
    for k, (key, lim, label) in enumerate(
        (("trans_err_mm", TARGET_P95_MM, "translation error [mm]"), ("rot_err_deg", TARGET_P95_DEG, "rotation error mod symmetry [deg]"))
    ):
        data = [[getattr(r, key) for r in records if r.tool == t and np.isfinite(getattr(r, key))] or [np.nan] for t in tools]
        ax[k].boxplot(data, orientation="horizontal", tick_labels=tools, showfliers=True)
        ax[k].axvline(lim, color="r", ls="--", lw=1, label="p95 target")
        ax[k].set_xscale("log")
        ax[k].set_xlabel(label)
        ax[k].legend(loc="lower right")
    y = np.arange(len(tools))
    left = np.zeros(len(tools))
    for key, lab in (("t_cloud_ms", "cloud"), ("t_segmentation_ms", "segmentation"), ("t_registration_ms", "registration")):
        v = np.nan_to_num([r[key] for r in rows])
        ax[2].barh(y, v, left=left, label=lab)
        left += v
    ax[2].axvline(TARGET_TOTAL_MS, color="r", ls="--", lw=1)
    ax[2].set_yticks(y, tools)
    ax[2].set_xlabel("median latency [ms]")
    ax[2].legend()
    ax[3].barh(y, [100 * r["handle_hit_rate"] for r in rows])
    ax[3].axvline(100 * TARGET_HANDLE_HIT, color="r", ls="--", lw=1)
    ax[3].set_yticks(y, tools)
    ax[3].set_xlabel("handle keypoint on the handle [%]")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


class PerceptionStudy(scaffold.Study):
    """The perception study on the study scaffold: one trial per tool (its scenes share
    one random stream and one background frame). A row is the tool's summary
    (:func:`summarise`) and its scenes' records under ``scene_records``."""

    name = "perception"
    config_type = PerceptionStudyConfig

    def trials(self, config: PerceptionStudyConfig) -> list[dict]:
        return [{"tool": name} for name in config.resolved_tools()]

    def run_trial(self, config: PerceptionStudyConfig, trial: dict) -> dict:
        k = list(config.resolved_tools()).index(trial["tool"])
        records, sym = run_tool(trial["tool"], config, seed=config.seed * 1000 + k)
        return {**summarise(records, sym), "scene_records": [asdict(r) for r in records]}

    def summarise(self, config: PerceptionStudyConfig, rows: list[dict]) -> dict:
        ran = [r for r in rows if "status" not in r]
        return _jsonable({"summary": [{k: v for k, v in r.items() if k != "scene_records"} for r in ran],
                          "scenes": [d for r in ran for d in r["scene_records"]],
                          "not_run": [{"tool": r["tool"], "reason": r["reason"]} for r in rows if "status" in r]})

    def table(self, summary: dict) -> str:
        rows = [{k: (np.nan if v is None else v) for k, v in r.items()} for r in summary["summary"]]
        not_run = "".join(f"\nNot run: {i['tool']}: {i['reason']}" for i in summary["not_run"])
        return format_table(rows) + (not_run + "\n" if not_run else "")

    def plots(self, rows: list[dict], summary: dict, out_dir: Path, *, config=None) -> list[Path]:
        ran = [r for r in rows if "status" not in r]
        if not ran:
            return []
        records = [SceneRecord(**d) for r in ran for d in r["scene_records"]]
        return [plot_study(records, [{k: v for k, v in r.items() if k != "scene_records"} for r in ran],
                           out_dir / "perception.png")]

    def config_document(self, config: PerceptionStudyConfig) -> dict:
        return {**config_to_dict(config), "tools": list(config.resolved_tools())}

    def label(self, trial: dict, row: dict) -> str:
        if "status" in row:
            return f"{trial['tool']}: NOT RUN"
        return f"{trial['tool']}: {row['accepted']}/{row['scenes']} accepted"


#: The perception study (``handover study perception``).
STUDY = PerceptionStudy()


def run_study(
    config: PerceptionStudyConfig, out_dir: Path | None = None,
    progress: scaffold.Progress | None = None,
) -> tuple[list[dict[str, Any]], list[SceneRecord]]:
    """Run every tool; when ``out_dir`` is given through the scaffold's runner
    (:func:`robot_handover.eval.study.run_study`: rows.jsonl, resume, table.md,
    results.json, config.json, perception.png). Returns the per-tool summary rows and
    the scenes' records."""
    if out_dir is None:
        trials = STUDY.trials(config)
        rows = []
        for n, trial in enumerate(trials, 1):
            rows.append(scaffold.trial_row(STUDY, config, trial))
            if progress is not None:
                progress(n, len(trials), STUDY.label(trial, rows[-1]))
    else:
        scaffold.run_study(STUDY, config, out_dir, progress)
        rows = scaffold.read_rows(Path(out_dir) / scaffold.ROWS_FILE)
        keys = {scaffold.trial_key(["tool"], t) for t in STUDY.trials(config)}
        rows = [r for r in rows if scaffold.trial_key(["tool"], r) in keys]
    ran = [r for r in rows if "status" not in r]
    return ([{k: v for k, v in r.items() if k != "scene_records"} for r in ran],
            [SceneRecord(**d) for r in ran for d in r["scene_records"]])

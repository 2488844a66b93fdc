"""Scenarios: a registry of named handover set-ups, each with a ``default_config()``,
and the function that runs one in the simulated cell and writes its record.

A scenario's configuration is one frozen dataclass (:class:`ScenarioConfig`); it
is saved resolved in every record and can be rebuilt from it
(:func:`config_from_dict`), so ``handover replay`` re-runs an episode exactly.
"""

from __future__ import annotations

import dataclasses
import time
import typing
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Callable

import numpy as np

from robot_handover.episode.runner import Episode, EpisodeConfig, EpisodeResult
from robot_handover.eval import parts_registry as parts
from robot_handover.sim.cell import CellConfig, SimCell, make_cell
from robot_handover.sim.truth import SimMonitor


@dataclass(frozen=True)
class ScenarioConfig:
    """Everything that defines one episode.

    Attributes:
        name: scenario name in the registry.
        tool: a library tool name, a Workshop Tools folder or a mesh file.
        seed: varies the tool's pose on the table and the receiver (see CellConfig ranges).
        transport / release / receiver / perception / planner: names in :mod:`parts_registry`.
        cell: the cell and its randomisation ranges. episode: timing and geometry.
        hand: the receiver's hand, "proxy" or "physical" (``sim.cell.HANDS``); with
            "physical", ``receiver`` names the person's profile (``sim.person.population``).
    """

    name: str = "demo"
    tool: str = "screwdriver"
    seed: int = 0
    transport: str = "minjerk"
    release: str = "threshold"
    receiver: str = "reach-grasp-pull"
    perception: str = "truth"
    planner: str = "handle-first"
    cell: CellConfig = CellConfig()
    episode: EpisodeConfig = EpisodeConfig()
    options: dict = field(default_factory=dict)
    hand: str = "proxy"


SCENARIOS: dict[str, Callable[[], ScenarioConfig]] = {}


def scenario(name: str):
    """Register ``default_config`` under ``name``."""

    def deco(fn: Callable[[], ScenarioConfig]):
        SCENARIOS[name] = fn
        return fn

    return deco


@scenario("demo")
def _demo() -> ScenarioConfig:
    """The default handover: a screwdriver, handle first, released when the receiver lifts."""
    return ScenarioConfig(name="demo")


@scenario("out-of-reach")
def _out_of_reach() -> ScenarioConfig:
    """The receiver stands out of the robot's reach: the episode must end ``unreachable``."""
    cell = CellConfig(hand_rest_m=(0.6, 1.45, 0.95), hand_rest_range_m=(0.0, 0.0, 0.0))
    return ScenarioConfig(name="out-of-reach", cell=cell, episode=EpisodeConfig(transfer_timeout_s=2.0))


def default_config(name: str) -> ScenarioConfig:
    """The default configuration of scenario ``name``; the error lists the known ones."""
    if name not in SCENARIOS:
        raise KeyError(f"unknown scenario {name!r}; known scenarios: {sorted(SCENARIOS)}")
    return SCENARIOS[name]()


def config_to_dict(cfg) -> dict:
    """A (nested) dataclass as plain JSON-able data."""
    def conv(v):
        if dataclasses.is_dataclass(v):
            return {f.name: conv(getattr(v, f.name)) for f in dataclasses.fields(v)}
        if isinstance(v, (tuple, list)):
            return [conv(x) for x in v]
        if isinstance(v, dict):
            return {k: conv(x) for k, x in v.items()}
        if isinstance(v, (np.floating, np.integer)):
            return v.item()
        return v
    return conv(cfg)


def config_from_dict(cls, data: dict):
    """Rebuild a (nested) frozen dataclass of type ``cls`` from :func:`config_to_dict` output."""
    hints = typing.get_type_hints(cls)
    kwargs = {}
    for f in dataclasses.fields(cls):
        if f.name not in data:
            continue
        v, tp = data[f.name], hints[f.name]
        if dataclasses.is_dataclass(tp) and isinstance(v, dict):
            v = config_from_dict(tp, v)
        elif isinstance(v, list):
            v = tuple(tuple(x) if isinstance(x, list) else x for x in v)
        kwargs[f.name] = v
    return cls(**kwargs)


def with_seed(cfg: ScenarioConfig, seed: int) -> ScenarioConfig:
    return replace(cfg, seed=int(seed))


@dataclass
class RunOutput:
    """An episode's result, its record (the JSON content) and the folder it was written to."""

    result: EpisodeResult
    record: dict
    out_dir: Path | None


class _VideoWriter:
    """Renders the overview camera at ``fps`` into an MP4 through imageio-ffmpeg."""

    def __init__(self, path: Path, cell: SimCell, fps: int = 30, size: tuple[int, int] = (640, 480)) -> None:
        import imageio.v2 as imageio

        self.cell, self.size, self.period = cell, size, 1.0 / fps
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        self.writer = imageio.get_writer(str(path), fps=fps, codec="libx264", quality=7, macro_block_size=8)
        self.next_t = 0.0

    def __call__(self, episode: Episode) -> None:
        if self.cell.time() + 1e-9 >= self.next_t:
            self.writer.append_data(self.cell.render(size=self.size))
            self.next_t += self.period

    def close(self) -> None:
        self.writer.close()


def run_scenario(cfg: ScenarioConfig, out_dir: Path | None = None, video: Path | None = None, viewer: bool = False,
                 plots: bool = True, monitor_factory: Callable[[SimCell], SimMonitor] = SimMonitor,
                 frame_hook: Callable | None = None) -> RunOutput:
    """Build the cell for ``cfg``, run one episode, write the record to ``out_dir`` (if given).

    ``monitor_factory`` builds the ground-truth monitor from the cell (a study may log more);
    ``frame_hook(episode)`` is called every control tick.
    """
    from robot_handover.tools.registry import get_tool

    t0 = time.perf_counter()
    tool = get_tool(cfg.tool)
    if cfg.hand == "physical":
        cell = make_cell(tool, replace(cfg.cell, hand="physical"), cfg.receiver, seed=cfg.seed)
    else:
        behaviour = parts.make_receiver(cfg.receiver, cfg)
        cell = make_cell(tool, replace(cfg.cell, hand=cfg.hand), behaviour, seed=cfg.seed)
    build_s = time.perf_counter() - t0
    hooks = []
    writer = None
    if video is not None:
        writer = _VideoWriter(Path(video), cell)
        hooks.append(writer)
    if frame_hook is not None:
        hooks.append(frame_hook)
    view = None
    if viewer:
        view = _open_viewer(cell)
        hooks.append(lambda ep: view.sync() if cell.tick % 8 == 0 else None)

    def hook(ep):
        for h in hooks:
            h(ep)

    locator = parts.make_locator(cfg.perception, cfg)
    episode = Episode(cell, tool, locator, parts.make_transport(cfg.transport, cfg), parts.make_release(cfg.release, cfg),
                      monitor_factory(cell), cfg.episode, cfg.cell.scene.table_height_m, hook if hooks else None,
                      planner=parts.make_planner(cfg.planner, cfg))
    try:
        result = episode.run()
    finally:
        if writer is not None:
            writer.close()
        if view is not None:
            view.close()
        cell.close()
    result.metrics["cell_build_wall_time_s"] = build_s
    result.metrics.update(_transfer_metrics(result, tool.mass_kg * 9.81))
    result.metrics.update(_perception_metrics(result, tool))
    result.metrics.update(_in_hand_metrics(result, tool, cfg))
    scen = config_to_dict(cfg)
    if out_dir is not None:
        from robot_handover.eval.record import write_record

        rec = write_record(result, scen, Path(out_dir), plots=plots)
    else:
        from robot_handover.eval.record import record_dict

        rec = record_dict(result, scen)
    if video is not None:
        rec["video"] = str(video)
    return RunOutput(result, rec, Path(out_dir) if out_dir is not None else None)


def _transfer_metrics(result: EpisodeResult, weight_n: float) -> dict:
    """Paper 003's transfer metrics from the trace (the receiver's load is measured on the
    simulated grasp constraint, as the paper measured it with a sensor in the object)."""
    from robot_handover.eval.transfer_metrics import episode_transfer_metrics

    tr = result.trace
    if "truth_receiver_load_z_n" not in tr or "tool_pos" not in tr or len(tr["t"]) < 2:
        return {}
    release_t = result.metrics.get("release_time_s")
    # An instrumented object's load cell has a limited bandwidth (the 003 set-up sampled at
    # 100 Hz); a 2nd-order 30 Hz low-pass keeps single-tick contact impulses of the opening
    # fingers from counting as receiver load.
    from scipy.signal import butter, sosfilt

    dt = float(np.median(np.diff(tr["t"])))
    sos = butter(2, 30.0, fs=1.0 / dt, output="sos")
    load = tr["truth_receiver_load_z_n"]
    load_f = sosfilt(sos, load - load[0]) + load[0]
    out = episode_transfer_metrics(tr["t"], load_f, tr["tool_pos"][:, 2], release_t,
                                   np.zeros(len(tr["t"]), bool), weight_n)
    if release_t is None:
        out["merl_percent"] = None
    # In the cell the receiver carries the tool away (and down to its resting hand), so a
    # fall is judged by the simulator instead of by height alone: after the release,
    # nobody holds the tool.
    if release_t is not None and "truth_receiver_holds" in tr:
        out["dropped"] = bool(tr["truth_receiver_holds"][-1] < 0.5)
    return out


def _in_hand_metrics(result: EpisodeResult, tool, cfg: ScenarioConfig) -> dict:
    """000's in-hand adjustment in the cell: the rotation [deg] the receiver needs to turn
    the tool, as its hand took it (the first tick it holds the tool), to the nearest
    start-of-use orientation of the task's contact-pose class; empty when the episode has
    no task or the receiver never held the tool."""
    task = cfg.episode.task
    tr = result.trace
    held = np.asarray(tr.get("truth_receiver_holds", []))
    if not task or "tool_quat" not in tr or not held.size or not np.any(held > 0.5):
        return {}
    from robot_handover.geometry import quat_to_R
    from robot_handover.planning.in_hand import usage_adjustment_deg
    from robot_handover.skills.usage import skill_for

    Tm = None if cfg.episode.T_world_manipulandum is None else np.asarray(cfg.episode.T_world_manipulandum, float)
    try:
        u = skill_for(task, tool, Tm)
    except (KeyError, ValueError, FileNotFoundError):
        return {}
    i = int(np.argmax(held > 0.5))
    return {"in_hand_adjustment_deg": usage_adjustment_deg(u, quat_to_R(tr["tool_quat"][i])),
            "in_hand_measured_at_s": float(tr["t"][i])}


def _perception_metrics(result: EpisodeResult, tool) -> dict:
    """The located pose's error against the truth, the rotation modulo the tool's shape
    symmetry (a round handle's roll is not an error) [m, deg]."""
    ev = next((e for e in result.events if e.get("event") == "tool_located"), None)
    if ev is None or "T_world_tool_est" not in ev or "T_world_tool_true" not in ev or ev.get("source") == "ground_truth":
        return {}
    from robot_handover.perception.symmetry import pose_error, tool_symmetries

    dt, dr = pose_error(np.asarray(ev["T_world_tool_est"]), np.asarray(ev["T_world_tool_true"]), tool_symmetries(tool))
    return {"tool_pose_error_m": dt, "tool_pose_error_deg": float(np.degrees(dr)),
            "perception_wall_time_s": ev.get("total_s")}


def _open_viewer(cell: SimCell):
    import os

    if not os.environ.get("DISPLAY") and not os.environ.get("WAYLAND_DISPLAY"):
        raise ValueError("--viewer needs a display (DISPLAY is not set); use --video PATH.mp4 to render offscreen")
    import mujoco.viewer

    return mujoco.viewer.launch_passive(cell.model, cell.data)

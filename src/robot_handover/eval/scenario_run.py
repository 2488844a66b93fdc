"""Running a scenario: build the simulated cell for a :class:`ScenarioConfig`, run one
episode (with a video, a viewer or a caller's hook on every tick), add the cell's metrics
and write the record (:func:`run_scenario`); and what depends on the tool resolved
(:func:`resolve`)."""

from __future__ import annotations

import time
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Callable

from robot_handover.episode.runner import Episode, EpisodeResult
from robot_handover.errors import ConfigError
from robot_handover.eval import parts_registry as parts
from robot_handover.eval.config_io import config_to_dict
from robot_handover.eval.scenario_config import ScenarioConfig
from robot_handover.eval.scenario_metrics import add_cell_metrics
from robot_handover.sim.cell import SimCell, make_cell
from robot_handover.sim.truth import SimMonitor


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


class _FrameHooks:
    """What runs on every control tick besides the episode, in this order: the video
    writer (``video``), the caller's ``frame_hook(episode)``, the passive viewer's sync
    (``viewer``, every 8th tick)."""

    def __init__(self, cell: SimCell, video: Path | None, viewer: bool, frame_hook: Callable | None) -> None:
        self.hooks: list[Callable] = []
        self.writer = None
        if video is not None:
            self.writer = _VideoWriter(Path(video), cell)
            self.hooks.append(self.writer)
        if frame_hook is not None:
            self.hooks.append(frame_hook)
        self.view = None
        if viewer:
            view = self.view = _open_viewer(cell)
            self.hooks.append(lambda ep: view.sync() if cell.tick % 8 == 0 else None)

    def __call__(self, ep: Episode) -> None:
        for h in self.hooks:
            h(ep)

    def hook(self) -> Callable | None:
        """The episode's ``frame_hook``: these hooks, or None without any."""
        return self if self.hooks else None

    def close(self) -> None:
        if self.writer is not None:
            self.writer.close()
        if self.view is not None:
            self.view.close()


def run_scenario(cfg: ScenarioConfig, out_dir: Path | None = None, video: Path | None = None, viewer: bool = False,
                 plots: bool = True, monitor_factory: Callable[[SimCell], SimMonitor] = SimMonitor,
                 frame_hook: Callable | None = None) -> RunOutput:
    """Build the cell for ``cfg``, run one episode, write the record to ``out_dir`` (if given).

    ``monitor_factory`` builds the ground-truth monitor from the cell (a study may log more);
    ``frame_hook(episode)`` is called every control tick.
    """
    from robot_handover.planning.tool_prep import TOOL_OPTIONS, prepare_tool

    from robot_handover.sim.faults import FaultyCell, parse_faults

    faults = parse_faults(cfg.faults)  # a bad spec is refused before anything is built
    t0 = time.perf_counter()
    tool = prepare_tool(cfg.tool, **{k: cfg.options[k] for k in TOOL_OPTIONS if k in cfg.options})
    cfg = resolve(cfg, tool)
    cell = _build_cell(cfg, tool)
    build_s = time.perf_counter() - t0
    hooks = _FrameHooks(cell, video, viewer, frame_hook)
    locator = parts.make_locator(cfg.perception, cfg)
    prepare = getattr(locator, "prepare", None)
    tool_prep_s = prepare(tool) if prepare is not None else 0.0
    robot_cell = FaultyCell(cell, faults, cfg.seed) if faults else cell  # the monitor keeps the real cell
    episode = Episode(robot_cell, tool, locator, parts.make_transport(cfg.transport, cfg), parts.make_release(cfg.release, cfg),
                      monitor_factory(cell), cfg.episode, cfg.cell.scene.table_height_m, hooks.hook(),
                      planner=parts.make_planner(cfg.planner, cfg),
                      hand_tracker=parts.make_hand_tracker(cfg.hand_tracker, cfg))
    try:
        result = episode.run()
    finally:
        hooks.close()
        cell.close()
    result.metrics["cell_build_wall_time_s"] = build_s
    result.metrics["tool_preparation_wall_time_s"] = tool_prep_s
    add_cell_metrics(result, cell, tool, cfg)
    rec = _record(result, cfg, out_dir, plots)
    if video is not None:
        rec["video"] = str(video)
    return RunOutput(result, rec, Path(out_dir) if out_dir is not None else None)


def _build_cell(cfg: ScenarioConfig, tool) -> SimCell:
    """The cell for the resolved ``cfg``: the physical person by its profile's name, or the
    proxy hand with the receiver behaviour ``cfg.receiver`` names."""
    if cfg.hand == "physical":
        return make_cell(tool, replace(cfg.cell, hand="physical"), cfg.receiver, seed=cfg.seed)
    behaviour = parts.make_receiver(cfg.receiver, cfg)
    return make_cell(tool, replace(cfg.cell, hand=cfg.hand), behaviour, seed=cfg.seed)


def _record(result: EpisodeResult, cfg: ScenarioConfig, out_dir: Path | None, plots: bool) -> dict:
    """The episode's record with the resolved configuration, written to ``out_dir`` when
    given (with plots if ``plots``)."""
    scen = config_to_dict(cfg)
    if cfg.episode.compute_charges_s is None and cfg.episode.charge_compute_time:
        # The measured compute charges go into the record's configuration, so that a
        # replay charges the same durations and repeats the episode exactly.
        scen["episode"]["compute_charges_s"] = list(result.config.get("compute_charges_s", []))
    if out_dir is not None:
        from robot_handover.eval.record import write_record

        return write_record(result, scen, Path(out_dir), plots=plots)
    from robot_handover.eval.record import record_dict

    return record_dict(result, scen)


def resolve(cfg: ScenarioConfig, tool) -> ScenarioConfig:
    """``cfg`` with what depends on the tool resolved, as the record keeps it: the task
    "designated" becomes the tool's designated task (000 level I), a task-oriented
    planner without any task falls back to 001's ``safe`` strategy (which needs none), and
    the physical person asks for the tool with the open palm when the robot waits for it."""
    from robot_handover.planning.strategies import designated_task

    ep = cfg.episode
    if ep.task == "designated":
        ep = replace(ep, task=designated_task(tool))
        cfg = replace(cfg, episode=ep)
    if ep.task is None and cfg.planner in parts.TASK_REQUIRED_PLANNERS:
        cfg = replace(cfg, planner="safe")
    if cfg.hand == "physical":
        # The person by its profile (the proxy's behaviour names mean a plain take), asking
        # with 001's open palm when the robot waits for it.
        receiver = "typical" if cfg.receiver in parts.PLAIN_TAKE_RECEIVERS else cfg.receiver
        cfg = replace(cfg, receiver=receiver, cell=replace(cfg.cell, person_asks=bool(cfg.episode.gesture_start)))
    return cfg


def _open_viewer(cell: SimCell):
    import os

    if not os.environ.get("DISPLAY") and not os.environ.get("WAYLAND_DISPLAY"):
        raise ConfigError("--viewer needs a display (DISPLAY is not set); use --video PATH.mp4 to render offscreen")
    import mujoco.viewer

    return mujoco.viewer.launch_passive(cell.model, cell.data)

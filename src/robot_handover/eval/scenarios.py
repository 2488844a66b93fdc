"""Scenarios: a registry of named handover set-ups, each with a ``default_config()``,
and the function that runs one in the simulated cell and writes its record.

A scenario's configuration is one frozen dataclass (:class:`ScenarioConfig`); it
is saved resolved in every record and can be rebuilt from it
(:func:`config_from_dict`), so ``handover replay`` re-runs an episode exactly.
"""

from __future__ import annotations

import dataclasses
import operator
import time
import typing
import types
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Callable

import numpy as np

from robot_handover.control.speed_separation import SpeedSeparationConfig
from robot_handover.episode.runner import Episode, EpisodeConfig, EpisodeResult
from robot_handover.errors import ConfigError, UnknownNameError
from robot_handover.eval import parts_registry as parts
from robot_handover.eval.grasp_prediction import grasp_prediction_metrics
from robot_handover.sim.cell import CellConfig, SimCell, make_cell
from robot_handover.sim.knock import KnockConfig
from robot_handover.sim.truth import SimMonitor


@dataclass(frozen=True)
class ScenarioConfig:
    """Everything that defines one episode.

    Attributes:
        name: scenario name in the registry.
        tool: a library tool name, a Workshop Tools folder or a mesh file.
        seed: varies the tool's pose on the table and the receiver (see CellConfig ranges).
        transport / release / receiver / perception / planner / hand_tracker: names in
            :mod:`parts_registry`.
        preset: the preset the parts came from ("full" or "baseline", see :data:`PRESETS`);
            a part set by name afterwards overrides it.
        cell: the cell and its randomisation ranges. episode: timing and geometry;
            ``episode.task`` "designated" means the tool's designated task (000 level I).
        hand: the receiver's hand, "proxy" or "physical" (``sim.cell.HANDS``); with
            "physical", ``receiver`` names the person's profile (``sim.person.population``).
        faults: faults injected between the cell and the robot (``sim.faults``: spec strings
            such as "ft-bias-drift" or "hand-lost@lift+0.8:0.8"); empty: none.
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
    hand_tracker: str = "truth"
    preset: str = "baseline"
    faults: tuple[str, ...] = ()


#: The episode pace of the full system: fast away from the person (joint moves on S-curves
#: at 2.4 rad/s peak, the turn into the delivery orientation and the move home after the
#: retreat at 3.0 rad/s, all below the UR5e's pi rad/s; the lift at 0.3 m/s), ISO/TS
#: 15066's speed-and-separation rule toward the hand (its power-and-force limit for the hand,
#: 0.68 m/s relative, at contact range), the retreat from the hand at 0.4 m/s; the turn
#: starts during the lift, once the tool clears the table.
FULL_PACE = dict(approach_speed_rad_s=2.4, joint_profile="s-curve", cartesian_speed_m_s=0.2, lift_speed_m_s=0.3,
                 retract_speed_m_s=0.4, turn_speed_rad_s=3.0, turn_while_lifting=True, hand_goal_max_move_m=0.2,
                 home_speed_rad_s=3.0, speed_separation=SpeedSeparationConfig())


def full_system(cfg: ScenarioConfig) -> ScenarioConfig:
    """The whole chain (the default): the RGB-D tool pipeline (re-observing a refused pose),
    the simulated hand tracker, the start on the receiver's open palm (001), the ``auto``
    strategy for the tool's designated task (000/001), the reactive DMP R2 transport (002)
    coupled to the tracked hand, and the load-following release on the cell's gripper (003).
    Where no task-oriented presentation can be reached, the plan falls back to ``safe``, then
    handle first (``auto-fallback``; the record names the strategy that planned)."""
    ep = replace(cfg.episode, task="designated", gesture_start=True, release_tare="carry",
                 **FULL_PACE)
    return replace(cfg, preset="full", perception="rgbd", hand_tracker="sim", receiver="gesture", planner="auto-fallback",
                   transport="dmp-r2", release="grip-force-compliant", episode=ep)


def baseline(cfg: ScenarioConfig) -> ScenarioConfig:
    """What the default ran before the full system: ground-truth tool pose and hand, the
    plain receiver (reaches once the tool is offered), handle first, minimum-jerk carry,
    the load-threshold release, the slower pace, no gesture."""
    pace = {k: getattr(EpisodeConfig(), k) for k in FULL_PACE}  # the full pace's settings back at their defaults
    ep = replace(cfg.episode, **pace)
    ep = replace(ep, task=None, gesture_start=False,
                 approach_speed_rad_s=1.4, cartesian_speed_m_s=0.15, lift_speed_m_s=None, retract_speed_m_s=None,
                 turn_speed_rad_s=1.0,
                 home_speed_rad_s=None, speed_separation=None)
    return replace(cfg, preset="baseline", perception="truth", hand_tracker="truth", receiver="reach-grasp-pull",
                   planner="handle-first", transport="minjerk", release="threshold", episode=ep)


#: Named presets: each maps a configuration to one with that preset's parts and pace.
PRESETS: dict[str, Callable[[ScenarioConfig], ScenarioConfig]] = {"full": full_system, "baseline": baseline}


def apply_preset(cfg: ScenarioConfig, name: str) -> ScenarioConfig:
    """``cfg`` with preset ``name``'s parts; the error lists the known presets."""
    if name not in PRESETS:
        raise UnknownNameError(f"unknown preset {name!r}; known presets: {sorted(PRESETS)}")
    return PRESETS[name](cfg)


SCENARIOS: dict[str, Callable[[], ScenarioConfig]] = {}


def scenario(name: str):
    """Register ``default_config`` under ``name``."""

    def deco(fn: Callable[[], ScenarioConfig]):
        SCENARIOS[name] = fn
        return fn

    return deco


@scenario("demo")
def _demo() -> ScenarioConfig:
    """The default handover: a screwdriver, the whole chain (:func:`full_system`)."""
    return full_system(ScenarioConfig(name="demo"))


@scenario("out-of-reach")
def _out_of_reach() -> ScenarioConfig:
    """The receiver stands out of the robot's reach: the episode must end ``unreachable``."""
    cell = CellConfig(hand_rest_m=(0.6, 1.45, 0.95), hand_rest_range_m=(0.0, 0.0, 0.0))
    return full_system(ScenarioConfig(name="out-of-reach", cell=cell, episode=EpisodeConfig(transfer_timeout_s=2.0)))


#: The ``bump`` scenario's knock on the tool [N] (half-sine, 50 ms, within 30 deg of up).
BUMP_KNOCK_N = 20.0


@scenario("bump")
def _bump() -> ScenarioConfig:
    """The whole chain with an injected bump: the receiver rests its open hand on the handle
    for 1-1.5 s before it closes (``gesture-hesitates``), and 0.25-0.45 s after the robot
    first holds the tool presented and at rest, a knock of :data:`BUMP_KNOCK_N` hits the tool
    (``CellConfig.knock``; delay and direction drawn per seed). The release is armed then
    (the hand at the handle, the arm still) and must not let go on the knock:
    ``metrics.released_on_bump`` says whether it did."""
    cell = CellConfig(knock=KnockConfig(peak_force_n=BUMP_KNOCK_N))
    return replace(full_system(ScenarioConfig(name="bump", cell=cell)), receiver="gesture-hesitates")


def default_config(name: str) -> ScenarioConfig:
    """The default configuration of scenario ``name``; the error lists the known ones."""
    if name not in SCENARIOS:
        raise UnknownNameError(f"unknown scenario {name!r}; known scenarios: {sorted(SCENARIOS)}")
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
        if typing.get_origin(tp) in (typing.Union, types.UnionType):  # ``X | None``: the dataclass X
            tp = next((a for a in typing.get_args(tp) if dataclasses.is_dataclass(a)), tp)
        if dataclasses.is_dataclass(tp) and isinstance(v, dict):
            v = config_from_dict(tp, v)
        elif isinstance(v, list):
            v = tuple(tuple(x) if isinstance(x, list) else x for x in v)
        kwargs[f.name] = v
    return cls(**kwargs)


def with_seed(cfg: ScenarioConfig, seed: int) -> ScenarioConfig:
    """``cfg`` with ``seed``, which draws the tool's pose on the table and the receiver
    (``CellConfig``'s ranges).

    Raises:
        ConfigError: a seed that is not a non-negative integer (a float, a string, a bool).
    """
    if isinstance(seed, bool):
        raise ConfigError(f"seed must be a non-negative integer, got {seed!r}")
    try:
        value = operator.index(seed)
    except TypeError:
        raise ConfigError(f"seed must be a non-negative integer, got {seed!r}") from None
    if value < 0:
        raise ConfigError(f"seed must be a non-negative integer, got {seed!r}")
    return replace(cfg, seed=value)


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
    from robot_handover.planning.tool_prep import TOOL_OPTIONS, prepare_tool

    from robot_handover.sim.faults import FaultyCell, parse_faults

    faults = parse_faults(cfg.faults)  # a bad spec is refused before anything is built
    t0 = time.perf_counter()
    tool = prepare_tool(cfg.tool, **{k: cfg.options[k] for k in TOOL_OPTIONS if k in cfg.options})
    cfg = resolve(cfg, tool)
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
    prepare = getattr(locator, "prepare", None)
    tool_prep_s = prepare(tool) if prepare is not None else 0.0
    robot_cell = FaultyCell(cell, faults, cfg.seed) if faults else cell  # the monitor keeps the real cell
    episode = Episode(robot_cell, tool, locator, parts.make_transport(cfg.transport, cfg), parts.make_release(cfg.release, cfg),
                      monitor_factory(cell), cfg.episode, cfg.cell.scene.table_height_m, hook if hooks else None,
                      planner=parts.make_planner(cfg.planner, cfg),
                      hand_tracker=parts.make_hand_tracker(cfg.hand_tracker, cfg))
    try:
        result = episode.run()
    finally:
        if writer is not None:
            writer.close()
        if view is not None:
            view.close()
        cell.close()
    result.metrics["cell_build_wall_time_s"] = build_s
    result.metrics["tool_preparation_wall_time_s"] = tool_prep_s
    result.metrics.update(_transfer_metrics(result, tool.mass_kg * 9.81))
    result.metrics.update(_perception_metrics(result, tool))
    result.metrics.update(_in_hand_metrics(result, tool, cfg))
    result.metrics.update(_cycle_metrics(result, cell, tool))
    result.metrics.update(_knock_metrics(cell, result))
    result.metrics.update(grasp_prediction_metrics(cell, tool))
    scen = config_to_dict(cfg)
    if cfg.episode.compute_charges_s is None and cfg.episode.charge_compute_time:
        # The measured compute charges go into the record's configuration, so that a
        # replay charges the same durations and repeats the episode exactly.
        scen["episode"]["compute_charges_s"] = list(result.config.get("compute_charges_s", []))
    if out_dir is not None:
        from robot_handover.eval.record import write_record

        rec = write_record(result, scen, Path(out_dir), plots=plots)
    else:
        from robot_handover.eval.record import record_dict

        rec = record_dict(result, scen)
    if video is not None:
        rec["video"] = str(video)
    return RunOutput(result, rec, Path(out_dir) if out_dir is not None else None)


def resolve(cfg: ScenarioConfig, tool) -> ScenarioConfig:
    """``cfg`` with what depends on the tool resolved, as the record keeps it: the task
    "designated" becomes the tool's designated task (000 level I), a task-oriented
    planner without any task falls back to 001's ``safe`` strategy (which needs none), and
    the physical person asks for the tool with the open palm when the robot waits for it."""
    from robot_handover.planning.strategies import designated_tasks

    ep = cfg.episode
    if ep.task == "designated":
        tasks = designated_tasks(tool)
        ep = replace(ep, task=tasks[0] if tasks else None)
        cfg = replace(cfg, episode=ep)
    if ep.task is None and cfg.planner in ("task", "auto", "auto-fallback"):
        cfg = replace(cfg, planner="safe")
    if cfg.hand == "physical":
        # The person by its profile (the proxy's behaviour names mean a plain take), asking
        # with 001's open palm when the robot waits for it.
        receiver = "typical" if cfg.receiver in ("gesture", "reach-grasp-pull") else cfg.receiver
        cfg = replace(cfg, receiver=receiver, cell=replace(cfg.cell, person_asks=bool(cfg.episode.gesture_start)))
    return cfg


def _cycle_metrics(result: EpisodeResult, cell: SimCell, tool) -> dict:
    """The handover cycle as the person lives it [s]: from the receiver's open palm (the
    cell's truth, not the robot's detection) to the receiver holding the tool (carrying its
    whole weight, or holding it alone), and the detection delay of the gesture."""
    tr = result.trace
    out: dict = {}
    t_gesture = next((t for t, e in cell.events if e.startswith("receiver_gesture")), None)
    if t_gesture is not None:
        out["gesture_time_s"] = float(t_gesture)
        if "gesture_detected_s" in result.metrics:
            out["gesture_detection_delay_s"] = float(result.metrics["gesture_detected_s"] - t_gesture)
    if "truth_receiver_load_z_n" not in tr or not len(tr["t"]):
        return out
    W = tool.mass_kg * 9.81
    holds = (np.asarray(tr["truth_receiver_load_z_n"]) >= 0.95 * W) | (np.asarray(tr["truth_receiver_holds"]) > 0.5)
    t = np.asarray(tr["t"])
    if np.any(holds):
        t_hold = float(t[np.argmax(holds)])
        out["receiver_holds_time_s"] = t_hold
        start = t_gesture if t_gesture is not None else next(
            (p["start_s"] for p in result.phases if p["name"] == "transport"), None)
        if start is not None:
            out["cycle_time_s"] = t_hold - float(start)
    return out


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
    from robot_handover.eval.transfer_metrics import TransferMetricsConfig

    config = TransferMetricsConfig.for_weight(weight_n)
    out = episode_transfer_metrics(tr["t"], load_f, tr["tool_pos"][:, 2], release_t, _bump_flags(tr), weight_n, config)
    if release_t is not None:
        out["tool_accel_peak_before_release_m_s2"] = _accel_peak_before(tr["t"], tr["tool_pos"], release_t,
                                                                         config.bump_window_s)
    if release_t is None:
        out["merl_percent"] = None
    # In the cell the receiver carries the tool away (and down to its resting hand), so a
    # fall is judged by the simulator instead of by height alone: after the release,
    # nobody holds the tool.
    if release_t is not None and "truth_receiver_holds" in tr:
        robot_holds = tr["truth_robot_holds"][-1] > 0.5 if "truth_robot_holds" in tr else False
        out["dropped"] = bool(tr["truth_receiver_holds"][-1] < 0.5 and not robot_holds)
    return out


def _bump_flags(tr: dict) -> np.ndarray:
    """(N,) bool: the held tool bumps - it or its gripper touches an obstacle, or an injected
    knock acts on it (the trace's ``truth_tool_bump``, ``sim.truth.SimMonitor``). A trace
    without the channel (a monitor that does not record it) has no bump."""
    b = tr.get("truth_tool_bump")
    return np.zeros(len(tr["t"]), bool) if b is None else np.asarray(b, float) > 0.5


def tool_accel_m_s2(t, tool_pos) -> np.ndarray:
    """(N,) the tool's acceleration magnitude [m/s^2]: second differences of its true
    position (N, 3) [m] at the time stamps (N,) [s], low-passed at 25 Hz (zero phase)."""
    from scipy.signal import butter, sosfiltfilt

    t, p = np.asarray(t, float), np.asarray(tool_pos, float)
    if len(t) < 16:
        return np.zeros(len(t))
    dt = float(np.median(np.diff(t)))
    a = np.gradient(np.gradient(p, dt, axis=0), dt, axis=0)
    sos = butter(2, 25.0, fs=1.0 / dt, output="sos")
    return np.linalg.norm(sosfiltfilt(sos, a, axis=0), axis=1)


def _accel_peak_before(t, tool_pos, release_t: float, window_s: float) -> float:
    """A diagnostic, not a bump: the tool's peak acceleration [m/s^2] within ``window_s``
    [s] before the release (the receiver's take of a heavy tool reaches 3-4 m/s^2, 003's
    guard threshold, without anything hitting it)."""
    t = np.asarray(t, float)
    a = tool_accel_m_s2(t, tool_pos)
    w = (t >= release_t - window_s) & (t <= release_t)
    return float(np.max(a[w])) if np.any(w) else 0.0


def _knock_metrics(cell: SimCell, result: EpisodeResult) -> dict:
    """The injected knock (``CellConfig.knock``): what it did, and whether the receiver was
    already taking the tool when it came; empty without one."""
    k = getattr(cell, "knock", None)
    if k is None:
        return {}
    out = k.summary()
    tr = result.trace
    if k.t_start is not None and "truth_receiver_taking" in tr and len(tr["t"]):
        i = min(int(np.searchsorted(tr["t"], k.t_start)), len(tr["t"]) - 1)
        out["receiver_taking_at_knock"] = bool(tr["truth_receiver_taking"][i] > 0.5)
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
    from robot_handover.perception.symmetry import tool_symmetries

    i = int(np.argmax(held > 0.5))
    R_held = quat_to_R(tr["tool_quat"][i])
    # Modulo the tool's shape symmetry, as the located pose's error: a hammer held half a
    # turn about its axis (its two faces swapped) is the same tool in the receiver's hand.
    adj = min(usage_adjustment_deg(u, R_held @ np.asarray(S, float)[:3, :3]) for S in tool_symmetries(tool))
    return {"in_hand_adjustment_deg": float(adj), "in_hand_measured_at_s": float(tr["t"][i])}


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
        raise ConfigError("--viewer needs a display (DISPLAY is not set); use --video PATH.mp4 to render offscreen")
    import mujoco.viewer

    return mujoco.viewer.launch_passive(cell.model, cell.data)

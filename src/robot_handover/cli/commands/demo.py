"""``handover demo``, ``handover batch`` and ``handover replay``."""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import signal
import sys
import textwrap
import time
from dataclasses import replace
from datetime import datetime
from pathlib import Path

from robot_handover.cli import interrupts
from robot_handover.cli.commands._inputs import seed_value
from robot_handover.errors import ConfigError, RecordError, UnknownNameError

DEMO_EPILOG = """examples:
  handover demo                                 the whole chain by default, record in runs/<timestamp>/
  handover demo --preset baseline               ground truth, handle first, min-jerk, threshold release
  handover demo --hand-tracker truth            the exact hand keypoints instead of the tracker
  handover demo --seed 7 --out runs/seed7       another tool pose and receiver position
  handover demo --tool hammer --video hammer.mp4
  handover demo --scenario out-of-reach         a receiver the robot cannot reach (ends 'unreachable')
  handover demo --json | jq .metrics            print the record
  handover demo --tool stubby_screwdriver --task screw --strategy task
                                                task-oriented (000): metrics.in_hand_adjustment_deg
  handover demo --task pull-back --seed 3       tool use (004): pull-back, push-forward, push-sideways, channel
  handover demo --tool scan.stl --units mm --mass 0.45
                                                a bare mesh: parts inferred from its shape (confidence checked)
  handover demo --hand physical --receiver hesitates   a receiver whose own hand holds by contact
  handover demo --faults gripper-stall          an injected fault: the arm stops with the tool gripped
"""

BATCH_EPILOG = """examples:
  handover batch --seeds 0-19                   20 seeds of the demo, a tally and a table
  handover batch --seeds 0-4 --tool knife --out runs/knife
  handover batch --seeds 0-4 --tool knife --out runs/knife --resume
                                                finish it after Ctrl-C (finished seeds are kept)
  handover batch --hand physical --receiver population --seeds 0-49   50 drawn receivers
"""

REPLAY_EPILOG = """examples:
  handover replay runs/demo/episode.json        re-run with the recorded configuration and compare
"""


class HelpFormatter(argparse.RawDescriptionHelpFormatter):
    """The examples kept as written, and a hyphenated part name (``grip-force-compliant``)
    never split across lines of an option's help."""

    def _split_lines(self, text: str, width: int) -> list[str]:
        return textwrap.wrap(" ".join(text.split()), width, break_on_hyphens=False)


#: The option of ``demo`` and ``batch`` that names a part of each kind in
#: :data:`robot_handover.eval.parts_registry.REGISTRIES`.
PART_OPTIONS: dict[str, str] = {"transport": "--transport", "release": "--release",
                                "receiver behaviour": "--receiver", "planner": "--planner",
                                "perception": "--perception", "hand tracker": "--hand-tracker"}


def _names(kind: str) -> str:
    """The registered names of a part ``kind``, sorted, as one comma-separated string."""
    from robot_handover.eval.parts_registry import REGISTRIES

    return ", ".join(sorted(REGISTRIES[kind]))


def _common(p: argparse.ArgumentParser) -> None:
    p.add_argument("--scenario", default="demo", help="scenario name (default: demo)")
    p.add_argument("--preset", default=None, choices=("full", "baseline"),
                   help="the parts at once: 'full' the whole chain (the default: rgbd, tracked hand, gesture start, "
                        "auto, dmp-r2, grip-force-compliant), 'baseline' what the default ran before (truth, "
                        "handle-first, minjerk, threshold); a part named below overrides the preset")
    p.add_argument("--hand-tracker", default=None, dest="hand_tracker", metavar="NAME",
                   help=f"where the robot's view of the receiver's hand comes from: {_names('hand tracker')} "
                        "(sim: a tracker with noise, latency and dropouts; truth: the exact keypoints) "
                        "(default: the preset's)")
    p.add_argument("--tool", default=None, help="library tool name, Workshop Tools folder or mesh file")
    p.add_argument("--transport", default=None, metavar="NAME",
                   help=f"transport controller: {_names('transport')} (default: the scenario's)")
    p.add_argument("--release", default=None, metavar="NAME",
                   help=f"release controller: {_names('release')} (default: the scenario's)")
    p.add_argument("--receiver", default=None, metavar="NAME",
                   help=f"receiver behaviour model: {_names('receiver behaviour')}; with --hand physical the "
                        "person's profile instead (default: the scenario's)")
    p.add_argument("--hand", choices=("proxy", "physical"), default=None, help="receiver hand: proxy (default) or physical "
                   "(holds by contact; --receiver then names its profile: typical, population, hesitates, ...)")
    p.add_argument("--perception", default=None, metavar="NAME",
                   help=f"where the tool's pose comes from: {_names('perception')} (truth: the simulator; "
                        "rgbd: the camera pipeline) (default: the scenario's)")
    p.add_argument("--planner", "--strategy", dest="planner", default=None, metavar="NAME",
                   help=f"handover strategy: {_names('planner')} (default: the scenario's)")
    p.add_argument("--manipulandum-pose", default=None, metavar='"x y z qw qx qy qz"',
                   help="pose of the task's manipulandum (level III), metres and a unit quaternion")
    p.add_argument("--task", default=None, help="the receiver's next task for task-oriented planners (e.g. screw); "
                                               "pull-back, push-forward, push-sideways or channel run a tool-use "
                                               "trial (paper 004) instead")
    p.add_argument("--units", default=None, choices=("mm", "cm", "m"),
                   help="a mesh file's length unit (default: metres, refused when the size is no hand tool's)")
    p.add_argument("--mass", type=float, default=None, metavar="KG", help="the tool's known mass [kg]")
    p.add_argument("--infer-parts", action="store_true",
                   help="infer handle and functional part from the shape, and accept a low-confidence inference")
    from robot_handover.sim.faults import FAULT_KINDS  # numpy only: the parser stays fast

    p.add_argument("--faults", default=None, metavar="SPEC[,SPEC]",
                   help="inject faults between the cell and the robot: 'kind[@trigger][+delay_s][:duration_s]', "
                        f"kinds: {', '.join(FAULT_KINDS)} (see 'handover study faults --help')")


def register(sub) -> None:
    p = sub.add_parser("demo", help="run one simulated handover and write its record",
                       description="Run one handover in the simulated cell: grasp the tool away from its handle, "
                                   "carry it handle-first to the receiver, release when the receiver holds the load, "
                                   "retract. Writes episode.json, trace.npz and plots.",
                       epilog=DEMO_EPILOG, formatter_class=HelpFormatter)
    _common(p)
    p.add_argument("--seed", type=seed_value, default=0, help="varies the tool pose and the receiver position (default 0)")
    p.add_argument("--out", type=Path, default=None, help="record folder (default runs/<timestamp>/)")
    p.add_argument("--json", action="store_true", help="print the record to standard output")
    p.add_argument("--video", type=Path, default=None, metavar="PATH.mp4", help="render the episode offscreen")
    p.add_argument("--viewer", action="store_true", help="open MuJoCo's interactive viewer (needs a display)")
    p.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
    p.add_argument("--overwrite", action="store_true", help="replace a record already in --out (and --video)")
    p.set_defaults(func=run_demo)

    b = sub.add_parser("batch", help="run many seeds and tally the outcomes",
                       description="Run the scenario over several seeds; writes one record folder per seed and "
                                   "summary.json / summary.md with the success tally and failure reasons.",
                       epilog=BATCH_EPILOG, formatter_class=HelpFormatter)
    _common(b)
    b.add_argument("--seeds", default="0-19", help="a range 'A-B' or a list 'A,B,C' (default 0-19)")
    b.add_argument("--out", type=Path, default=None, help="folder (default runs/batch-<timestamp>/)")
    b.add_argument("--resume", action="store_true", help="finish an interrupted batch in --out: keep the seeds whose "
                                                          "complete record matches the configuration, run the rest")
    b.add_argument("--overwrite", action="store_true", help="replace a batch already in --out")
    b.set_defaults(func=run_batch)

    r = sub.add_parser("replay", help="re-run an episode from its record and compare",
                       description="Rebuild the configuration stored in an episode record, run it again and "
                                   "compare success, failure and metrics.",
                       epilog=REPLAY_EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    r.add_argument("record", type=Path, help="episode.json or its folder")
    r.add_argument("--out", type=Path, default=None, help="where to write the new record (default: none)")
    r.add_argument("--overwrite", action="store_true", help="replace a record already in --out")
    r.set_defaults(func=run_replay)


def _config(args):
    from robot_handover.eval.scenarios import default_config

    cfg = default_config(args.scenario)
    if getattr(args, "preset", None) is not None:
        from robot_handover.eval.scenarios import apply_preset

        cfg = apply_preset(cfg, args.preset)
    changes = {k: getattr(args, k) for k in ("tool", "transport", "release", "receiver", "perception", "planner",
                                             "hand_tracker", "hand")
               if getattr(args, k, None) is not None}
    if getattr(args, "task", None) is not None:
        changes["episode"] = replace(cfg.episode, task=args.task)
    if getattr(args, "manipulandum_pose", None) is not None:
        from robot_handover.eval.plan_report import pose_from_text

        T_m = pose_from_text(args.manipulandum_pose, "--manipulandum-pose")
        changes["episode"] = replace(changes.get("episode", cfg.episode),
                                     T_world_manipulandum=tuple(tuple(float(v) for v in r) for r in T_m))
    if getattr(args, "seed", None) is not None:
        changes["seed"] = args.seed
    if getattr(args, "faults", None):
        from robot_handover.sim.faults import parse_faults

        parse_faults(args.faults)  # a bad spec: a clear error before the run
        changes["faults"] = tuple(s.strip() for s in args.faults.split(",") if s.strip())
    tool_opts = {k: v for k, v in (("units", getattr(args, "units", None)), ("mass_kg", getattr(args, "mass", None)),
                                   ("infer_parts", getattr(args, "infer_parts", False) or None)) if v is not None}
    if tool_opts:
        changes["options"] = {**cfg.options, **tool_opts}
    return replace(cfg, **changes)


def _num(m: dict, key: str, scale: float = 1.0, fmt: str = ".1f") -> str:
    v = m.get(key)
    return "n/a" if v is None else format(v * scale, fmt)


def _summary_line(rec: dict) -> str:
    m = rec["metrics"]
    status = "success" if rec["success"] else f"FAILED: {rec['failure']} ({rec['failure_detail']})"
    return (f"{status} | sim {_num(m, 'episode_sim_time_s')} s, wall {_num(m, 'episode_wall_time_s')} s "
            f"(real-time x{_num(m, 'real_time_factor', fmt='.2f')}) | peak wrist force {_num(m, 'peak_wrist_force_n')} N | "
            f"carry load {_num(m, 'carry_load_median_n', fmt='.2f')} N of {_num(m, 'tool_weight_n', fmt='.2f')} N | "
            f"min robot-receiver distance {_num(m, 'min_robot_receiver_distance_m', 100)} cm"
            + (f" | in-hand adjustment {_num(m, 'in_hand_adjustment_deg')} deg" if "in_hand_adjustment_deg" in m else ""))


#: ``--task`` values that are paper 004's tool-use tasks rather than a receiver's next task.
TOOL_USE_TASKS = ("pull-back", "push-forward", "push-sideways", "channel")


def __getattr__(name: str):
    """``TASK_PLANNERS``, importable from here as before it moved to the part registry
    (read lazily: the parser does not import the registry's modules)."""
    if name == "TASK_PLANNERS":
        from robot_handover.eval.parts_registry import TASK_PLANNERS

        return TASK_PLANNERS
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def _check_task(cfg, given: bool = True) -> None:
    """A task must be one the chosen planner can use: a known skill task and, when the
    user ``given`` it (``--task``, not a scenario or preset default), a planner that reads it.

    Raises:
        UnknownNameError: an unknown task (lists the known ones).
        ConfigError: a task given to a planner that ignores tasks.
    """
    from robot_handover.eval.parts_registry import TASK_PLANNERS
    from robot_handover.skills.tasks import known_tasks

    task = cfg.episode.task
    if task is None or task == "designated":  # the tool's designated task, resolved at the run
        return
    if task not in known_tasks():
        raise UnknownNameError(f"unknown --task {task!r}; known tasks: {', '.join(known_tasks())} (receiver's next "
                               f"task, with --strategy {'|'.join(TASK_PLANNERS)}) or {', '.join(TOOL_USE_TASKS)} "
                               "(a tool-use trial)")
    if given and cfg.planner not in TASK_PLANNERS:
        raise ConfigError(f"--task {task!r}: planner {cfg.planner!r} plans without a task; choose one that uses it "
                          f"(--strategy {'|'.join(TASK_PLANNERS)}) or drop --task")


def _default_out(prefix: str = "") -> Path:
    from robot_handover.eval.record import unique_default_dir

    return unique_default_dir(Path("runs") / f"{prefix}{datetime.now().strftime('%Y%m%d-%H%M%S')}")


def _run_with_video(cfg, out: Path, args):
    """``run_scenario`` with the video rendered to a temporary name beside ``--video`` and
    renamed when the episode ended (an interrupted run leaves no partial video)."""
    from robot_handover.eval.record import temporary_name
    from robot_handover.eval.scenarios import run_scenario

    tmp = temporary_name(args.video) if args.video is not None else None
    try:
        run = run_scenario(cfg, out, video=tmp, viewer=args.viewer, plots=not args.no_plots)
        if tmp is not None and tmp.exists():
            os.replace(tmp, args.video)
            run.record["video"] = str(args.video)
        elif tmp is not None:  # the writer got no frame (an episode that ended at planning)
            run.record["video"] = None
    finally:
        if tmp is not None:
            tmp.unlink(missing_ok=True)
    return run


def run_demo(args) -> int:
    from robot_handover.cli.commands._inputs import check_video_path
    from robot_handover.eval.record import OutDirLock, check_out_dir, clear_record

    out = args.out if args.out is not None else _default_out()
    check_out_dir(out, args.overwrite)
    check_video_path(args.video, args.overwrite)
    if args.task in TOOL_USE_TASKS:
        from robot_handover.cli.commands.tool_use import run_tool_use_demo

        with OutDirLock(out):
            return run_tool_use_demo(args.task, args.seed, out, False, args.video)
    cfg = _config(args)
    _check_task(cfg, given=args.task is not None)
    with OutDirLock(out):
        if args.overwrite:
            clear_record(out)
        run = _run_with_video(cfg, out, args)
    if args.json:
        print(json.dumps(run.record, indent=2))
    else:
        print(f"handover demo: tool {cfg.tool}, seed {cfg.seed}, scenario {cfg.name}")
        print(_summary_line(run.record))
        phases = ", ".join(f"{p['name']} {p['duration_s']:.2f}" for p in run.record["phases"])
        print(f"phases [s]: {phases}")
        print(f"record: {out}/{', '.join(['episode.json', 'trace.npz', *run.record.get('plots', [])])}"
              + (f"; video: {run.record['video'] or 'none (no frame was rendered)'}" if args.video else ""))
    return 0 if run.result.success else 1


def _parse_seeds(text: str) -> list[int]:
    from robot_handover.cli.commands._inputs import parse_seeds

    return parse_seeds(text)


def _progress(o, n: int, eta_s: float | None) -> str:
    """The progress line of seed outcome ``o`` (:class:`~robot_handover.eval.batch.SeedOutcome`) of ``n``."""
    rec = o.record
    if o.kept:
        return f"[{o.index + 1}/{n}] seed {o.seed}: kept ({'ok' if rec['success'] else rec['failure']})"
    return (f"[{o.index + 1}/{n}] seed {o.seed}: {'ok' if rec['success'] else rec['failure']} "
            f"({rec['metrics'].get('episode_wall_time_s', 0):.1f} s wall) eta {eta_s:.0f} s")


def _run_seeds(base, seeds: list[int], out: Path, resume: bool, overwrite: bool) -> tuple[list, bool]:
    """Run (or with ``resume`` keep) each seed's record (:func:`~robot_handover.eval.batch.iter_batch`),
    printing the progress; returns the rows (:class:`~robot_handover.eval.batch.BatchRow`) of
    the finished seeds and whether Ctrl-C stopped the loop."""
    from robot_handover.eval.batch import iter_batch

    rows: list = []
    t0 = time.perf_counter()
    ran = 0
    try:
        for o in iter_batch(base, seeds, out, resume, overwrite):
            rows.append(o.row)
            eta = None
            if not o.kept:
                ran += 1
                eta = (time.perf_counter() - t0) / ran * (len(seeds) - o.index - 1)
            print(_progress(o, len(seeds), eta), file=sys.stderr, flush=True)
    except KeyboardInterrupt:
        _hold_signals()
        return rows, True
    except Exception:
        if not interrupts.received():
            raise
        _hold_signals()  # the interrupt, surfacing through a library as another exception
        return rows, True
    _hold_signals()
    return rows, False


_HELD = (signal.SIGINT, signal.SIGTERM)


def _hold_signals() -> None:
    """Hold Ctrl-C and SIGTERM back (they stay pending) while the summary is written."""
    signal.pthread_sigmask(signal.SIG_BLOCK, _HELD)


def _release_signals() -> None:
    """Deliver what :func:`_hold_signals` held back (a pending Ctrl-C raises here)."""
    signal.pthread_sigmask(signal.SIG_UNBLOCK, _HELD)


def _fmt(v, scale: float = 1.0, fmt: str = ".1f") -> str:
    from robot_handover.eval.batch import fmt_value

    return fmt_value(v, scale, fmt)


def _write_summary(out: Path, base, seeds: list[int], rows: list, interrupted: bool) -> dict:
    """``summary.json`` and ``summary.md`` of the finished ``rows`` (atomic); the summary as a dict."""
    from robot_handover.eval.batch import summarise, write_summary

    summary = summarise(base.name, base.tool, seeds, rows, interrupted)
    write_summary(out, summary)
    return summary.as_dict()


def run_batch(args) -> int:
    """``handover batch``: the scenario over ``--seeds`` (:mod:`robot_handover.eval.batch`),
    the progress on standard error and the tally on standard output."""
    from robot_handover.eval.batch import batch_manifest, check_batch_out
    from robot_handover.eval.record import OutDirLock, atomic_write_json
    from robot_handover.eval.scenarios import config_to_dict

    seeds = _parse_seeds(args.seeds)
    base = _config(argparse.Namespace(**{**vars(args), "seed": None}))
    _check_task(base, given=args.task is not None)
    if args.resume and args.out is None:
        raise ConfigError("--resume needs --out (the batch folder to finish)")
    out = args.out if args.out is not None else _default_out("batch-")
    base_dict = {k: v for k, v in config_to_dict(base).items() if k != "seed"}
    check_batch_out(out, base_dict, args.resume, args.overwrite)
    manifest = batch_manifest(base_dict, seeds)
    # SIGTERM ends the batch like Ctrl-C: the finished seeds and their summary stay.
    with interrupts.handled(sigterm=True):
        with OutDirLock(out):
            atomic_write_json(out / "batch.json", manifest)
            rows, interrupted = _run_seeds(base, seeds, out, args.resume, args.overwrite)
            try:
                summary = _write_summary(out, base, seeds, rows, interrupted)
            finally:
                _release_signals()
    if interrupted:
        print(f"interrupted: {len(rows)}/{len(seeds)} seeds finished and summarised in {out}/summary.md; "
              f"finish with: handover batch ... --out {out} --resume", file=sys.stderr)
        return 130
    print(f"{summary['successes']}/{len(rows)} succeeded; failures: {summary['failures'] or 'none'}; "
          f"median wall {_fmt(summary['median_wall_s'])} s, median real-time factor "
          f"{_fmt(summary['median_real_time_factor'], fmt='.2f')}; summary: {out}/summary.md")
    return 0


def run_replay(args) -> int:
    from robot_handover.eval.record import OutDirLock, check_out_dir, clear_record, load_record, unknown_keys
    from robot_handover.eval.scenarios import ScenarioConfig, config_from_dict, run_scenario

    rec = load_record(args.record)
    extra = unknown_keys(rec)
    if extra:
        print(f"handover replay: warning: {args.record}: keys this version does not know, ignored: "
              f"{', '.join(extra)}", file=sys.stderr)
    try:
        cfg = config_from_dict(ScenarioConfig, rec["config"]["scenario"])
    except (KeyError, TypeError, ValueError) as exc:
        raise RecordError(f"{args.record}: the record has no usable scenario configuration ({exc})") from None
    if args.out is not None:
        check_out_dir(args.out, args.overwrite)
    lock = OutDirLock(args.out) if args.out is not None else contextlib.nullcontext()
    with lock:
        if args.out is not None and args.overwrite:
            clear_record(args.out)
        run = run_scenario(cfg, args.out, plots=args.out is not None)
    new = run.record
    same = new["success"] == rec["success"] and new["failure"] == rec.get("failure")
    print(f"recorded: {'success' if rec['success'] else rec.get('failure')}; replayed: "
          f"{'success' if new['success'] else new['failure']} -> {'same outcome' if same else 'DIFFERENT outcome'}")
    for k in ("episode_sim_time_s", "peak_wrist_force_n", "carry_load_median_n", "min_robot_receiver_distance_m"):
        a, b = rec.get("metrics", {}).get(k), new["metrics"].get(k)
        if isinstance(a, (int, float)) and isinstance(b, (int, float)):
            print(f"  {k}: {a:.4f} -> {b:.4f}")
    return 0 if same else 1

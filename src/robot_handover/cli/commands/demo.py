"""``handover demo``, ``handover batch`` and ``handover replay``."""

from __future__ import annotations

import argparse
import json
import sys
import time
from dataclasses import replace
from datetime import datetime
from pathlib import Path

DEMO_EPILOG = """examples:
  handover demo                                 the default handover, record in runs/<timestamp>/
  handover demo --seed 7 --out runs/seed7       another tool pose and receiver position
  handover demo --tool hammer --video hammer.mp4
  handover demo --scenario out-of-reach         a receiver the robot cannot reach (ends 'unreachable')
  handover demo --json | jq .metrics            print the record
  handover demo --tool stubby_screwdriver --task screw --strategy task
                                                task-oriented (000): metrics.in_hand_adjustment_deg
  handover demo --task pull-back --seed 3       tool use (004): pull-back, push-forward, push-sideways, channel
  handover demo --hand physical --receiver hesitates   a receiver whose own hand holds by contact
"""

BATCH_EPILOG = """examples:
  handover batch --seeds 0-19                   20 seeds of the demo, a tally and a table
  handover batch --seeds 0-4 --tool knife --out runs/knife
  handover batch --hand physical --receiver population --seeds 0-49   50 drawn receivers
"""

REPLAY_EPILOG = """examples:
  handover replay runs/demo/episode.json        re-run with the recorded configuration and compare
"""


def _common(p: argparse.ArgumentParser) -> None:
    p.add_argument("--scenario", default="demo", help="scenario name (default: demo)")
    p.add_argument("--tool", default=None, help="library tool name, Workshop Tools folder or mesh file")
    p.add_argument("--transport", default=None, help="transport controller (default: the scenario's)")
    p.add_argument("--release", default=None, help="release controller (default: the scenario's)")
    p.add_argument("--receiver", default=None, help="receiver behaviour model (default: the scenario's)")
    p.add_argument("--hand", choices=("proxy", "physical"), default=None, help="receiver hand: proxy (default) or physical "
                   "(holds by contact; --receiver then names its profile: typical, population, hesitates, ...)")
    p.add_argument("--perception", default=None, help="'truth' (simulator) or 'rgbd' (default: the scenario's)")
    p.add_argument("--planner", "--strategy", dest="planner", default=None,
                   help="handover strategy: handle-first, task, auto, safe, typical (default: the scenario's)")
    p.add_argument("--manipulandum-pose", default=None, metavar='"x y z qw qx qy qz"',
                   help="pose of the task's manipulandum (level III), metres and a unit quaternion")
    p.add_argument("--task", default=None, help="the receiver's next task for task-oriented planners (e.g. screw); "
                                               "pull-back, push-forward, push-sideways or channel run a tool-use "
                                               "trial (paper 004) instead")


def register(sub) -> None:
    p = sub.add_parser("demo", help="run one simulated handover and write its record",
                       description="Run one handover in the simulated cell: grasp the tool away from its handle, "
                                   "carry it handle-first to the receiver, release when the receiver holds the load, "
                                   "retract. Writes episode.json, trace.npz and plots.",
                       epilog=DEMO_EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    _common(p)
    p.add_argument("--seed", type=int, default=0, help="varies the tool pose and the receiver position (default 0)")
    p.add_argument("--out", type=Path, default=None, help="record folder (default runs/<timestamp>/)")
    p.add_argument("--json", action="store_true", help="print the record to standard output")
    p.add_argument("--video", type=Path, default=None, metavar="PATH.mp4", help="render the episode offscreen")
    p.add_argument("--viewer", action="store_true", help="open MuJoCo's interactive viewer (needs a display)")
    p.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
    p.set_defaults(func=run_demo)

    b = sub.add_parser("batch", help="run many seeds and tally the outcomes",
                       description="Run the scenario over several seeds; writes one record folder per seed and "
                                   "summary.json / summary.md with the success tally and failure reasons.",
                       epilog=BATCH_EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    _common(b)
    b.add_argument("--seeds", default="0-19", help="a range 'A-B' or a list 'A,B,C' (default 0-19)")
    b.add_argument("--out", type=Path, default=None, help="folder (default runs/batch-<timestamp>/)")
    b.set_defaults(func=run_batch)

    r = sub.add_parser("replay", help="re-run an episode from its record and compare",
                       description="Rebuild the configuration stored in an episode record, run it again and "
                                   "compare success, failure and metrics.",
                       epilog=REPLAY_EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    r.add_argument("record", type=Path, help="episode.json or its folder")
    r.add_argument("--out", type=Path, default=None, help="where to write the new record (default: none)")
    r.set_defaults(func=run_replay)


def _config(args):
    from robot_handover.eval.scenarios import default_config

    cfg = default_config(args.scenario)
    changes = {k: getattr(args, k) for k in ("tool", "transport", "release", "receiver", "perception", "planner", "hand")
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


def run_demo(args) -> int:
    from robot_handover.eval.scenarios import run_scenario

    if args.task in TOOL_USE_TASKS:
        from robot_handover.cli.commands.tool_use import run_tool_use_demo

        out = args.out or Path("runs") / datetime.now().strftime("%Y%m%d-%H%M%S")
        return run_tool_use_demo(args.task, args.seed, out, False, args.video)
    cfg = _config(args)
    out = args.out or Path("runs") / datetime.now().strftime("%Y%m%d-%H%M%S")
    run = run_scenario(cfg, out, video=args.video, viewer=args.viewer, plots=not args.no_plots)
    if args.json:
        print(json.dumps(run.record, indent=2))
    else:
        print(f"handover demo: tool {cfg.tool}, seed {cfg.seed}, scenario {cfg.name}")
        print(_summary_line(run.record))
        phases = ", ".join(f"{p['name']} {p['duration_s']:.2f}" for p in run.record["phases"])
        print(f"phases [s]: {phases}")
        print(f"record: {out}/episode.json, trace.npz, phases.png, distance.png, wrist_force.png"
              + (f"; video: {args.video}" if args.video else ""))
    return 0 if run.result.success else 1


def _parse_seeds(text: str) -> list[int]:
    try:
        if "-" in text:
            a, b = text.split("-", 1)
            return list(range(int(a), int(b) + 1))
        return [int(s) for s in text.split(",") if s.strip()]
    except ValueError:
        raise ValueError(f"--seeds must look like '0-19' or '1,4,7', got {text!r}") from None


def run_batch(args) -> int:
    from robot_handover.eval.scenarios import run_scenario

    seeds = _parse_seeds(args.seeds)
    base = _config(argparse.Namespace(**{**vars(args), "seed": None}))
    out = args.out or Path("runs") / f"batch-{datetime.now().strftime('%Y%m%d-%H%M%S')}"
    rows = []
    t0 = time.perf_counter()
    for i, seed in enumerate(seeds):
        run = run_scenario(replace(base, seed=seed), out / f"seed{seed:03d}", plots=False)
        m = run.record["metrics"]
        rows.append({"seed": seed, "success": run.record["success"], "failure": run.record["failure"],
                     "detail": run.record["failure_detail"], "wall_s": m.get("episode_wall_time_s"),
                     "sim_s": m.get("episode_sim_time_s"), "rtf": m.get("real_time_factor"),
                     "peak_wrist_force_n": m.get("peak_wrist_force_n"),
                     "min_distance_m": m.get("min_robot_receiver_distance_m")})
        done = i + 1
        eta = (time.perf_counter() - t0) / done * (len(seeds) - done)
        print(f"[{done}/{len(seeds)}] seed {seed}: {'ok' if rows[-1]['success'] else rows[-1]['failure']} "
              f"({m.get('episode_wall_time_s', 0):.1f} s wall) eta {eta:.0f} s", file=sys.stderr, flush=True)
    ok = sum(r["success"] for r in rows)
    reasons: dict[str, int] = {}
    for r in rows:
        if not r["success"]:
            reasons[r["failure"]] = reasons.get(r["failure"], 0) + 1
    import numpy as np

    summary = {"scenario": base.name, "tool": base.tool, "seeds": seeds, "successes": ok, "episodes": len(rows),
               "failures": reasons, "median_wall_s": float(np.median([r["wall_s"] for r in rows])),
               "median_real_time_factor": float(np.median([r["rtf"] for r in rows])), "rows": rows}
    out.mkdir(parents=True, exist_ok=True)
    (out / "summary.json").write_text(json.dumps(summary, indent=2))
    lines = [f"# {base.name}: {base.tool}, {ok}/{len(rows)} succeeded", "",
             "| seed | outcome | wall [s] | sim [s] | RTF | peak wrist force [N] | min distance [cm] |",
             "|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['seed']} | {'ok' if r['success'] else r['failure']} | {r['wall_s']:.1f} | {r['sim_s']:.1f} | "
                     f"{r['rtf']:.2f} | {r['peak_wrist_force_n']:.1f} | "
                     f"{'n/a' if r['min_distance_m'] is None else format(100 * r['min_distance_m'], '.1f')} |")
    (out / "summary.md").write_text("\n".join(lines) + "\n")
    print(f"{ok}/{len(rows)} succeeded; failures: {reasons or 'none'}; median wall {summary['median_wall_s']:.1f} s, "
          f"median real-time factor {summary['median_real_time_factor']:.2f}; summary: {out}/summary.md")
    return 0


def run_replay(args) -> int:
    from robot_handover.eval.record import load_record
    from robot_handover.eval.scenarios import ScenarioConfig, config_from_dict, run_scenario

    rec = load_record(args.record)
    try:
        cfg = config_from_dict(ScenarioConfig, rec["config"]["scenario"])
    except (KeyError, TypeError) as exc:
        raise ValueError(f"{args.record}: the record has no usable scenario configuration ({exc})") from None
    run = run_scenario(cfg, args.out, plots=args.out is not None)
    new = run.record
    same = new["success"] == rec["success"] and new["failure"] == rec["failure"]
    print(f"recorded: {'success' if rec['success'] else rec['failure']}; replayed: "
          f"{'success' if new['success'] else new['failure']} -> {'same outcome' if same else 'DIFFERENT outcome'}")
    for k in ("episode_sim_time_s", "peak_wrist_force_n", "carry_load_median_n", "min_robot_receiver_distance_m"):
        if k in rec["metrics"] and k in new["metrics"]:
            print(f"  {k}: {rec['metrics'][k]:.4f} -> {new['metrics'][k]:.4f}")
    return 0 if same else 1

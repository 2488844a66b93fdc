"""Where the time of one episode goes (no rendering): cProfile of one ``demo`` episode,
summarised by component, and the real-time factor without the profiler.

Components (inclusive times, so nested ones are also inside their parents):
mj_step (MuJoCo), the receiver's tick (``SimCell._receiver_tick``), the cell's other
per-tick work (contacts, distance, TCP velocity), the ground-truth monitor
(``SimMonitor``), the episode's per-tick Python (``Episode._tick`` minus the cell and
the monitor), IK tracking, and the planner.

examples:
  PYTHONPATH=src python bench/profile_episode.py --seed 1
  PYTHONPATH=src python bench/profile_episode.py --seed 1 --out bench/results/profile_episode.json
"""

from __future__ import annotations

import argparse
import cProfile
import json
import pstats
import sys
import time

#: (label, file fragment, function name) of the functions whose inclusive time is reported.
ROWS = (
    ("episode total (Episode.run)", "episode/runner.py", "run"),
    ("Episode._tick (per control tick)", "episode/ticking.py", "_tick"),
    ("SimCell.step", "sim/cell.py", "step"),
    ("  mj_step", "~", "<built-in method mujoco._functions.mj_step>"),
    ("  SimCell._receiver_tick", "sim/cell_receiver.py", "_receiver_tick"),
    ("  SimCell._check_contacts", "sim/cell.py", "_check_contacts"),
    ("  SimCell._robot_receiver_distance", "sim/cell.py", "_robot_receiver_distance"),
    ("  SimCell._tcp_velocity", "sim/cell.py", "_tcp_velocity"),
    ("SimMonitor.sample", "sim/truth.py", "sample"),
    ("SimCell.truth_robot_holding (all callers)", "sim/cell_truth.py", "truth_robot_holding"),
    ("SimCell.truth_grip_force_n (all callers)", "sim/cell_truth.py", "truth_grip_force_n"),
    ("SimCell.gripper_state", "sim/cell.py", "gripper_state"),
    ("SimCell.receiver_hand", "sim/cell_receiver.py", "receiver_hand"),
    ("IK fk", "kinematics/ik.py", "fk"),
    ("Episode._ik_track", "episode/motions.py", "_ik_track"),
    ("R_to_quat", "geometry/transforms.py", "R_to_quat"),
    ("planner.plan", "planning/", "plan"),
)


def _inclusive(stats: pstats.Stats) -> dict[str, tuple[float, int]]:
    out = {}
    for (path, _line, func), (cc, nc, tt, ct, callers) in stats.stats.items():
        for label, frag, name in ROWS:
            if func == name and (frag == "~" and path == "~" or frag != "~" and frag in path):
                t, n = out.get(label, (0.0, 0))
                out[label] = (t + ct, n + nc)
    return out


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--out", default=None, help="write the numbers as JSON here")
    args = p.parse_args()
    from robot_handover.eval.scenarios import default_config, run_scenario, with_seed

    cfg = with_seed(default_config("demo"), args.seed)
    run_scenario(with_seed(cfg, args.seed + 100), plots=False)  # warm caches (tool meshes, symmetry, imports)
    c0, t0 = time.process_time(), time.perf_counter()
    out = run_scenario(cfg, plots=False)
    cpu, wall = time.process_time() - c0, time.perf_counter() - t0
    sim = out.record["metrics"]["episode_sim_time_s"]
    ticks = len(out.result.trace["t"])
    prof = cProfile.Profile()
    prof.enable()
    run_scenario(cfg, plots=False)
    prof.disable()
    st = pstats.Stats(prof)
    inc = _inclusive(st)
    total = inc.get("episode total (Episode.run)", (st.total_tt, 1))[0]
    res = {"seed": args.seed, "outcome": out.record["failure"] or "success", "sim_s": sim, "ticks": ticks,
           "cpu_s": cpu, "wall_s": wall, "real_time_factor_cpu": sim / cpu, "cpu_us_per_tick": 1e6 * cpu / ticks,
           "profile": {k: {"s": v[0], "calls": v[1], "share": v[0] / total} for k, v in inc.items()}}
    print(f"seed {args.seed}: {res['outcome']}, {sim:.2f} s simulated in {ticks} ticks; CPU {cpu:.2f} s "
          f"(x{sim / cpu:.2f} real time on CPU time, wall {wall:.2f} s), {res['cpu_us_per_tick']:.0f} us/tick")
    print(f"{'component (profiled, inclusive)':45s} {'s':>7s} {'calls':>8s} {'share':>6s} {'us/call':>8s}")
    for label, _f, _n in ROWS:
        if label in inc:
            t, n = inc[label]
            print(f"{label:45s} {t:7.2f} {n:8d} {100 * t / total:5.1f}% {1e6 * t / max(n, 1):8.1f}")
    if args.out:
        with open(args.out, "w") as f:
            json.dump(res, f, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())

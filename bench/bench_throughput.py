"""Benchmark throughput: the same episodes with 1 and with N local workers.

Runs ``--episodes`` episodes of a split (default: ``behaviour``, full-length
screwdriver handovers) in fresh run folders, first in-process (1 worker), then on
Ray with ``--workers`` workers, and reports episodes per hour, the speed-up, the
per-episode wall and CPU time, and an estimate for a cluster, with the numbers it
rests on: hours = episodes x CPU s per episode / (cores x parallel efficiency),
the efficiency being the measured speed-up / workers.

examples:
  PYTHONPATH=src python bench/bench_throughput.py --episodes 6 --workers 2 --out bench/results/throughput.json
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path


def _run(eps, workers: int, folder: Path) -> dict:
    from robot_handover.eval.benchmark.runner import comparable, run_benchmark

    t0 = time.perf_counter()
    rows = run_benchmark(eps, folder, workers=workers, progress=False)
    wall = time.perf_counter() - t0
    return {"workers": workers, "episodes": len(rows), "wall_s": wall, "episodes_per_hour": 3600 * len(rows) / wall,
            "episode_wall_s_median": statistics.median(r["wall_s"] for r in rows),
            "episode_cpu_s_median": statistics.median(r["cpu_s"] for r in rows),
            "episode_cpu_s_mean": statistics.fmean(r["cpu_s"] for r in rows),
            "sim_s_mean": statistics.fmean(r["metrics"].get("episode_sim_time_s", 0.0) for r in rows),
            "rows": [comparable(r) for r in rows]}


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--split", default="behaviour")
    p.add_argument("--episodes", type=int, default=6)
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--cluster-episodes", type=int, default=10_000)
    p.add_argument("--cluster-cores", type=int, default=64)
    p.add_argument("--out", default=None)
    args = p.parse_args()
    from robot_handover.eval.benchmark import splits as S

    eps = S.episodes([S.get_split(args.split)], [S.PART_CONFIGS["default"]], subset=args.episodes)
    with tempfile.TemporaryDirectory(prefix="handover-throughput-") as tmp:
        one = _run(eps, 1, Path(tmp) / "one")
        many = _run(eps, args.workers, Path(tmp) / "many")
    same = one.pop("rows") == many.pop("rows")
    speedup = many["episodes_per_hour"] / one["episodes_per_hour"]
    eff = min(1.0, speedup / args.workers)
    cpu = one["episode_cpu_s_mean"]
    hours = args.cluster_episodes * cpu / (args.cluster_cores * eff) / 3600
    res = {"split": args.split, "one_worker": one, "many_workers": many, "speedup": speedup,
           "rows_identical": same, "load_average": os.getloadavg(), "cpu_count": os.cpu_count(),
           "cluster_estimate": {"episodes": args.cluster_episodes, "cores": args.cluster_cores,
                                "cpu_s_per_episode": cpu, "parallel_efficiency": eff, "hours": hours}}
    print(f"1 worker: {one['episodes_per_hour']:.0f} ep/h ({one['wall_s']:.0f} s for {one['episodes']}); "
          f"{args.workers} workers: {many['episodes_per_hour']:.0f} ep/h ({many['wall_s']:.0f} s); "
          f"speed-up x{speedup:.2f}; rows identical: {same}")
    print(f"per episode: wall {one['episode_wall_s_median']:.1f} s (1 worker) / {many['episode_wall_s_median']:.1f} s "
          f"({args.workers}), CPU {cpu:.1f} s for {one['sim_s_mean']:.1f} s simulated; load average {os.getloadavg()}")
    print(f"estimate: {args.cluster_episodes} episodes x {cpu:.1f} CPU s / ({args.cluster_cores} cores x "
          f"{eff:.2f} efficiency) = {hours:.2f} h")
    if args.out:
        Path(args.out).write_text(json.dumps(res, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())

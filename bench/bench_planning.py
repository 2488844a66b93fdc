"""Planning time of the strategies once skills and substitutions are loaded.

Run: .venv/bin/python bench/bench_planning.py [--repeats 20]
Prints the median and the 90th percentile wall time per (tool, task, strategy) [ms], over
seeded tool poses like the cell's (position +-5 cm, yaw +-0.35 rad). The first plan of each
(tool, task, strategy) loads the skill and the substitution and is not counted. The
matrix tools of the presentation study, the library screwdriver and a Workshop hammer
(skipped when the data set is absent).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from robot_handover.kinematics.ik import DampedLeastSquaresIK
from robot_handover.geometry import R_from_axis_angle, make_T
from robot_handover.planning.planner import PlanningContext
from robot_handover.planning.strategies import STRATEGIES, make_strategy
from robot_handover.tools import get_tool

CASES = [("stubby_screwdriver", "push"), ("stubby_screwdriver", "knock"), ("stubby_screwdriver", "screw"),
         ("metal_spoon", "stir"), ("metal_spoon", "push"), ("metal_spoon", "cut"), ("screwdriver", "screw"),
         ("workshop:hammer", "knock")]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeats", type=int, default=20)
    args = ap.parse_args()
    from robot_handover.sim.cell import SimCell

    cell = SimCell(get_tool("screwdriver"))
    kin = cell.kinematics()
    ik = DampedLeastSquaresIK(kin)
    rng = np.random.default_rng(0)
    allt = []
    per: dict[str, list[float]] = {s: [] for s in STRATEGIES}
    for tool_name, task in CASES:
        try:
            tool = get_tool(tool_name)
        except FileNotFoundError as e:
            print(f"{tool_name:20s} skipped: {e}")
            continue
        zmin = float(tool.bounds_m()[0, 2])
        for strat in STRATEGIES:
            planner = make_strategy(strat)
            ts, ok = [], 0
            for i in range(args.repeats + 1):
                yaw = np.pi / 2 + rng.uniform(-0.35, 0.35)
                T = make_T(R_from_axis_angle([0, 0, 1], yaw), [0.48 + rng.uniform(-0.05, 0.05), -0.22, 0.75 - zmin])
                ctx = PlanningContext(tool, T, np.array([0.5, 0.72, 0.92]), None, 0.75, kin, ik, task)
                t0 = time.perf_counter()
                g, p = planner.plan(ctx)
                dt = time.perf_counter() - t0
                if i == 0:
                    continue  # first call loads the skill and the substitution
                ts.append(dt)
                ok += int(g.feasible and p.feasible)
            allt += ts
            per[strat] += ts
            print(f"{tool_name:20s} {task:6s} {strat:8s} median {1000 * np.median(ts):7.1f} ms  "
                  f"p90 {1000 * np.percentile(ts, 90):7.1f} ms  feasible {ok}/{len(ts)}")
    print(f"all: median {1000 * np.median(allt):.1f} ms, p90 {1000 * np.percentile(allt, 90):.1f} ms")
    for strat in STRATEGIES:
        ts = per[strat]
        print(f"{strat:8s} median {1000 * np.median(ts):.1f} ms")


if __name__ == "__main__":
    main()

"""The first perception of a tool in an episode, as the episode charges it to the clock.

A fresh cell and locator per run (cold: the process has not seen the tool; warm: the same
tool again in a new episode), the tool's perception model prepared before the episode as
``run_scenario`` does (reported apart), the background captured once. The charged time is
the pipeline's own ``total_s`` (the simulator's camera rendering is not the robot's cost).

    python bench/bench_first_perception.py --repeats 5 --out bench/results/first_perception.json
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import time
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

from robot_handover.eval import parts_registry as parts  # noqa: E402
from robot_handover.eval.scenarios import default_config  # noqa: E402
from robot_handover.sim.cell import SimCell  # noqa: E402
from robot_handover.tools.registry import get_tool  # noqa: E402


def one(tool_name: str, seed: int) -> dict:
    cfg = default_config("demo")
    tool = get_tool(tool_name)
    cell = SimCell(tool, cfg.cell, parts.make_receiver("gesture", cfg), seed=seed)
    loc = parts.make_locator("rgbd", cfg)
    t0 = time.perf_counter()
    prep = loc.prepare(tool)
    est = loc.locate(cell, tool)
    wall = time.perf_counter() - t0
    cell.close()
    return {"tool": tool_name, "seed": seed, "ok": bool(est.ok), "charged_s": float(est.info.get("total_s", wall)),
            "tool_preparation_s": prep, "wall_with_rendering_s": wall}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--tools", nargs="+", default=["screwdriver", "hammer", "stubby_screwdriver"])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--out", type=Path, default=Path("bench/results/first_perception.json"))
    args = ap.parse_args()
    rows = [one(t, s) for t in args.tools for s in range(args.repeats)]
    cold = [r for r in rows if r["seed"] == 0]
    warm = [r for r in rows if r["seed"] > 0]
    summary = {
        "median_charged_s_cold": statistics.median(r["charged_s"] for r in cold),
        "median_charged_s_warm": statistics.median(r["charged_s"] for r in warm) if warm else None,
        "median_tool_preparation_s_cold": statistics.median(r["tool_preparation_s"] for r in cold),
        "located": sum(r["ok"] for r in rows), "runs": len(rows), "rows": rows,
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(summary, indent=2))
    print(json.dumps({k: v for k, v in summary.items() if k != "rows"}, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""The part combinations that failed together, rerun on fixed seeds (issue: the parts work
together). Each row: the preset's parts with some swapped, over seeds 101-505.

    python bench/bench_combinations.py --out bench/results/combinations.json
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from dataclasses import replace
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

from robot_handover.eval.scenarios import apply_preset, default_config, run_scenario  # noqa: E402

SEEDS = (101, 202, 303, 404, 505)
COMBOS: dict[str, dict] = {
    "baseline": {},
    "baseline +rgbd": {"perception": "rgbd"},
    "baseline +dmp-r2": {"transport": "dmp-r2"},
    "baseline +grip-force": {"release": "grip-force"},
    "baseline +dmp-r2 +grip-force": {"transport": "dmp-r2", "release": "grip-force"},
    "baseline +rgbd +dmp-r2 +grip-force": {"perception": "rgbd", "transport": "dmp-r2", "release": "grip-force"},
    "stubby screw auto +dmp-r2 +grip-force": {"tool": "stubby_screwdriver", "task": "screw", "planner": "auto",
                                              "transport": "dmp-r2", "release": "grip-force"},
    "stubby screw auto +dmp-r2 +grip-force +rgbd": {"tool": "stubby_screwdriver", "task": "screw", "planner": "auto",
                                                    "transport": "dmp-r2", "release": "grip-force",
                                                    "perception": "rgbd"},
    "hammer seed 3 +dmp-r2": {"tool": "hammer", "transport": "dmp-r2", "seeds": (3,)},
    "full (default)": {"preset": "full"},
}


def config_for(name: str, seed: int):
    spec = dict(COMBOS[name])
    spec.pop("seeds", None)
    cfg = apply_preset(default_config("demo"), spec.pop("preset", "baseline"))
    task = spec.pop("task", None)
    if task is not None:
        cfg = replace(cfg, episode=replace(cfg.episode, task=task))
    return replace(cfg, seed=seed, **spec)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", type=Path, default=Path("bench/results/combinations.json"))
    ap.add_argument("--only", nargs="+", default=None, help="combination names (default: all)")
    args = ap.parse_args()
    rows = []
    names = args.only or list(COMBOS)
    for name in names:
        for seed in COMBOS[name].get("seeds", SEEDS):
            t0 = time.perf_counter()
            run = run_scenario(config_for(name, seed), None, plots=False)
            m = run.record["metrics"]
            rows.append({"combination": name, "seed": seed, "success": run.record["success"],
                         "failure": run.record["failure"], "detail": run.record["failure_detail"],
                         **{k: m.get(k) for k in ("merl_percent", "transfer_time_s", "phase_transport_s",
                                                  "episode_sim_time_s", "cycle_time_s", "peak_wrist_force_n",
                                                  "in_hand_adjustment_deg")}})
            print(f"{name} seed {seed}: {'ok' if rows[-1]['success'] else rows[-1]['failure']} "
                  f"({time.perf_counter() - t0:.0f} s wall)", file=sys.stderr, flush=True)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(rows, indent=2))
    for name in names:
        rs = [r for r in rows if r["combination"] == name]
        ok = sum(r["success"] for r in rs)
        tt = [r["phase_transport_s"] for r in rs if r["phase_transport_s"] is not None]
        print(f"| {name} | {ok}/{len(rs)} | "
              f"{', '.join(sorted({r['failure'] for r in rs if not r['success']})) or '-'} | "
              f"transport {min(tt):.1f}-{max(tt):.1f} s |" if tt else f"| {name} | {ok}/{len(rs)} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())

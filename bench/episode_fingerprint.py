"""Fingerprints of demo episodes for exact-behaviour checks of speed-ups.

Runs the ``demo`` scenario on the given seeds (no rendering, no plots) with whatever
``robot_handover`` is on ``PYTHONPATH`` and writes, per seed, the outcome, every
metric except wall-clock ones, and a SHA-256 of each trace column, to a JSON file.
Two such files from two source trees are compared with ``--compare A B``: a speed-up
is exact when they are identical (columns one tree lacks are listed, not failed).

examples:
  PYTHONPATH=/tmp/base/src python bench/episode_fingerprint.py --seeds 0-4 --out before.json
  PYTHONPATH=src python bench/episode_fingerprint.py --seeds 0-4 --out after.json
  python bench/episode_fingerprint.py --compare before.json after.json
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
import time

WALL = ("wall_time", "real_time_factor")


def fingerprint(seed: int) -> dict:
    import numpy as np

    from robot_handover.eval.scenarios import default_config, run_scenario, with_seed

    t0, c0 = time.perf_counter(), time.process_time()
    out = run_scenario(with_seed(default_config("demo"), seed), plots=False)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    tr = out.result.trace
    return {"success": out.record["success"], "failure": out.record["failure"],
            "metrics": {k: v for k, v in out.record["metrics"].items() if not any(w in k for w in WALL)},
            "trace_sha256": {k: hashlib.sha256(np.ascontiguousarray(v).tobytes()).hexdigest()
                             for k, v in sorted(tr.items()) if v.dtype != object},
            "wall_s": wall, "cpu_s": cpu, "sim_s": out.record["metrics"]["episode_sim_time_s"]}


def compare(a: dict, b: dict) -> int:
    bad = 0
    for seed in sorted(set(a) | set(b)):
        x, y = a.get(seed), b.get(seed)
        if x is None or y is None:
            print(f"seed {seed}: only in one file")
            bad += 1
            continue
        for key in ("success", "failure", "metrics"):
            if x[key] != y[key]:
                bad += 1
                print(f"seed {seed}: {key} differs: {x[key]} vs {y[key]}")
        cols = set(x["trace_sha256"]) & set(y["trace_sha256"])
        diff = [c for c in sorted(cols) if x["trace_sha256"][c] != y["trace_sha256"][c]]
        only = sorted(set(x["trace_sha256"]) ^ set(y["trace_sha256"]))
        bad += len(diff)
        print(f"seed {seed}: {x['failure'] or 'success'}; {len(cols) - len(diff)}/{len(cols)} trace columns identical"
              + (f", differ: {diff}" if diff else "") + (f"; in one only: {only}" if only else "")
              + f"; cpu {x['cpu_s']:.1f} -> {y['cpu_s']:.1f} s for {x['sim_s']:.1f} s simulated")
    print("IDENTICAL" if bad == 0 else f"{bad} DIFFERENCES")
    return 0 if bad == 0 else 1


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--seeds", default="0-4", help="A-B or A,B,C (default 0-4)")
    p.add_argument("--out", help="fingerprint file to write")
    p.add_argument("--compare", nargs=2, metavar=("A", "B"), help="compare two fingerprint files")
    args = p.parse_args()
    if args.compare:
        a, b = (json.load(open(f)) for f in args.compare)
        return compare(a, b)
    if not args.out:
        p.error("--out is required unless --compare is given")
    s = args.seeds
    seeds = list(range(int(s.split("-")[0]), int(s.split("-")[1]) + 1)) if "-" in s else [int(v) for v in s.split(",")]
    res = {}
    for seed in seeds:
        res[str(seed)] = fingerprint(seed)
        print(f"seed {seed}: {res[str(seed)]['failure'] or 'success'} cpu {res[str(seed)]['cpu_s']:.1f} s", file=sys.stderr)
    with open(args.out, "w") as f:
        json.dump(res, f, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Fingerprints of demo episodes for exact-behaviour checks of speed-ups.

Runs the ``demo`` scenario on the given cases (no rendering, no plots) with whatever
``robot_handover`` is on ``PYTHONPATH`` and writes, per case, the outcome, every
metric except wall-clock ones, and a SHA-256 and the sum of each trace column, to a
JSON file. A case is ``SEED`` (the default proxy-hand demo) or ``KIND:SEED`` with KIND
``proxy``, ``hammer`` (the proxy hand, tool "hammer"), ``physical`` (``hand="physical"``),
``physical-hammer`` (``hand="physical"``, tool "hammer") or ``population``
(``hand="physical"``, receiver "population"). ``--budget`` charges the
compute at a fixed budget (0.1 s a frame, 0.5 s a plan) so that the episode does not
depend on the machine's load.
Two such files from two source trees are compared with ``--compare A B``: a speed-up
is exact when they are identical (columns one tree lacks are listed, not failed).

examples:
  PYTHONPATH=/tmp/base/src python bench/episode_fingerprint.py --seeds 0-4 --out before.json
  PYTHONPATH=src python bench/episode_fingerprint.py --seeds 0-4 --out after.json
  PYTHONPATH=src python bench/episode_fingerprint.py --budget --cases proxy:0,hammer:3,physical:1,population:4 --out a.json
  python bench/episode_fingerprint.py --compare before.json after.json
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
import time

WALL = ("wall_time", "real_time_factor")


KINDS = {"proxy": {}, "hammer": {"tool": "hammer"}, "physical": {"hand": "physical"},
         "physical-hammer": {"hand": "physical", "tool": "hammer"},
         "population": {"hand": "physical", "receiver": "population"}}


def case_config(case: str, budget: bool):
    """The scenario config of ``case`` ("SEED" or "KIND:SEED", see the module docstring)."""
    from dataclasses import replace

    from robot_handover.eval.scenarios import default_config, with_seed

    kind, _, seed = case.rpartition(":")
    if (kind or "proxy") not in KINDS:
        raise SystemExit(f"unknown case kind {kind!r} in {case!r}; expected one of {sorted(KINDS)}")
    cfg = replace(with_seed(default_config("demo"), int(seed)), **KINDS[kind or "proxy"])
    if budget:
        cfg = replace(cfg, episode=replace(cfg.episode, compute_budget_s=(0.1, 0.5)))
    return cfg


def fingerprint(case: str, budget: bool = False) -> dict:
    import numpy as np

    from robot_handover.eval.scenarios import run_scenario

    cfg = case_config(case, budget)
    t0, c0 = time.perf_counter(), time.process_time()
    out = run_scenario(cfg, plots=False)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    tr = out.result.trace
    return {"success": out.record["success"], "failure": out.record["failure"],
            "metrics": {k: v for k, v in out.record["metrics"].items() if not any(w in k for w in WALL)},
            "trace_sha256": {k: hashlib.sha256(np.ascontiguousarray(v).tobytes()).hexdigest()
                             for k, v in sorted(tr.items()) if v.dtype != object},
            "trace_sum": {k: repr(float(np.sum(v))) for k, v in sorted(tr.items())
                          if v.dtype != object and v.dtype != bool},
            "wall_s": wall, "cpu_s": cpu, "sim_s": out.record["metrics"]["episode_sim_time_s"]}


def compare(a: dict, b: dict) -> int:
    bad = 0
    for seed in sorted(set(a) | set(b)):
        x, y = a.get(seed), b.get(seed)
        if x is None or y is None:
            print(f"seed {seed}: only in one file")
            bad += 1
            continue
        for key in ("success", "failure", "metrics", "trace_sum"):
            if key in x and key in y and x[key] != y[key]:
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
    p.add_argument("--cases", help="KIND:SEED,... (overrides --seeds; see the module docstring)")
    p.add_argument("--budget", action="store_true", help="charge compute at 0.1 s a frame, 0.5 s a plan")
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
    cases = args.cases.split(",") if args.cases else [str(v) for v in seeds]
    res = {}
    for case in cases:
        res[case] = fingerprint(case, args.budget)
        print(f"{case}: {res[case]['failure'] or 'success'} cpu {res[case]['cpu_s']:.1f} s", file=sys.stderr)
    with open(args.out, "w") as f:
        json.dump(res, f, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())

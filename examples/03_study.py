"""A small study: two release policies compared over a few seeds, as a table.

Shows: one configuration varied by part name and seed (``dataclasses.replace`` and
``with_seed``) and the metrics of each record: success, the cycle time (the carry's start
to the receiver holding the tool in the baseline preset, which waits for no gesture),
MERL (the receiver's maximum excess load, % of the weight) and 003's transfer time.

Run:  MUJOCO_GL=egl python examples/03_study.py [--seeds 0 1] [--releases threshold grip-force-compliant]
      (~15 s per episode)
"""

import argparse
from dataclasses import replace

import robot_handover as rh

ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1])
ap.add_argument("--releases", nargs="+", default=["threshold", "grip-force-compliant"])
args = ap.parse_args()

base = rh.apply_preset(rh.default_config("demo"), "baseline")
rows = []
for release in args.releases:
    for seed in args.seeds:
        rec = rh.run_scenario(rh.with_seed(replace(base, release=release), seed), plots=False).record
        rows.append((release, seed, "ok" if rec["success"] else rec["failure"], rec["metrics"]))

def num(m: dict, key: str, fmt: str) -> str:
    return "n/a" if m.get(key) is None else format(m[key], fmt)


print(f"| {'release':<22} | seed | outcome | cycle [s] | MERL [%] | transfer [s] |")
print(f"|{'-' * 24}|------|---------|-----------|----------|--------------|")
for release, seed, outcome, m in rows:
    print(f"| {release:<22} | {seed:>4} | {outcome:<7} | {num(m, 'cycle_time_s', '.2f'):>9} | "
          f"{num(m, 'merl_percent', '.1f'):>8} | {num(m, 'transfer_time_s', '.2f'):>12} |")
print(f"{sum(r[2] == 'ok' for r in rows)}/{len(rows)} handed over")

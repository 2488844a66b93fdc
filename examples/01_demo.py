"""The default handover through the public API: one seed of the whole chain.

Shows: ``default_config``, ``with_seed`` and ``run_scenario``; the record's success, the
cycle time (the receiver's open palm to the receiver holding the tool) and MERL (the
maximum excess load on the receiver, % of the tool's weight). The record (episode.json,
trace.npz, plots) goes to OUT_DIR, or to a new temporary folder.

Run:  MUJOCO_GL=egl python examples/01_demo.py [OUT_DIR] [--seed N]      (~20 s)
"""

import argparse
import tempfile

import robot_handover as rh

ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
ap.add_argument("out", nargs="?", default=None, help="record folder (default: a new temporary folder)")
ap.add_argument("--seed", type=int, default=0, help="draws the tool's pose and the receiver (default 0)")
args = ap.parse_args()

out = args.out or tempfile.mkdtemp(prefix="handover-demo-")
run = rh.run_scenario(rh.with_seed(rh.default_config("demo"), args.seed), out_dir=out)
rec, m = run.record, run.record["metrics"]


def num(key: str, fmt: str) -> str:
    return "n/a" if m.get(key) is None else format(m[key], fmt)


print(f"success: {rec['success']}" + ("" if rec["success"] else f" ({rec['failure']}: {rec['failure_detail']})"))
print(f"cycle time: {num('cycle_time_s', '.2f')} s")
print(f"MERL: {num('merl_percent', '.1f')} %")
print(f"record: {out}")
raise SystemExit(0 if rec["success"] else 1)

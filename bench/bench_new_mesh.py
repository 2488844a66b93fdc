"""Plan time on meshes the project has never seen: first and second plan of each
Workshop tool as a bare STL (labels removed, metres), median over the set.

Each plan runs in a fresh process (nothing in memory), after the imports and after the
robot's kinematic model is built (a fixed cost every plan pays, a library tool's too;
reported apart): the first plan of a mesh with an empty tool cache, the second with the
disk cache the first one wrote (``robot_handover.planning.tool_cache``). A library tool
is timed the same way as the baseline. The STL copies and the cache live in a temporary
folder, never in the repository or the user's cache.

    python bench/bench_new_mesh.py                      all tools of the data set
    python bench/bench_new_mesh.py --tools hammer pliers --strategy safe --json out.json
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

CHILD = r"""
import json, sys, time
from robot_handover.eval.plan_report import PlanRequest, _kinematics, plan_report
from robot_handover.planning.tool_prep import prepare_tool
t0 = time.perf_counter(); _kinematics(0.75); t_kin = time.perf_counter() - t0
spec, strategy, task = sys.argv[1], sys.argv[2], (sys.argv[3] or None)
t0 = time.perf_counter()
try:
    prepare_tool(spec)
    refused = ""
except ValueError as e:
    refused = str(e)
t_prep = time.perf_counter() - t0
t0 = time.perf_counter()
rep = plan_report(PlanRequest(tool=spec, task=task, strategy=strategy))
t_plan = time.perf_counter() - t0
print(json.dumps({"kinematics_s": t_kin, "prepare_s": t_prep, "plan_s": t_plan, "total_s": t_prep + t_plan,
                  "feasible": bool(rep["feasible"]), "reason": rep["reason"][:160], "refused": refused[:160]}))
"""


def _child(spec: str, strategy: str, task: str | None, env: dict) -> dict:
    out = subprocess.run([sys.executable, "-c", CHILD, spec, strategy, task or ""], env=env, capture_output=True,
                         text=True, check=False)
    if out.returncode != 0:
        raise RuntimeError(f"plan of {spec} failed:\n{out.stderr[-2000:]}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def _write_bare_stl(folder: Path, out: Path) -> Path:
    """The tool's mesh.ply (mm, face colours) as a bare STL in metres: no labels, no colours."""
    import numpy as np
    import trimesh

    m = trimesh.load(folder / "mesh.ply", process=False)
    bare = trimesh.Trimesh(np.asarray(m.vertices) * 1e-3, m.faces, process=False)
    path = out / f"{folder.name}.stl"
    bare.export(path)
    return path


def main(argv: list[str] | None = None) -> int:
    from robot_handover.tools.loaders import default_workshop_root, workshop_tool_names

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--root", type=Path, default=None, help="Workshop Tools folder (default: the project's)")
    ap.add_argument("--tools", nargs="*", default=None, help="tool folder names (default: all)")
    ap.add_argument("--strategy", default="safe", help="planning strategy of `handover plan` (default safe)")
    ap.add_argument("--task", default=None, help="the receiver's task (default none)")
    ap.add_argument("--baseline", default="screwdriver", help="library tool timed the same way")
    ap.add_argument("--json", type=Path, default=None, help="write the results here")
    args = ap.parse_args(argv)
    root = args.root or default_workshop_root()
    names = args.tools or workshop_tool_names(root)
    if not names:
        print(f"no Workshop tools under {root} (set $HANDOVER_WORKSHOP_TOOLS)", file=sys.stderr)
        return 2
    rows = []
    with tempfile.TemporaryDirectory(prefix="bench-new-mesh-") as tmp:
        tmp = Path(tmp)
        env = {**os.environ, "HANDOVER_CACHE_DIR": str(tmp / "cache")}
        env["PYTHONPATH"] = os.pathsep.join([str(Path(__file__).resolve().parents[1] / "src"), env.get("PYTHONPATH", "")])
        base = [_child(args.baseline, args.strategy, args.task, env) for _ in range(2)]
        print(f"baseline {args.baseline}: {base[1]['total_s']:.2f} s (kinematics {base[1]['kinematics_s']:.2f} s apart)",
              file=sys.stderr, flush=True)
        for i, name in enumerate(names):
            stl = _write_bare_stl(root / name, tmp)
            first = _child(str(stl), args.strategy, args.task, env)
            second = _child(str(stl), args.strategy, args.task, env)
            rows.append({"tool": name, "first": first, "second": second})
            print(f"[{i + 1}/{len(names)}] {name}: first {first['total_s']:.2f} s (prepare {first['prepare_s']:.2f}), "
                  f"second {second['total_s']:.2f} s (prepare {second['prepare_s']:.2f}); "
                  f"{'feasible' if first['feasible'] else 'infeasible: ' + (first['refused'] or first['reason'])[:90]}",
                  file=sys.stderr, flush=True)
    med = {k: statistics.median(r[k]["total_s"] for r in rows) for k in ("first", "second")}
    summary = {"strategy": args.strategy, "task": args.task, "baseline": {"tool": args.baseline, "second": base[1]},
               "median_first_s": med["first"], "median_second_s": med["second"],
               "median_first_prepare_s": statistics.median(r["first"]["prepare_s"] for r in rows),
               "median_second_prepare_s": statistics.median(r["second"]["prepare_s"] for r in rows),
               "median_kinematics_s": statistics.median(r["first"]["kinematics_s"] for r in rows), "rows": rows}
    print(f"median over {len(rows)} new meshes: first plan {med['first']:.2f} s, second {med['second']:.2f} s "
          f"(library tool {args.baseline}: {base[1]['total_s']:.2f} s); the robot model build, "
          f"{summary['median_kinematics_s']:.2f} s, is outside these times")
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        tmp_json = args.json.with_suffix(".tmp")
        tmp_json.write_text(json.dumps(summary, indent=2))
        os.replace(tmp_json, args.json)
    return 0


if __name__ == "__main__":
    sys.exit(main())

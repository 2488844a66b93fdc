"""Benchmark: latency of the perception of one 640 x 480 RGB-D frame, per stage.

Run: ``MUJOCO_GL=egl .venv/bin/python bench/bench_perception.py [--tools hammer knife ...]
[--frames 20] [--repeats 3] [--out bench/results/bench_perception.json]``

Frames are rendered first (the renderer and the depth sensor model are not timed);
then each frame is perceived ``--repeats`` times with
:func:`robot_handover.perception.registration.perceive_tool` against a processed
background, and the geometric affordance keypoints are detected on its cluster.
Reported per stage: median and 95th percentile [ms] over all calls —
"cloud" (valid depth, strided workspace cloud for the plane), "segmentation"
(RANSAC plane, height image, background subtraction, lifting the object pixels,
clustering), "registration" (hypotheses, ICP, gates), "total" (the three) and
"keypoints". Budget (issue 7): total ≤ 50 ms median. The load average is recorded,
since the machine is shared.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time
from pathlib import Path

import numpy as np

os.environ.setdefault("MUJOCO_GL", "egl")

from robot_handover.perception.keypoints import GeometricKeypointDetector  # noqa: E402
from robot_handover.perception.registration import perceive_tool  # noqa: E402
from robot_handover.perception.segmentation import prepare_background, segment_objects  # noqa: E402
from robot_handover.sim.perception_scenes import PerceptionScene, scene_perception_config  # noqa: E402
from robot_handover.tools.registry import get_tool  # noqa: E402

STAGES = ("cloud", "segmentation", "registration", "total", "keypoints")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--tools", nargs="+", default=["hammer", "knife", "screwdriver", "spatula", "wrench"])
    ap.add_argument("--frames", type=int, default=20, help="frames per tool")
    ap.add_argument("--repeats", type=int, default=3, help="perceptions per frame")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", type=Path, default=Path("bench/results/bench_perception.json"))
    args = ap.parse_args()
    cfg = scene_perception_config()  # the workspace box on the scene's table top
    detector = GeometricKeypointDetector()
    samples: dict[str, list[float]] = {k: [] for k in STAGES}
    per_tool = {}
    load0 = os.getloadavg()
    for k, name in enumerate(args.tools):
        tool = get_tool(name)
        rng = np.random.default_rng(args.seed * 100 + k)
        with PerceptionScene(tool) as scene:
            scene.set_tool_pose(None)
            background = prepare_background(scene.render(noise_seed=int(rng.integers(2**31))), cfg.cloud, cfg.segmentation)
            frames = []
            for i in range(args.frames):
                scene.set_tool_pose(scene.sample_tool_pose(rng))
                scene.set_lighting(rng)
                frames.append(scene.render(t=float(i), noise_seed=int(rng.integers(2**31))))
        perceive_tool(frames[0], tool, background, cfg)  # warm-up: model samples, caches
        tool_total = []
        for frame in frames:
            for _ in range(args.repeats):
                res = perceive_tool(frame, tool, background, cfg)
                for s in ("cloud", "segmentation", "registration", "total"):
                    if s in res.timings_s:
                        samples[s].append(res.timings_s[s] * 1e3)
                tool_total.append(res.timings_s["total"] * 1e3)
                seg = segment_objects(frame, background, cfg.cloud, cfg.segmentation)
                if seg.ok:
                    t0 = time.perf_counter()
                    detector.detect(seg.candidates[0], seg.plane_world, frame)
                    samples["keypoints"].append((time.perf_counter() - t0) * 1e3)
        per_tool[name] = float(np.median(tool_total))
        print(f"{name:24s} total median {per_tool[name]:6.1f} ms")
    summary = {
        s: {"median_ms": float(np.median(v)), "p95_ms": float(np.percentile(v, 95)), "n": len(v)}
        for s, v in samples.items() if v
    }
    print("stage          median [ms]   p95 [ms]")
    for s, v in summary.items():
        print(f"{s:14s} {v['median_ms']:10.1f} {v['p95_ms']:10.1f}")
    load1 = os.getloadavg()
    out = {
        "summary": summary, "per_tool_total_median_ms": per_tool, "budget_total_ms": 50.0,
        "load_average_before_after": [load0, load1], "cpu_count": os.cpu_count(),
        "platform": platform.platform(), "python": platform.python_version(), "args": {k: (str(v) if isinstance(v, Path) else v) for k, v in vars(args).items()},
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(out, indent=1))
    print(f"load average (1, 5, 15 min) before {tuple(round(x, 2) for x in load0)}, after {tuple(round(x, 2) for x in load1)}"
          f" on {os.cpu_count()} cores")
    print(f"written: {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""``handover study perception``: pose of known tools, quality gates, latency and handle keypoints."""

from __future__ import annotations

import time
from pathlib import Path

from robot_handover.cli.commands._inputs import positive_int, seed_value
from robot_handover.cli.commands._study_group import add_study_parser, run_registered
from robot_handover.errors import ConfigError

EXAMPLES = """examples:
  handover study perception                              every tool (procedural + Workshop Tools), 50 scenes each
  handover study perception --tools screwdriver knife    two tools
  handover study perception --scenes 10 --seed 3         a quick look, another seed
  handover study perception --no-background              table removal alone (no background frame)
  handover study perception --out runs/perception        where to write table.md, results.json, config.json, perception.png
                                                         (rerun it to resume)
"""


def register(subparsers) -> None:
    p = add_study_parser(
        subparsers,
        "perception",
        description=(
            "Renders random scenes of each tool on a table (stable pose, yaw, position, lighting, depth\n"
            "sensor noise), perceives the tool's pose (RANSAC table removal, background subtraction,\n"
            "Euclidean clustering, principal-axes + ICP registration with quality gates) and its handle\n"
            "keypoint from the cluster alone, and writes a table of pose error (median / p95, rotation modulo the\n"
            "tool's symmetry), gate false-accept rate, stage latencies and handle hit rates, a PNG and\n"
            "the resolved config. One row per tool in rows.jsonl, appended as it finishes; a rerun into\n"
            "the same --out resumes."
        ),
        epilog=EXAMPLES,
    )
    p.add_argument("--tools", nargs="+", default=[], metavar="TOOL", help="tool names (default: all)")
    p.add_argument("--scenes", type=positive_int, default=50, help="scenes per tool (default 50)")
    p.add_argument("--seed", type=seed_value, default=0, help="master seed")
    p.add_argument("--no-background", action="store_true", help="no background frame (table removal only)")
    p.add_argument("--out", type=Path, default=None, help="output folder (default runs/study_perception_<time>)")
    p.set_defaults(func=run)


def run(args) -> int:
    import os

    # Offscreen rendering; MuJoCo picks its GL backend when it is first imported.
    os.environ.setdefault("MUJOCO_GL", "egl")
    from robot_handover.eval.studies.perception_study import PerceptionStudyConfig

    if args.scenes < 1:
        raise ConfigError(f"--scenes must be >= 1, got {args.scenes}")
    cfg = PerceptionStudyConfig(
        tools=tuple(args.tools), scenes_per_tool=args.scenes, seed=args.seed, use_background=not args.no_background
    )
    out = args.out or Path("runs") / time.strftime("study_perception_%Y%m%d_%H%M%S")
    run_registered("perception", cfg, out)
    written = [n for n in ("table.md", "results.json", "rows.jsonl", "config.json", "perception.png",
                           "trial_failures.json") if (out / n).is_file()]
    print(f"written: {out}/{', '.join(written)}")
    return 0

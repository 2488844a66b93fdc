"""``handover benchmark``: run the benchmark's splits, write results and a report."""

from __future__ import annotations


import argparse
import json
import sys
from pathlib import Path

from robot_handover.errors import ConfigError

EPILOG = """examples:
  handover benchmark splits                                   the splits, versions and sizes
  handover benchmark run --split seen --subset 4 --out runs/bench-small
                                                              4 episodes of 'seen', default parts
  handover benchmark run --split all --parts alternatives --workers 2 --out runs/bench
                                                              every split, the default and one alternative per part
  handover benchmark run --split seen,behaviour --parts default,planner=typical --workers 2 --out runs/bench
  handover benchmark run --tools-dir ~/meshes --out runs/mine  any folder of .stl/.obj/.ply meshes ('novel-dir')
  handover benchmark run --split seen --address 10.0.0.5:6379 --out runs/bench
                                                              on a Ray cluster (pip install 'robot-handover[distributed]')
  handover benchmark report runs/bench-small                  static HTML report: runs/bench-small/report/index.html
  handover benchmark report runs/bench-small --check          ... and open it in headless Chromium

Running the same 'run' command again resumes an interrupted run (finished episodes are skipped).
"""


def register(sub) -> None:
    p = sub.add_parser("benchmark", help="the handover benchmark: named splits, a fixed protocol, a report",
                       description="Run named, versioned benchmark splits under the first-failure protocol "
                                   "(perception, plan, stability, reach, affordance, safety, transfer, time), "
                                   "locally or on Ray, and write a static HTML report.",
                       epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    bsub = p.add_subparsers(dest="bench_command", metavar="ACTION")
    s = bsub.add_parser("splits", help="list the splits and part configurations", epilog=EPILOG,
                        formatter_class=argparse.RawDescriptionHelpFormatter)
    s.set_defaults(func=_splits)
    r = bsub.add_parser("run", help="run (or resume) a benchmark", epilog=EPILOG,
                        formatter_class=argparse.RawDescriptionHelpFormatter)
    r.add_argument("--split", default=None,
                   help="comma list of splits or 'all' (default: seen, or none when --tools-dir is given)")
    r.add_argument("--tools-dir", type=Path, default=None, help="also run 'novel-dir': every mesh in this folder")
    r.add_argument("--parts", default="default",
                   help="comma list of part configurations, 'alternatives' or 'all' (default: default)")
    r.add_argument("--subset", type=int, default=None, help="only the first N episodes of each split (evenly spread)")
    r.add_argument("--workers", type=int, default=1, help="local worker processes (default 1: in this process)")
    r.add_argument("--address", default=None, help="Ray cluster address (host:port, ray://host:port or auto)")
    r.add_argument("--retries", type=int, default=2, help="reruns of an episode whose worker died (default 2)")
    r.add_argument("--out", type=Path, required=True, help="run folder (results.jsonl, run.json, episodes/)")
    r.add_argument("--report", action="store_true", help="write the HTML report when the run ends")
    r.add_argument("--no-progress", action="store_true", help="no progress bar")
    r.set_defaults(func=_run)
    rep = bsub.add_parser("report", help="write the static HTML report of a run", epilog=EPILOG,
                          formatter_class=argparse.RawDescriptionHelpFormatter)
    rep.add_argument("run_dir", type=Path, help="a benchmark run folder")
    rep.add_argument("--videos", type=int, default=6, help="episodes with a video (failures first; default 6)")
    rep.add_argument("--gallery", type=int, default=24, help="failures rendered in the gallery (default 24)")
    rep.add_argument("--rescore", action="store_true",
                     help="score the episodes again with the current protocol first (rewrites results.jsonl)")
    rep.add_argument("--check", action="store_true",
                     help="open the report in headless Chromium: images and videos resolve, no console errors")
    rep.set_defaults(func=_report)
    p.set_defaults(func=lambda a: (p.print_help(), 2)[1])


def _splits(args) -> int:
    from robot_handover.eval.benchmark import splits as S

    for name in S.SPLITS:
        try:
            sp = S.get_split(name)
            print(f"{sp.label:16s} {len(sp.specs):4d} episodes  {sp.description}")
        except FileNotFoundError as exc:
            print(f"{name:16s}    - unavailable: {exc}")
    print("\npart configurations:", ", ".join(S.PART_CONFIGS))
    print("alternatives:", ", ".join(S.ALTERNATIVES))
    return 0


def _run(args) -> int:
    from robot_handover.eval.benchmark import runner, splits as S

    split = args.split if args.split is not None else ("" if args.tools_dir is not None else "seen")
    chosen = S.splits_from_arg(split) if split else []
    if not chosen and args.tools_dir is None:
        raise ConfigError("no split to run: name one with --split (see 'handover benchmark splits') or give --tools-dir")
    if args.tools_dir is not None:
        chosen.append(S.with_inferred_parts(S.tools_dir_split(args.tools_dir), Path(args.out).resolve() / "tools"))
    configs = S.part_configs(args.parts)
    eps = S.episodes(chosen, configs, args.subset)
    if args.address is not None:
        runner.check_address(args.address)
    info = {"args": {"split": args.split, "tools_dir": None if args.tools_dir is None else str(args.tools_dir),
                     "parts": args.parts, "subset": args.subset},
            "splits": {sp.label: {"description": sp.description, "size": len(sp.specs)} for sp in chosen},
            "part_configs": [c.name for c in configs]}
    print(f"{len(eps)} episodes ({', '.join(sp.label for sp in chosen)} x {len(configs)} part configurations) "
          f"-> {args.out}", file=sys.stderr)
    try:
        rows = runner.run_benchmark(eps, args.out, workers=args.workers, address=args.address, run_info=info,
                                    progress=not args.no_progress, retries=args.retries)
    except ImportError as exc:
        raise ConfigError(str(exc)) from None
    ok = sum(bool(r["success"]) for r in rows)
    print(json.dumps({"episodes": len(rows), "of": len(eps), "success": ok,
                      "results": str(Path(args.out) / runner.RESULTS)}))
    if args.report:
        from robot_handover.eval.benchmark.report import write_report

        print(f"report: {write_report(args.out)}", file=sys.stderr)
    return 0 if len(rows) == len(eps) else 1


def _report(args) -> int:
    from robot_handover.eval.benchmark.report import write_report

    if args.rescore:
        from robot_handover.eval.benchmark.runner import rescore

        rescore(args.run_dir)
    index = write_report(args.run_dir, videos=args.videos, gallery=args.gallery)
    print(index)
    if not args.check:
        return 0
    from robot_handover.eval.benchmark.browser import check_pages

    pages = [index] + sorted((index.parent / "episodes").glob("*.html"))
    bad = [c for c in check_pages(pages) if not c.ok]
    for c in bad:
        print(f"{c.url}: loaded={c.loaded} broken images {c.broken_images} broken videos {c.broken_videos} "
              f"console errors {c.console_errors}", file=sys.stderr)
    print(f"checked {len(pages)} pages in headless Chromium: {len(pages) - len(bad)} ok", file=sys.stderr)
    return 1 if bad else 0

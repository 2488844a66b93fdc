"""A static HTML report of one benchmark run (``<run>/report/index.html``).

The index holds, per split, the success table (k/n, the rate with its 95 % Wilson
interval, the difference to the ``default`` parts with Newcombe's interval, a flag
below :data:`stats.SMALL_N` episodes), the first-failure breakdown, metrics as
medians with bootstrap intervals, two plots, a failure gallery (a render of the
moment each shown failure happened) and a link to every episode's page (its
checks, metrics, plots and, for the first ``videos`` episodes chosen, a video of
the close hand-off camera with the phase and time written on it). Everything is
relative paths inside ``report/`` and plain HTML/CSS: no script, no network.
"""

from __future__ import annotations

import html
import json
import sys
from collections import defaultdict
from pathlib import Path

import numpy as np

from robot_handover.eval.benchmark import stats
from robot_handover.eval.benchmark.protocol import CHECKS, ProtocolConfig
from robot_handover.eval.benchmark.runner import RESULTS, RUN_FILE, _safe_name, read_results

#: Metrics shown per split and part configuration: (key, label, scale, unit, successes only).
METRICS: tuple[tuple[str, str, float, str, bool], ...] = (
    ("release_time_s", "handover time (start to release)", 1.0, "s", True),
    ("episode_sim_time_s", "episode time", 1.0, "s", False),
    ("peak_wrist_force_n", "peak wrist force", 1.0, "N", False),
    ("min_robot_receiver_distance_m", "closest robot-receiver approach", 100.0, "cm", False),
    ("merl_percent", "MERL (003)", 1.0, "%", True),
    ("wall_s", "wall time per episode", 1.0, "s", False),
)

CSS = """
body{font-family:system-ui,sans-serif;margin:1.5em auto;max-width:1150px;color:#222;padding:0 1em}
table{border-collapse:collapse;margin:.6em 0 1.2em}td,th{border:1px solid #ccc;padding:3px 8px;text-align:right}
th{background:#f0f0f0}td.l,th.l{text-align:left}.small{color:#a55;font-size:90%}.ok{color:#186a18}.bad{color:#a01818}
.gallery{display:flex;flex-wrap:wrap;gap:10px}.gallery figure{margin:0;width:360px;font-size:85%}
.gallery img{width:360px;border:1px solid #999}code{background:#f4f4f4;padding:0 3px}img.plot{max-width:100%}
"""


def _page(title: str, body: str) -> str:
    return (f"<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>{html.escape(title)}</title>"
            f"<link rel=\"icon\" href=\"data:,\"><style>{CSS}</style></head><body>\n{body}\n</body></html>\n")


def _esc(v) -> str:
    return html.escape(str(v))


def _rate_cell(k: int, n: int) -> str:
    lo, hi = stats.wilson(k, n)
    flag = f' <span class="small">(small sample, n={n})</span>' if n < stats.SMALL_N else ""
    return f"{100 * k / n:.1f} % [{100 * lo:.1f}, {100 * hi:.1f}]{flag}"


def _groups(rows: list[dict]) -> dict[str, dict[str, list[dict]]]:
    """split label -> part configuration -> rows (in the run's order)."""
    g: dict[str, dict[str, list[dict]]] = defaultdict(lambda: defaultdict(list))
    for r in rows:
        g[f"{r['split']}@{r['split_version']}"][r["parts"]["name"]].append(r)
    return g


def _success_table(by_cfg: dict[str, list[dict]]) -> str:
    base = by_cfg.get("default")
    out = ["<table><tr><th class=l>parts</th><th>episodes</th><th>successes</th>"
           "<th>success [95 % Wilson]</th><th>vs default [95 % Newcombe]</th></tr>"]
    for name, rs in by_cfg.items():
        n, k = len(rs), sum(bool(r["success"]) for r in rs)
        diff = ""
        if base is not None and name != "default":
            kb, nb = sum(bool(r["success"]) for r in base), len(base)
            d, lo, hi = stats.newcombe_diff(k, n, kb, nb)
            diff = f"{100 * d:+.1f} pts [{100 * lo:+.1f}, {100 * hi:+.1f}]"
        out.append(f"<tr><td class=l>{_esc(name)}</td><td>{n}</td><td>{k}</td><td>{_rate_cell(k, n)}</td>"
                   f"<td>{diff}</td></tr>")
    return "\n".join(out) + "</table>"


def _failure_table(by_cfg: dict[str, list[dict]]) -> str:
    cols = list(CHECKS) + ["error"]
    out = ["<table><tr><th class=l>parts</th>" + "".join(f"<th>{c}</th>" for c in cols) + "<th>success</th></tr>"]
    for name, rs in by_cfg.items():
        counts = {c: sum(r["first_failure"] == c for r in rs) for c in cols}
        cells = "".join(f"<td>{counts[c] or ''}</td>" for c in cols)
        out.append(f"<tr><td class=l>{_esc(name)}</td>{cells}<td>{sum(bool(r['success']) for r in rs)}</td></tr>")
    return "\n".join(out) + "</table>"


def _metric_values(rs: list[dict], key: str, scale: float, success_only: bool) -> list[float]:
    vals = []
    for r in rs:
        if success_only and not r["success"]:
            continue
        v = r.get(key) if key == "wall_s" else r.get("metrics", {}).get(key)
        if isinstance(v, (int, float)) and np.isfinite(v):
            vals.append(float(v) * scale)
    return vals


def _metrics_table(by_cfg: dict[str, list[dict]]) -> str:
    out = ["<table><tr><th class=l>metric (median [95 % bootstrap])</th>"
           + "".join(f"<th>{_esc(n)}</th>" for n in by_cfg) + "</tr>"]
    for key, label, scale, unit, succ in METRICS:
        cells = []
        for rs in by_cfg.values():
            vals = _metric_values(rs, key, scale, succ)
            b = stats.bootstrap_median(vals)
            if b is None:
                cells.append(f'<td><span class="small">n={len(vals)}: too few</span></td>')
            else:
                cells.append(f"<td>{b[0]:.2f} [{b[1]:.2f}, {b[2]:.2f}] {unit} <span class=small>n={len(vals)}</span></td>")
        note = " (successes)" if succ else ""
        out.append(f"<tr><td class=l>{_esc(label)}{note}</td>{''.join(cells)}</tr>")
    return "\n".join(out) + "</table>"


def _protocol_table() -> str:
    c = ProtocolConfig()
    limits = {"perception": f"{c.perception_max_m * 1000:.0f} mm, {c.perception_max_deg:.0f} deg",
              "plan": "feasible plan, trackable motion",
              "stability": f"{c.stability_max_m * 1000:.0f} mm, {c.stability_max_deg:.0f} deg in the grasp",
              "reach": f"handle within {c.reach_max_m:.2f} m of the resting palm",
              "affordance": "no robot contact on the handle at the handover",
              "safety": f"no robot-receiver contact; hazard not within {c.hazard_cone_deg:.0f} deg of the palm "
                        f"closer than {c.hazard_near_m:.2f} m",
              "transfer": "no drop, no release before the receiver's hand closed",
              "time": f"no phase timeout, release within {c.time_limit_s:.0f} s"}
    rows = "".join(f"<tr><td>{i + 1}</td><td class=l>{n}</td><td class=l>{_esc(limits[n])}</td></tr>"
                   for i, n in enumerate(CHECKS))
    return ("<table><tr><th>#</th><th class=l>check</th><th class=l>passes when</th></tr>" + rows + "</table>"
            "<p>Sources of every threshold: <code>robot_handover.eval.benchmark.protocol.ProtocolConfig</code>.</p>")


def _plot_success(groups, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    labels, rates, err_lo, err_hi = [], [], [], []
    for split, by_cfg in groups.items():
        for name, rs in by_cfg.items():
            n, k = len(rs), sum(bool(r["success"]) for r in rs)
            lo, hi = stats.wilson(k, n)
            labels.append(f"{split}\n{name} (n={n})")
            rates.append(100 * k / n)
            err_lo.append(100 * (k / n - lo))
            err_hi.append(100 * (hi - k / n))
    fig, ax = plt.subplots(figsize=(8, 0.45 * len(labels) + 1.2), layout="constrained")
    y = np.arange(len(labels))
    ax.barh(y, rates, xerr=[err_lo, err_hi], color="tab:blue", alpha=0.75, capsize=3)
    ax.set_yticks(y, labels, fontsize=7)
    ax.invert_yaxis()
    ax.set_xlim(0, 100)
    ax.set_xlabel("success [%] (bars: 95 % Wilson interval)")
    ax.set_title("Success per split and part configuration", fontsize=10)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _plot_failures(groups, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cols = ["success"] + list(CHECKS) + ["error"]
    labels, table = [], []
    for split, by_cfg in groups.items():
        for name, rs in by_cfg.items():
            labels.append(f"{split}\n{name}")
            n = len(rs)
            table.append([100 * sum((r["first_failure"] or "success") == c for r in rs) / n for c in cols])
    table = np.asarray(table)
    fig, ax = plt.subplots(figsize=(8, 0.45 * len(labels) + 1.8), layout="constrained")
    left = np.zeros(len(labels))
    # Success green; the checks take the other tab10 colours (no second green).
    colors = ["#3a923a"] + [plt.cm.tab10(i) for i in (1, 3, 4, 5, 6, 7, 8, 9)][: len(CHECKS)] + ["#000000"]
    for j, c in enumerate(cols):
        if table[:, j].any():
            ax.barh(np.arange(len(labels)), table[:, j], left=left, color=colors[j], label=c)
        left += table[:, j]
    ax.set_yticks(np.arange(len(labels)), labels, fontsize=7)
    ax.invert_yaxis()
    ax.set_xlim(0, 100)
    ax.set_xlabel("share of episodes [%]")
    ax.set_title("Outcome: success or the first failing check", fontsize=10)
    fig.legend(loc="outside lower center", ncol=6, fontsize=7, frameon=False)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _episode_plots(run_dir: Path, row: dict, out_dir: Path) -> list[str]:
    """The episode's phase/distance/wrist-force plots from its trace (names in out_dir)."""
    from types import SimpleNamespace

    from robot_handover.eval.plots import plot_episode

    if not row.get("record_dir"):
        return []
    rec_dir = run_dir / row["record_dir"]
    names = ["phases.png", "distance.png", "wrist_force.png"]
    trace_file = rec_dir / "trace.npz"
    if trace_file.is_file() and all((out_dir / n).is_file() and (out_dir / n).stat().st_mtime >= trace_file.stat().st_mtime
                                    for n in names):
        return names  # drawn by an earlier report from the same trace
    try:
        rec = json.loads((rec_dir / "episode.json").read_text())
        trace = dict(np.load(rec_dir / "trace.npz"))
    except (OSError, ValueError):
        return []
    if "t" not in trace or len(trace["t"]) < 2:
        return []
    out_dir.mkdir(parents=True, exist_ok=True)
    res = SimpleNamespace(success=rec["success"], failure=rec["failure"], phases=rec["phases"], metrics=rec["metrics"])
    return [p.name for p in plot_episode(trace, res, out_dir)]


def _episode_page(run_dir: Path, rep: Path, row: dict, video: str | None, still: str | None) -> str:
    """Write the episode's page; returns its path relative to ``rep``."""
    safe = _safe_name(row["episode_id"])
    plots = _episode_plots(run_dir, row, rep / "episodes" / safe)
    status = '<span class="ok">success</span>' if row["success"] else \
        f'<span class="bad">first failing check: {_esc(row["first_failure"])}</span>'
    body = [f"<p><a href=\"../index.html\">&larr; report</a></p><h1>{_esc(row['episode_id'])}</h1><p>{status}"]
    if row.get("failure"):
        body.append(f" &mdash; episode ended <code>{_esc(row['failure'])}</code>: {_esc(row.get('failure_detail', ''))}")
    if row.get("error"):
        body.append(f" &mdash; error: <code>{_esc(row['error'])}</code>")
    body.append("</p>")
    if video:
        body.append(f'<h2>Video (close hand-off camera)</h2><video controls muted preload="auto" width="480" '
                    f'src="../{video}"></video>')
    elif still:
        body.append(f'<h2>Moment of failure</h2><img src="../{still}" alt="moment of failure">')
    body.append("<h2>Checks</h2><table><tr><th class=l>check</th><th>passed</th><th>value</th><th>threshold</th>"
                "<th>t [s]</th><th class=l>detail</th></tr>")
    for c in row.get("checks", []):
        p = {True: "yes", False: '<span class="bad">NO</span>', None: "not run"}[c["passed"]]
        fmt = lambda v: "" if v is None else f"{v:.4g}"  # noqa: E731
        body.append(f"<tr><td class=l>{c['name']}</td><td>{p}</td><td>{fmt(c['value'])}</td><td>{fmt(c['threshold'])}</td>"
                    f"<td>{fmt(c['t_s'])}</td><td class=l>{_esc(c['detail'])}</td></tr>")
    body.append("</table>")
    for name in plots:
        body.append(f'<img class="plot" src="{safe}/{name}" alt="{name}">')
    body.append("<h2>Metrics</h2><table>")
    for k, v in sorted(row.get("metrics", {}).items()):
        body.append(f"<tr><td class=l>{_esc(k)}</td><td>{_esc(round(v, 5) if isinstance(v, float) else v)}</td></tr>")
    body.append("</table><h2>Resolved configuration</h2><pre>"
                + _esc(json.dumps({"parts": row["parts"], "spec": row["spec"], "scenario": row["scenario"]}, indent=1))
                + "</pre>")
    path = rep / "episodes" / f"{safe}.html"
    path.write_text(_page(row["episode_id"], "\n".join(body)))
    return f"episodes/{safe}.html"


def _pick(rows: list[dict], count: int) -> list[dict]:
    """Up to ``count`` rows: one failure per first-failure kind first, then one per (split,
    part configuration, kind), then further failures, then successes (all in run order)."""
    fails = [r for r in rows if not r["success"]]
    first_kind, seen = [], set()
    for key in (lambda r: r["first_failure"], lambda r: (r["split"], r["parts"]["name"], r["first_failure"])):
        for r in fails:
            if key(r) not in seen and r not in first_kind:
                seen.add(key(r))
                first_kind.append(r)
    rest = [r for r in fails if r not in first_kind] + [r for r in rows if r["success"]]
    return (first_kind + rest)[:count]


def _render(rows: list[dict], rep: Path, videos: int, gallery: int) -> dict[str, dict]:
    """Stills (failures) and videos by episode id: {'still': relpath|None, 'video': relpath|None}."""
    from robot_handover.eval.benchmark.media import render_episode

    # Only episodes that moved get a video (one that failed while planning has no motion).
    moving = [r for r in rows if r["phases"] and r["phases"][-1]["end_s"] > 0.1]
    with_video = {r["episode_id"] for r in _pick(moving, videos)} if videos > 0 else set()
    with_still = {r["episode_id"] for r in _pick([r for r in rows if not r["success"]], gallery)}
    out: dict[str, dict] = {}
    todo = [r for r in rows if r["episode_id"] in with_video | with_still]
    for i, r in enumerate(todo):
        safe = _safe_name(r["episode_id"])
        still = rep / "media" / f"{safe}.png" if r["episode_id"] in with_still else None
        video = rep / "media" / f"{safe}.webm" if r["episode_id"] in with_video else None
        t_fail = r.get("failure_t_s")
        if t_fail is None and r["phases"]:
            t_fail = r["phases"][-1]["end_s"]
        # The hook runs after each tick and a failing tick ends the episode before its
        # hook: draw the tick before.
        t_still = None if t_fail is None else max(0.0, t_fail - 0.004)
        print(f"render {i + 1}/{len(todo)}: {r['episode_id']}", file=sys.stderr, flush=True)
        try:
            res = render_episode(r, still, video, t_still)
        except Exception as exc:  # noqa: BLE001 - a render that fails leaves the page without it
            print(f"  render failed: {type(exc).__name__}: {exc}", file=sys.stderr)
            continue
        out[r["episode_id"]] = {"still": None if res.still is None else f"media/{res.still.name}",
                                "video": None if res.video is None else f"media/{res.video.name}",
                                "reproduced": res.reproduced}
    return out


def write_report(run_dir: Path, videos: int = 6, gallery: int = 24, episode_pages: bool = True) -> Path:
    """Write ``run_dir/report/index.html`` (and its images, videos, episode pages).

    Raises:
        FileNotFoundError: ``run_dir`` holds no results.
    """
    run_dir = Path(run_dir)
    rows = read_results(run_dir / RESULTS)
    if not rows:
        raise FileNotFoundError(f"no benchmark results in {run_dir / RESULTS}")
    info = json.loads((run_dir / RUN_FILE).read_text()) if (run_dir / RUN_FILE).is_file() else {}
    rep = run_dir / "report"
    (rep / "episodes").mkdir(parents=True, exist_ok=True)
    (rep / "media").mkdir(parents=True, exist_ok=True)
    groups = _groups(rows)
    _plot_success(groups, rep / "success.png")
    _plot_failures(groups, rep / "failures.png")
    media = _render(rows, rep, videos, gallery)
    planned = len(info.get("episodes", rows))
    args = info.get("args", {})
    body = [f"<h1>Handover benchmark: {_esc(run_dir.name)}</h1>",
            f"<p>{len(rows)} of {planned} planned episodes finished. Splits: "
            + ", ".join(f"<code>{_esc(s)}</code>" for s in groups) + ". Part configurations: "
            + ", ".join(f"<code>{_esc(c)}</code>" for c in info.get("part_configs", [])) + ".</p>"]
    if args.get("subset"):
        body.append(f'<p class="small">A subset run: the first {args["subset"]} episodes of each split (evenly '
                    "spread); the numbers are not those of the full splits.</p>")
    body.append("<h2>Protocol</h2>" + _protocol_table())
    body.append('<h2>Results</h2><img class="plot" src="success.png" alt="success per split">'
                '<img class="plot" src="failures.png" alt="first-failure breakdown">')
    for split, by_cfg in groups.items():
        body.append(f"<h3>{_esc(split)}</h3>{_success_table(by_cfg)}<h4>First failing check</h4>"
                    f"{_failure_table(by_cfg)}<h4>Metrics</h4>{_metrics_table(by_cfg)}")
    pages = {}
    for r in rows:
        m = media.get(r["episode_id"], {})
        pages[r["episode_id"]] = _episode_page(run_dir, rep, r, m.get("video"), m.get("still")) if episode_pages else None
    body.append("<h2>Failure gallery</h2><div class=gallery>")
    for r in rows:
        m = media.get(r["episode_id"], {})
        if m.get("still"):
            rep_note = "" if m.get("reproduced") is not False else " (re-run ended differently!)"
            link = pages.get(r["episode_id"]) or m["still"]
            body.append(f'<figure><a href="{link}"><img src="{m["still"]}" alt="failure {_esc(r["episode_id"])}"></a>'
                        f"<figcaption><b>{_esc(r['first_failure'])}</b> at t = {r.get('failure_t_s') or 0:.2f} s: "
                        f"{_esc(_first_detail(r))}{rep_note}<br>{_esc(r['episode_id'])}</figcaption></figure>")
    body.append("</div><h2>Episodes</h2><table><tr><th class=l>episode</th><th class=l>outcome</th><th>video</th></tr>")
    for r in rows:
        name = _esc(r["episode_id"])
        link = f'<a href="{pages[r["episode_id"]]}">{name}</a>' if pages.get(r["episode_id"]) else name
        outcome = "success" if r["success"] else r["first_failure"]
        vid = "yes" if media.get(r["episode_id"], {}).get("video") else ""
        body.append(f"<tr><td class=l>{link}</td><td class=l>{_esc(outcome)}</td><td>{vid}</td></tr>")
    body.append("</table>")
    index = rep / "index.html"
    index.write_text(_page(f"benchmark {run_dir.name}", "\n".join(body)))
    return index


def _first_detail(row: dict) -> str:
    for c in row.get("checks", []):
        if c["name"] == row.get("first_failure"):
            return c.get("detail", "")
    return row.get("error") or ""

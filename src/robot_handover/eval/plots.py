"""PNG plots of one episode: phases, robot-receiver distance, wrist force.

Every plot colours a phase the same way (:func:`phase_color`, one tab10 colour per
entry of ``PHASES``), names the phases in a legend, keeps the whole data range in
view (the wrist force's single-tick peaks included, the largest one annotated) and
labels each reference line.
"""

from __future__ import annotations

import textwrap
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.patches import Patch  # noqa: E402

from robot_handover.episode.runner import PHASES, EpisodeResult  # noqa: E402

DPI = 110


def phase_color(name: str) -> tuple[float, float, float, float]:
    """The colour of phase ``name`` in every plot: tab10 entry ``PHASES.index(name)``."""
    return plt.cm.tab10(PHASES.index(name) % 10)


def _phase_bands(ax, result: EpisodeResult) -> list[Patch]:
    """Shade each phase of ``result``; returns legend handles for the phases shown."""
    handles, seen = [], set()
    for p in result.phases:
        c = phase_color(p["name"])
        ax.axvspan(p["start_s"], p["end_s"], color=c, alpha=0.15, lw=0)
        if p["name"] not in seen:
            seen.add(p["name"])
            handles.append(Patch(color=c, alpha=0.35, label=p["name"]))
    return handles


def _events(ax, result: EpisodeResult) -> None:
    """Labelled vertical lines at the release and at a failure."""
    rel = result.metrics.get("release_time_s")
    if rel is not None:
        ax.axvline(rel, color="tab:green", ls=":", lw=1.2, label=f"release ({rel:.2f} s)")
    if not result.success and result.phases:
        t = result.phases[-1]["end_s"]
        ax.axvline(t, color="tab:red", ls="-.", lw=1.2, label=f"failure ({t:.2f} s)")


def _title(ax, text: str, width: int = 70) -> None:
    ax.set_title("\n".join(textwrap.wrap(text, width)), fontsize=10)


def _finish(fig, ax, bands: list[Patch], path: Path) -> Path:
    """Data legend inside the axes, phase legend below them; layout that fits the titles."""
    ax.legend(loc="upper right", fontsize=7, framealpha=0.85)
    if bands:
        fig.legend(handles=bands, loc="lower center", ncol=min(len(bands), 9), fontsize=7, frameon=False,
                   title="phases", title_fontsize=7)
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return path


def plot_episode(trace: dict[str, np.ndarray], result: EpisodeResult, out_dir: Path) -> list[Path]:
    """Write ``phases.png``, ``distance.png`` and ``wrist_force.png``; returns their paths."""
    out_dir = Path(out_dir)
    return [_plot_phases(result, out_dir / "phases.png"), _plot_distance(trace, result, out_dir / "distance.png"),
            _plot_wrist_force(trace, result, out_dir / "wrist_force.png")]


def _plot_phases(result: EpisodeResult, path: Path) -> Path:
    fig, ax = plt.subplots(figsize=(8, 2.8), layout="constrained")
    for p in result.phases:
        ax.barh(PHASES.index(p["name"]), p["end_s"] - p["start_s"], left=p["start_s"], color=phase_color(p["name"]))
    ax.set_yticks(range(len(PHASES)), PHASES)
    ax.invert_yaxis()
    ax.set_xlabel("time [s]")
    status = "success" if result.success else f"failure: {result.failure}"
    _title(ax, f"Episode phases ({status})")
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return path


def _plot_distance(trace: dict[str, np.ndarray], result: EpisodeResult, path: Path) -> Path:
    fig, ax = plt.subplots(figsize=(8, 3.6), layout="constrained")
    fig.get_layout_engine().set(rect=(0, 0.12, 1, 0.88))
    bands = _phase_bands(ax, result)
    t = trace["t"]
    if "palm_pos" in trace and "tcp_pos" in trace:
        ax.plot(t, np.linalg.norm(trace["palm_pos"] - trace["tcp_pos"], axis=1), label="palm centre - TCP [m]")
    if "truth_robot_receiver_distance_m" in trace:
        d = np.asarray(trace["truth_robot_receiver_distance_m"], float)
        ax.plot(t, np.where(np.isfinite(d), d, np.nan), label="closest robot geom - receiver [m] (searched up to 0.5 m)")
    ax.axhline(0.0, color="k", lw=0.8, ls="--", label="contact (0 m)")
    _events(ax, result)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("distance [m]")
    _title(ax, "Robot-receiver distance")
    return _finish(fig, ax, bands, path)


def _plot_wrist_force(trace: dict[str, np.ndarray], result: EpisodeResult, path: Path) -> Path:
    fig, ax = plt.subplots(figsize=(8, 3.6), layout="constrained")
    fig.get_layout_engine().set(rect=(0, 0.12, 1, 0.88))
    bands = _phase_bands(ax, result)
    t = trace["t"]
    series = []
    if "added_force_z" in trace:
        f = -np.asarray(trace["added_force_z"], float)
        ax.plot(t, f, label="load seen at the wrist (down +) [N]")
        series.append(f)
    if "truth_receiver_load_z_n" in trace:
        f = np.asarray(trace["truth_receiver_load_z_n"], float)
        ax.plot(t, f, label="receiver's lift on the tool (up +) [N]", alpha=0.8)
        series.append(f)
    w = result.metrics.get("tool_weight_n")
    if w:
        ax.axhline(w, color="k", ls="--", lw=0.8, label=f"tool weight {w:.2f} N")
    _events(ax, result)
    lo, hi = -1.0, 2.5 * (w or 1.0) + 1.0
    if series:
        allv = np.concatenate([s[np.isfinite(s)] for s in series])
        if allv.size:
            lo, hi = min(lo, float(allv.min())), max(hi, float(allv.max()))
            k = int(np.argmax(np.abs(allv)))
            peak = float(allv[k])
            if abs(peak) > 2.5 * (w or 1.0) + 1.0:
                tk = float(np.concatenate([t[np.isfinite(s)] for s in series])[k])
                ax.annotate(f"peak {peak:.1f} N at {tk:.2f} s", (tk, peak), fontsize=7, xytext=(8, -4),
                            textcoords="offset points", va="top" if peak > 0 else "bottom")
    pad = 0.06 * (hi - lo)
    ax.set_ylim(lo - pad, hi + pad)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("force [N]")
    _title(ax, "Wrist force (gripper weight tared)")
    return _finish(fig, ax, bands, path)

"""PNG plots of one episode: phases, robot-receiver distance, wrist force."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from robot_handover.episode.runner import PHASES, EpisodeResult  # noqa: E402


def _phase_bands(ax, result: EpisodeResult) -> None:
    colors = plt.cm.tab10(np.linspace(0, 1, len(PHASES)))
    for p in result.phases:
        i = PHASES.index(p["name"])
        ax.axvspan(p["start_s"], p["end_s"], color=colors[i], alpha=0.12, lw=0)


def plot_episode(trace: dict[str, np.ndarray], result: EpisodeResult, out_dir: Path) -> list[Path]:
    """Write ``phases.png``, ``distance.png`` and ``wrist_force.png``; returns their paths."""
    out = []
    t = trace["t"]
    # Phases.
    fig, ax = plt.subplots(figsize=(8, 2.6))
    for p in result.phases:
        i = PHASES.index(p["name"])
        ax.barh(i, p["end_s"] - p["start_s"], left=p["start_s"], color=plt.cm.tab10(i / len(PHASES)))
    ax.set_yticks(range(len(PHASES)), PHASES)
    ax.invert_yaxis()
    ax.set_xlabel("time [s]")
    title = "success" if result.success else f"failure: {result.failure}"
    ax.set_title(f"Episode phases ({title})")
    fig.tight_layout()
    out.append(out_dir / "phases.png")
    fig.savefig(out[-1], dpi=110)
    plt.close(fig)
    # Distance.
    fig, ax = plt.subplots(figsize=(8, 3.2))
    _phase_bands(ax, result)
    if "palm_pos" in trace and "tcp_pos" in trace:
        d = np.linalg.norm(trace["palm_pos"] - trace["tcp_pos"], axis=1)
        ax.plot(t, d, label="palm centre - TCP [m]")
    if "truth_robot_receiver_distance_m" in trace:
        ax.plot(t, trace["truth_robot_receiver_distance_m"], label="closest robot geom - receiver [m]")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("distance [m]")
    ax.legend(loc="upper right", fontsize=8)
    ax.set_title("Robot-receiver distance")
    fig.tight_layout()
    out.append(out_dir / "distance.png")
    fig.savefig(out[-1], dpi=110)
    plt.close(fig)
    # Wrist force.
    fig, ax = plt.subplots(figsize=(8, 3.2))
    _phase_bands(ax, result)
    if "added_force_z" in trace:
        ax.plot(t, -trace["added_force_z"], label="load seen at the wrist (down +) [N]")
    if "truth_receiver_load_z_n" in trace:
        ax.plot(t, trace["truth_receiver_load_z_n"], label="receiver's lift on the tool (up +) [N]", alpha=0.8)
    w = result.metrics.get("tool_weight_n")
    if w:
        ax.axhline(w, color="k", ls="--", lw=0.8, label=f"tool weight {w:.2f} N")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("force [N]")
    lo = min(-1.0, -1.5 * (w or 1.0))
    ax.set_ylim(lo, 2.5 * (w or 1.0) + 1.0)
    ax.legend(loc="upper right", fontsize=8)
    ax.set_title("Wrist force (gripper weight tared)")
    fig.tight_layout()
    out.append(out_dir / "wrist_force.png")
    fig.savefig(out[-1], dpi=110)
    plt.close(fig)
    return out

"""The presented tool seen from the receiver, one panel per matrix cell and strategy
(the counterpart of paper 000's Fig. 4).

Each panel draws the tool's parts in the orientation measured in the cell at the end of
the transport (``present_quat`` of the study's rows, the first successful seed of the
cell, else the first seed), projected orthographically onto the receiver's view plane:
the receiver stands on the +y side of the table and looks toward -y, so the panel's
right is world -x and its up is world +z. The handle is drawn blue, a hazardous part
red, other functional parts orange, the rest grey; the title gives the median in-hand
adjustment of the cell. Faces are painted far to near (painter's algorithm, shaded by
their normal's angle to the view), which is exact enough for these convex parts.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from robot_handover.geometry import quat_to_R

Array = NDArray[np.float64]

#: Receiver's view: panel right = world -x, panel up = world +z, looking along -y.
R_VIEW_WORLD = np.array([[-1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, 1.0, 0.0]])

_COLOURS = {"handle": (0.20, 0.40, 0.85), "hazard": (0.85, 0.20, 0.20), "functional": (0.95, 0.60, 0.15),
            "other": (0.60, 0.60, 0.60)}


def _part_colour(part) -> tuple[float, float, float]:
    if part.role == "handle":
        return _COLOURS["handle"]
    if part.hazardous:
        return _COLOURS["hazard"]
    return _COLOURS["functional"] if part.role == "functional" else _COLOURS["other"]


def draw_tool(ax, tool, R_world_tool: Array, max_faces_per_part: int = 400) -> None:
    """Paint ``tool`` at orientation ``R_world_tool`` (3, 3) onto matplotlib axes ``ax``
    as seen from the receiver (centred at the tool's bounding-box centre)."""
    from matplotlib.collections import PolyCollection

    R = R_VIEW_WORLD @ np.asarray(R_world_tool, float)
    V_all = np.concatenate([np.asarray(p.mesh.vertices) for p in tool.parts])
    c = 0.5 * (V_all.min(axis=0) + V_all.max(axis=0))
    polys, cols, depth = [], [], []
    for part in tool.parts:
        mesh = part.mesh.convex_hull if len(part.mesh.faces) > max_faces_per_part else part.mesh
        V = (np.asarray(mesh.vertices) - c) @ R.T
        F = np.asarray(mesh.faces)
        N = np.asarray(mesh.face_normals) @ R.T
        base = np.array(_part_colour(part))
        for f, n in zip(F, N):
            tri = V[f]
            polys.append(tri[:, :2])
            shade = 0.45 + 0.55 * abs(float(n[2]))
            cols.append(tuple(np.clip(base * shade, 0, 1)))
            depth.append(float(tri[:, 2].mean()))
    order = np.argsort(depth)  # view z = world y points toward the receiver: far (small z) first
    ax.add_collection(PolyCollection([polys[i] for i in order], facecolors=[cols[i] for i in order],
                                     edgecolors="none"))
    # One scale per tool (its longest extent), whatever way it points.
    r = 0.55 * float(np.max(V_all.max(axis=0) - V_all.min(axis=0)))
    ax.set_xlim(-r, r)
    ax.set_ylim(-r, r)
    ax.set_aspect("equal")
    ax.set_xticks([])
    ax.set_yticks([])


def presented_panels(rows: list[dict], out_png: Path, strategies: tuple[str, ...] | None = None) -> Path | None:
    """Write the panel figure for the study ``rows`` to ``out_png``; None when no row has a
    measured presentation."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from robot_handover.tools.registry import get_tool

    cells = list(dict.fromkeys(r["cell"] for r in rows))
    strats = list(strategies or dict.fromkeys(r["strategy"] for r in rows))
    if not any(r.get("present_quat") for r in rows):
        return None
    fig, axes = plt.subplots(len(cells), len(strats), figsize=(1.9 * len(strats), 1.9 * len(cells)), squeeze=False)
    tools: dict = {}
    for i, cell in enumerate(cells):
        for j, st in enumerate(strats):
            ax = axes[i][j]
            group = [r for r in rows if r["cell"] == cell and r["strategy"] == st]
            pick = next((r for r in group if r.get("success") and r.get("present_quat")), None) or \
                next((r for r in group if r.get("present_quat")), None)
            if i == 0:
                ax.set_title(st, fontsize=9)
            if j == 0:
                ax.set_ylabel(cell, fontsize=6)
            if pick is None:
                ax.text(0.5, 0.5, "not presented", ha="center", va="center", fontsize=7, transform=ax.transAxes)
                ax.set_xticks([])
                ax.set_yticks([])
                continue
            name = pick["tool"]
            if name not in tools:
                tools[name] = get_tool(name)
            draw_tool(ax, tools[name], quat_to_R(np.asarray(pick["present_quat"], float)))
            vals = [r["in_hand_deg"] for r in group if np.isfinite(r.get("in_hand_deg", np.nan))]
            ok = sum(bool(r.get("success")) for r in group)
            txt = f"{np.median(vals):.0f} deg" if vals else "-"
            ax.text(0.02, 0.02, f"{txt}, {ok}/{len(group)}", fontsize=6, transform=ax.transAxes)
    fig.suptitle("presented tool seen from the receiver (blue handle, red hazard); in-hand median, successes",
                 fontsize=8)
    fig.tight_layout(rect=(0, 0, 1, 0.985))
    out_png = Path(out_png)
    fig.savefig(out_png, dpi=110)
    plt.close(fig)
    return out_png


__all__ = ["draw_tool", "presented_panels", "R_VIEW_WORLD"]

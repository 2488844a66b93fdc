"""Renders for the benchmark report: the moment of a failure and episode videos.

An episode is deterministic given its resolved configuration, so a render is made
by running the episode again (``eval.scenarios.run_scenario``) with a frame hook
that draws the close hand-off camera (``sim.scene.CLOSE_CAMERA``) with the phase
and the time written on the frame. The re-run's outcome is compared with the
recorded one and a mismatch is reported with the render.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

SIZE = (480, 360)
INSET = (160, 120)
FPS = 15


class _Stop(Exception):
    """Ends a re-run once everything needed is rendered."""


@dataclass
class RenderResult:
    """What a re-run produced: the failure frame (PNG path), the video, and whether the
    re-run ended like the recorded episode."""

    still: Path | None
    video: Path | None
    reproduced: bool | None


def _overlay(frame: np.ndarray, lines: list[str]) -> np.ndarray:
    """``frame`` (H, W, 3) uint8 with ``lines`` of text on a dark band at the top."""
    from PIL import Image, ImageDraw, ImageFont

    img = Image.fromarray(frame)
    draw = ImageDraw.Draw(img)
    try:
        font = ImageFont.load_default(size=14)
    except TypeError:  # Pillow < 10.1
        font = ImageFont.load_default()
    h = 6 + 18 * len(lines)
    draw.rectangle([0, 0, img.width, h], fill=(0, 0, 0))
    for i, text in enumerate(lines):
        draw.text((6, 4 + 18 * i), text, fill=(255, 255, 255), font=font)
    return np.asarray(img)


def _frame(cell, lines: list[str]) -> np.ndarray:
    """The close hand-off view with the overview camera inset in the lower-right corner
    (where the grasp on the table happens, outside the close view) and ``lines`` on top."""
    from robot_handover.sim.scene import CLOSE_CAMERA, VIDEO_CAMERA

    frame = cell.render(camera=CLOSE_CAMERA, size=SIZE).copy()
    w, h = INSET
    inset = cell.render(camera=VIDEO_CAMERA, size=INSET)
    frame[-h - 4:, -w - 4:] = 255
    frame[-h - 2:-2, -w - 2:-2] = inset
    return _overlay(frame, lines)


def render_episode(row: dict, still: Path | None, video: Path | None, t_still: float | None) -> RenderResult:
    """Re-run the episode of result ``row``; write the frame at ``t_still`` [s] to
    ``still`` (PNG) and the whole episode to ``video`` (WebM, VP8), either may be None.

    The re-run stops at ``t_still`` when no video is asked for.
    """
    import imageio.v2 as imageio

    from robot_handover.eval.scenarios import ScenarioConfig, config_from_dict, run_scenario

    cfg = config_from_dict(ScenarioConfig, row["scenario"])
    writer = None
    if video is not None:
        video.parent.mkdir(parents=True, exist_ok=True)
        writer = imageio.get_writer(str(video), fps=FPS, codec="libvpx", pixelformat="yuv420p",
                                    output_params=["-b:v", "900k", "-deadline", "realtime", "-cpu-used", "8"],
                                    macro_block_size=8, format="FFMPEG")
    state = {"next_video_t": 0.0, "still_done": still is None}
    label = row.get("first_failure") or "success"

    def hook(ep) -> None:
        t = ep.cell.time()
        want_still = not state["still_done"] and t_still is not None and t + 1e-9 >= t_still
        want_video = writer is not None and t + 1e-9 >= state["next_video_t"]
        if want_still or want_video:
            frame = _frame(ep.cell, [f"t = {t:5.2f} s   phase: {ep.phase}", f"{row['episode_id'][-60:]}   [{label}]"])
            if want_video:
                writer.append_data(frame)
                state["next_video_t"] += 1.0 / FPS
            if want_still:
                still.parent.mkdir(parents=True, exist_ok=True)
                imageio.imwrite(still, frame)
                state["still_done"] = True
                if writer is None:
                    raise _Stop
    cells = []

    def monitor(cell):
        from robot_handover.sim.truth import SimMonitor

        cells.append(cell)
        return SimMonitor(cell)

    reproduced = None
    try:
        out = run_scenario(cfg, plots=False, frame_hook=hook, monitor_factory=monitor)
        reproduced = out.record["failure"] == row.get("failure")
    except _Stop:
        reproduced = None
    finally:
        if writer is not None:
            writer.close()
    if still is not None and not state["still_done"] and cells:
        # No control tick came at t_still (a failure while planning, before the first
        # tick, or at the last one): draw the cell as the episode left it.
        cell = cells[0]
        frame = _frame(cell, [f"t = {cell.time():5.2f} s   end of episode", f"{row['episode_id'][-60:]}   [{label}]"])
        cell.close()
        still.parent.mkdir(parents=True, exist_ok=True)
        imageio.imwrite(still, frame)
    if video is not None and (not video.is_file() or video.stat().st_size == 0 or state["next_video_t"] == 0.0):
        video.unlink(missing_ok=True)  # no control tick ran (a failure while planning): no video
        video = None
    return RenderResult(still, video, reproduced)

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


class _Recorder:
    """The frame hook of a re-run of episode ``row``: the frame at ``t_still`` [s] written to
    ``still`` (PNG), every frame at :data:`FPS` to ``video`` (WebM, VP8); either may be None.
    Also the monitor factory, which keeps the cell for a still drawn after the episode."""

    def __init__(self, row: dict, still: Path | None, video: Path | None, t_still: float | None) -> None:
        import imageio.v2 as imageio

        self.row, self.still, self.t_still = row, still, t_still
        self.writer = None
        if video is not None:
            video.parent.mkdir(parents=True, exist_ok=True)
            self.writer = imageio.get_writer(str(video), fps=FPS, codec="libvpx", pixelformat="yuv420p",
                                             output_params=["-b:v", "900k", "-deadline", "realtime", "-cpu-used", "8"],
                                             macro_block_size=8, format="FFMPEG")
        self.next_video_t = 0.0
        self.still_done = still is None
        self.label = row.get("first_failure") or "success"
        self.cells: list = []

    def _lines(self, t: float, what: str) -> list[str]:
        return [f"t = {t:5.2f} s   {what}", f"{self.row['episode_id'][-60:]}   [{self.label}]"]

    def _write_still(self, frame: np.ndarray) -> None:
        import imageio.v2 as imageio

        self.still.parent.mkdir(parents=True, exist_ok=True)
        imageio.imwrite(self.still, frame)
        self.still_done = True

    def __call__(self, ep) -> None:
        """After each control tick: the video frame when one is due, the still once ``t_still``
        is reached (then the re-run stops when no video is made)."""
        t = ep.cell.time()
        want_still = not self.still_done and self.t_still is not None and t + 1e-9 >= self.t_still
        want_video = self.writer is not None and t + 1e-9 >= self.next_video_t
        if not (want_still or want_video):
            return
        frame = _frame(ep.cell, self._lines(t, f"phase: {ep.phase}"))
        if want_video:
            self.writer.append_data(frame)
            self.next_video_t += 1.0 / FPS
        if want_still:
            self._write_still(frame)
            if self.writer is None:
                raise _Stop

    def monitor(self, cell):
        """The cell's ground-truth monitor; the cell is kept."""
        from robot_handover.sim.truth import SimMonitor

        self.cells.append(cell)
        return SimMonitor(cell)

    def still_at_end(self) -> None:
        """The still drawn from the cell as the episode left it (no control tick came at
        ``t_still``: a failure while planning, before the first tick, or at the last one)."""
        cell = self.cells[0]
        frame = _frame(cell, self._lines(cell.time(), "end of episode"))
        cell.close()
        self._write_still(frame)


def render_episode(row: dict, still: Path | None, video: Path | None, t_still: float | None) -> RenderResult:
    """Re-run the episode of result ``row``; write the frame at ``t_still`` [s] to
    ``still`` (PNG) and the whole episode to ``video`` (WebM, VP8), either may be None.

    The re-run stops at ``t_still`` when no video is asked for.
    """
    from robot_handover.eval.scenarios import ScenarioConfig, config_from_dict, run_scenario

    cfg = config_from_dict(ScenarioConfig, row["scenario"])
    rec = _Recorder(row, still, video, t_still)
    reproduced = None
    try:
        out = run_scenario(cfg, plots=False, frame_hook=rec, monitor_factory=rec.monitor)
        reproduced = out.record["failure"] == row.get("failure")
    except _Stop:
        reproduced = None
    finally:
        if rec.writer is not None:
            rec.writer.close()
    if still is not None and not rec.still_done and rec.cells:
        rec.still_at_end()
    if video is not None and (not video.is_file() or video.stat().st_size == 0 or rec.next_video_t == 0.0):
        video.unlink(missing_ok=True)  # no control tick ran (a failure while planning): no video
        video = None
    return RenderResult(still, video, reproduced)

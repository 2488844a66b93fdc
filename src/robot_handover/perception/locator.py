"""Where is the tool? The locating seam of an episode and its RGB-D implementation.

A :class:`ToolLocator` answers with a :class:`ToolEstimate` — from a simulator's ground
truth (``robot_handover.sim.truth.GroundTruthLocator``) or from one RGB-D frame through
segmentation and registration (:class:`RGBDToolLocator`). A locator never raises for an
unusable frame: ``ok`` is False and ``reason`` says why, and the episode stops safely.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Callable, Protocol

import numpy as np
from numpy.typing import NDArray

from robot_handover.geometry import snap_pose
from robot_handover.perception.registration import PerceptionConfig, perceive_tool
from robot_handover.perception.symmetry import distinct_symmetries, tool_symmetries
from robot_handover.refusal import Refusal, RefusalCode, reason_of
from robot_handover.signals import RGBDFrame
from robot_handover.tools.model import ToolModel

Array = NDArray[np.float64]


@dataclass(frozen=True)
class ToolEstimate:
    """Result of locating the tool: ``ok`` with its pose ``T_world_tool`` (4, 4), or a
    ``reason`` why not (the text of ``refusal`` when a perception stage refused); ``info``
    holds quality numbers (fitness, rmse, timings).

    Attributes:
        error_bound_m: how far the pose may misplace the tool along its primary axis [m]
            (0 for a pose known exactly, e.g. the simulator's).
        T_world_tool_equivalents: the other poses (4, 4) the observation cannot tell from
            ``T_world_tool``: it turned by the tool's exact shape symmetries (a hexagonal
            handle's roll); empty for a pose known exactly.
        refusal: why the tool was not located (the perception stage's refusal), or None.
    """

    ok: bool
    T_world_tool: Array = field(default_factory=lambda: np.eye(4))
    reason: str = ""
    info: dict = field(default_factory=dict)
    error_bound_m: float = 0.0
    T_world_tool_equivalents: tuple[Array, ...] = ()
    refusal: Refusal | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "reason", reason_of(self.refusal, self.reason))


class CameraSource(Protocol):
    def camera_frame(self) -> RGBDFrame: ...


def thin_tool_hint(tool: ToolModel, min_height_m: float) -> str:
    """Why a tool may not be seen, or "": a tool that, as it rests (its adjusted view,
    :func:`robot_handover.tools.view.adjusted_tool_view`: z up as it lies on the table),
    stands lower than ``min_height_m`` [m] (the depth test's least height above the table
    plane) shows in depth nowhere, and only a colour unlike the table's can show it (the
    Workshop ruler: 1.0 mm, near the table's colour)."""
    from robot_handover.tools.view import adjusted_tool_view

    V = np.asarray(adjusted_tool_view(tool)[0].mesh().vertices, float)
    h = float(np.ptp(V[:, 2])) if len(V) else 0.0
    if h >= min_height_m:
        return ""
    return (f"tool {tool.name!r} lies {h * 1000:.1f} mm high as it rests, below the {min_height_m * 1000:.0f} mm "
            "at which depth tells it from the table: only a colour unlike the table's shows it")


class ToolLocator(Protocol):
    def locate(self, cell: CameraSource, tool: ToolModel) -> ToolEstimate: ...


class RGBDToolLocator:
    """The tool's pose from the cell's RGB-D camera: depth to points, table removal and
    background subtraction, clustering, gated registration against the tool model.

    Args:
        background: a frame of the same workspace without the tool, or a callable that
            captures one (called once, at the first :meth:`locate`), or None (table
            removal and clustering only).
        config: the perception stages' parameters.
    """

    def __init__(self, background: RGBDFrame | Callable[[], RGBDFrame] | None = None,
                 config: PerceptionConfig = PerceptionConfig()) -> None:
        self._background = background
        self.config = config

    def prepare(self, tool: ToolModel) -> float:
        """Per-tool preparation done once when a tool enters the library (its surface
        samples, principal axes and symmetries), so that an episode's perception costs what
        it costs per frame; returns the time it took [s]."""
        from robot_handover.perception.registration import _model

        t0 = time.perf_counter()
        _model(tool, self.config.registration)
        return time.perf_counter() - t0

    def _background_model(self):
        """The background, captured and processed once (a fixed camera's empty workspace)."""
        if callable(self._background):
            self._background = self._background()
        if isinstance(self._background, RGBDFrame):
            from robot_handover.perception.segmentation import prepare_background

            self._background = prepare_background(self._background, self.config.cloud, self.config.segmentation)
        return self._background

    def locate(self, cell: CameraSource, tool: ToolModel) -> ToolEstimate:
        self._background_model()
        frame = cell.camera_frame()
        res = perceive_tool(frame, tool, self._background, self.config)
        info = {"source": "rgbd", "fitness": float(res.fitness), "rmse_m": float(res.rmse_m),
                **{f"{k}_s": float(v) for k, v in res.timings_s.items()}}
        if not res.ok and res.refusal is not None and res.refusal.code is RefusalCode.NO_OBJECT:
            hint = thin_tool_hint(tool, self.config.segmentation.min_height_m)
            if hint:
                info["not_seen_hint"] = hint
        # On a 1 um / 1 urad grid, far below the camera's millimetres: Open3D's ICP sums its
        # normal equations in parallel, so the same frame registers to poses ~1e-10 apart
        # from one process to the next, and a replayed episode (MuJoCo's contacts amplify
        # any difference) then drifted by a tick. Snapped, a replay is the same episode.
        T = snap_pose(np.asarray(res.T_world_tool, float)) if res.ok else np.asarray(res.T_world_tool, float)
        return ToolEstimate(bool(res.ok), T, res.reason, info, self.config.axial_error_bound_m,
                            self._equivalents(tool, T) if res.ok else (), res.refusal)

    def _equivalents(self, tool: ToolModel, T_world_tool: Array) -> tuple[Array, ...]:
        """``T_world_tool`` (4, 4) turned by each of the tool's distinct shape symmetries but
        the identity (``PerceptionConfig.equivalent_min_angle_rad`` apart)."""
        sym = distinct_symmetries(tool_symmetries(tool), self.config.equivalent_min_angle_rad)
        return tuple(T_world_tool @ S for S in sym[1:])

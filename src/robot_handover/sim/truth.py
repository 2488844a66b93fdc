"""Ground truth of the simulated cell behind the episode's seams.

``GroundTruthLocator`` reports the tool's pose from the simulator (for when
perception is not used); ``SimMonitor`` feeds the record with what only the
simulator knows and flags robot-receiver contact.
"""

from __future__ import annotations

import numpy as np

from robot_handover.perception.locator import RGBDToolLocator, ToolEstimate
from robot_handover.sim.cell import SimCell
from robot_handover.tools.model import ToolModel


class GroundTruthLocator:
    """The tool's pose as the simulator knows it, optionally with Gaussian noise."""

    def __init__(self, noise_pos_m: float = 0.0, noise_rot_rad: float = 0.0, seed: int = 0) -> None:
        self.noise_pos_m = noise_pos_m
        self.noise_rot_rad = noise_rot_rad
        self.rng = np.random.default_rng(seed)

    def locate(self, cell: SimCell, tool: ToolModel) -> ToolEstimate:
        from robot_handover.geometry import so3_exp

        T = cell.truth_T_world_tool().copy()
        if self.noise_pos_m > 0:
            T[:3, 3] += self.rng.normal(0, self.noise_pos_m, 3)
        if self.noise_rot_rad > 0:
            T[:3, :3] = so3_exp(self.rng.normal(0, self.noise_rot_rad, 3)) @ T[:3, :3]
        return ToolEstimate(True, T, "", {"source": "ground_truth"})


class SimMonitor:
    """Ground truth of one :class:`SimCell` for the episode record and its safety check."""

    def __init__(self, cell: SimCell) -> None:
        self.cell = cell

    def sample(self) -> dict[str, float]:
        c = self.cell
        load = c.truth_receiver_load_n()
        return {
            "receiver_load_z_n": float(load[2]),
            "receiver_load_n": float(np.linalg.norm(load)),
            "robot_receiver_distance_m": float(c._last_distance_m),
            "receiver_holds": float(c.truth_receiver_holds()),
            "receiver_taking": float(c.truth_receiver_taking()),
            "robot_holds": float(c.truth_robot_holding()),
            "grip_force_n": float(c.truth_grip_force_n()),
        }

    def tool_pose(self) -> np.ndarray:
        return self.cell.truth_T_world_tool()

    def palm_pose(self) -> np.ndarray:
        return self.cell.truth_T_world_palm()

    def violation(self) -> tuple[str, str] | None:
        why = getattr(self.cell, "receiver_grasp_failure", None)
        if why:
            return "receiver_cannot_grasp", why
        t = self.cell.first_robot_receiver_contact
        if t is not None:
            a, b = self.cell.first_contact_geoms
            return "contact_with_receiver", f"{a} touched {b} at t = {t:.3f} s"
        return None

    def receiver_holds_tool(self) -> bool:
        return self.cell.truth_receiver_holds()

    def tool_dropped(self) -> bool:
        return self.cell.truth_tool_dropped()

    def summary(self) -> dict[str, float]:
        c = self.cell
        out = {"min_robot_receiver_distance_m": float(c.min_robot_receiver_distance_m)}
        receiver = getattr(c, "receiver_summary", None)
        return out if receiver is None else {**out, **receiver()}


def background_frame(cell: SimCell) -> "RGBDFrame":
    """A camera frame of the cell without the tool (the tool is moved out of view for one
    render and put back): the background a real set-up captures once before work."""
    import mujoco

    d = cell.data
    adr = cell.model.jnt_qposadr[cell.model.joint("tool_free").id]
    saved = d.qpos[adr:adr + 7].copy()
    d.qpos[adr:adr + 3] = [0.0, 0.0, -5.0]
    mujoco.mj_forward(cell.model, d)
    try:
        return cell.camera_frame()
    finally:
        d.qpos[adr:adr + 7] = saved
        mujoco.mj_forward(cell.model, d)


def cell_perception_config(cell_config) -> "PerceptionConfig":
    """Perception settings for the cell: the workspace box is the table region in front of
    the robot where tools lie (the robot base and the receiver are outside it)."""
    from dataclasses import replace

    from robot_handover.perception.registration import PerceptionConfig

    h = cell_config.scene.table_height_m
    base = PerceptionConfig()
    cloud = replace(base.cloud, workspace_lo_world=(0.22, -0.50, h - 0.05), workspace_hi_world=(0.85, 0.15, h + 0.30))
    return replace(base, cloud=cloud)


def rgbd_locator(cell_config) -> RGBDToolLocator:
    """The RGB-D locator for the cell, with the background captured from the cell (tool
    moved out of view) at the first call."""

    class _CellLocator(RGBDToolLocator):
        def locate(self, cell, tool):
            if self._background is None:
                self._background = background_frame(cell)
            return super().locate(cell, tool)

    return _CellLocator(None, cell_perception_config(cell_config))

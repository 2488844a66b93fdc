"""Ground truth of the simulated cell behind the episode's seams.

``GroundTruthLocator`` reports the tool's pose from the simulator (for when
perception is not used); ``SimMonitor`` feeds the record with what only the
simulator knows and flags robot-receiver contact.
"""

from __future__ import annotations

import numpy as np

from robot_handover.episode.seams import ToolEstimate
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
        t = self.cell.first_robot_receiver_contact
        if t is not None:
            a, b = self.cell.first_contact_geoms
            return "contact_with_receiver", f"{a} touched {b} at t = {t:.3f} s"
        return None

    def receiver_holds_tool(self) -> bool:
        return self.cell.truth_receiver_holds()

    def tool_dropped(self) -> bool:
        return self.cell.truth_tool_on_floor()

    def summary(self) -> dict[str, float]:
        c = self.cell
        return {"min_robot_receiver_distance_m": float(c.min_robot_receiver_distance_m)}

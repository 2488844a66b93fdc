"""Robot self-filtering: which points of a cloud lie on the robot itself.

A camera that sees the robot's own arm and base reports them as objects above the table.
As a real cell does (ROS's ``robot_self_filter``), the points inside the robot's collision
geometry, posed by forward kinematics of the measured joints and inflated by a margin,
are removed. The geometry is the convex hull of each colliding geom of the robot's own
model (:class:`~robot_handover.signals.KinematicModel`; the same model a real robot's
driver provides), so nothing of the simulated world is read.
"""

from __future__ import annotations

import mujoco
import numpy as np
from numpy.typing import NDArray
from scipy.spatial import Delaunay, QhullError

from robot_handover.kinematics.geom_points import geom_points_local
from robot_handover.signals import KinematicModel

Array = NDArray[np.float64]


class RobotSelfFilter:
    """Marks cloud points on the robot (arm, gripper and base) at a joint configuration.

    Args:
        kin: the robot's kinematic model.
        margin_m: how far the hulls are grown outward [m] (depth noise, the hulls' facets).
    """

    def __init__(self, kin: KinematicModel, margin_m: float = 0.02) -> None:
        if not margin_m >= 0.0:
            raise ValueError(f"margin_m must be >= 0 [m], got {margin_m}")
        self.kin, self.margin_m = kin, float(margin_m)
        self._data = mujoco.MjData(kin.model)
        m = kin.model
        self._geoms = [g for g in range(m.ngeom) if m.geom_contype[g] or m.geom_conaffinity[g]]
        self._qadr = np.array([m.jnt_qposadr[m.joint(j).id] for j in kin.joint_names])

    def _posed_hulls(self, q: Array) -> list[Array]:
        d, m = self._data, self.kin.model
        d.qpos[self._qadr] = np.asarray(q, float)
        mujoco.mj_kinematics(m, d)
        T = np.asarray(self.kin.T_world_model, float)
        hulls = []
        for g in self._geoms:
            P = geom_points_local(m, g) @ d.geom_xmat[g].reshape(3, 3).T + d.geom_xpos[g]
            hulls.append(P @ T[:3, :3].T + T[:3, 3])
        return hulls

    def mask(self, points_world: Array, q: Array) -> NDArray[np.bool_]:
        """(N,) True where a point (N, 3) [m, world] lies on the robot at joints ``q`` (6,) [rad]."""
        pts = np.asarray(points_world, float)
        if pts.ndim != 2 or pts.shape[1] != 3:
            raise ValueError(f"points_world must be (N, 3), got shape {pts.shape}")
        on_robot = np.zeros(len(pts), dtype=bool)
        for P in self._posed_hulls(q):
            c = P.mean(axis=0)
            r = P - c
            n = np.linalg.norm(r, axis=1, keepdims=True)
            grown = c + r * (1.0 + self.margin_m / np.maximum(n, 1e-9))
            lo, hi = grown.min(axis=0), grown.max(axis=0)
            near = np.flatnonzero(np.all((pts >= lo) & (pts <= hi), axis=1) & ~on_robot)
            if len(near) == 0 or len(grown) < 4:
                continue
            try:
                inside = Delaunay(grown).find_simplex(pts[near]) >= 0
            except QhullError:  # a flat hull (a plane geom): its box stands for it
                inside = np.ones(len(near), dtype=bool)
            on_robot[near[inside]] = True
        return on_robot

"""The tool-use cell's robot as a kinematic model for paper 004's planning and execution
(IK on the robot's own MJCF, :mod:`robot_handover.robot.description`; no simulation)."""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from robot_handover.kinematics.ik import DampedLeastSquaresIK, IKConfig
from robot_handover.signals import KinematicModel
from robot_handover.robot.description import (
    ARM_JOINTS,
    DQ_MAX,
    GRIPPER_MAX_OPENING_M,
    Q_HOME,
    RobotMount,
    build_robot_spec,
    tcp_site_name,
)

#: IK seeds: home (gripper down), then elbow-up postures with the wrist above the hand
#: for each prior skill's horizontal hand (found by random restarts, kept for repeatability):
#: hand across pointing right (pull back), forward open / closed (push forward, sideways),
#: forward rolled (channel).
Q_SEEDS: tuple[np.ndarray, ...] = (
    Q_HOME,
    np.array([-1.39, -0.44, 0.90, -0.46, -2.96, 0.0]),
    np.array([-2.06, -1.16, 2.52, -1.36, 1.08, 0.0]),
    np.array([-2.25, -1.09, 2.33, -1.23, 0.89, 0.0]),
    np.array([-2.06, -1.18, 2.52, -1.34, 1.08, 1.57]),
    np.array([-1.87, -0.43, 1.88, -4.6, -1.27, 3.14]),
)


@lru_cache(maxsize=1)
def robot_kinematics() -> KinematicModel:
    """UR5e + 2F-85 alone at the default mount (base at the world origin on the table top)."""
    model = build_robot_spec(RobotMount()).compile()
    q_min = np.array([model.joint(j).range[0] for j in ARM_JOINTS])
    q_max = np.array([model.joint(j).range[1] for j in ARM_JOINTS])
    return KinematicModel(model, np.eye(4), np.zeros(3), ARM_JOINTS, tcp_site_name(), Q_HOME, q_min, q_max, DQ_MAX, GRIPPER_MAX_OPENING_M)


def reach_ik() -> DampedLeastSquaresIK:
    """A DLS IK that holds the skill's orientation firmly (rotation weighted like position)."""
    return DampedLeastSquaresIK(robot_kinematics(), IKConfig(rot_weight=1.0, max_iters=300))


class TableAwareIK:
    """IK whose solutions keep the arm's links above the table: the constrained forward
    kinematics ``f_con`` of paper 004 eq 3 with ``Omega_q`` the joint limits and ``Omega_X``
    the half-space above the table top for every arm link.

    The DLS solver converges to whichever branch its seed leads to; with the hand
    horizontal near the table some branches put the wrist through the table. This
    solves from every seed (the given ones, :data:`Q_SEEDS`, and ``n_random`` seeded random
    postures) and returns the solution that meets the tolerances, keeps every arm link
    ``min_clearance_m`` above the table, and is nearest to the first seed; when none
    does, the least-error one with ``ok`` False.
    """

    def __init__(self, n_random: int = 12, min_clearance_m: float = 0.01, seed: int = 0) -> None:
        import mujoco

        self._mj = mujoco
        self.ik = reach_ik()
        self.model = self.ik.model
        self.data = mujoco.MjData(self.model)
        kin = robot_kinematics()
        self._qadr = np.array([self.model.jnt_qposadr[self.model.joint(j).id] for j in ARM_JOINTS])
        grip_root = self.model.body("gripper/base_mount").id
        shoulder = self.model.body("shoulder_link").id  # turns about z on the base: its height is fixed
        self._arm_geoms = [
            g for g in range(self.model.ngeom)
            if self.model.geom_contype[g] and shoulder < self.model.geom_bodyid[g] < grip_root
        ]
        rng = np.random.default_rng(seed)
        self._random = [rng.uniform(np.maximum(kin.q_min, -np.pi), np.minimum(kin.q_max, np.pi)) for _ in range(n_random)]
        self.min_clearance_m = min_clearance_m

    def fk(self, q: np.ndarray) -> np.ndarray:
        return self.ik.fk(q)

    def clearance(self, q: np.ndarray) -> float:
        """Lowest point of the arm's collision capsules/cylinders above the table top [m]."""
        self.data.qpos[self._qadr] = q
        self._mj.mj_kinematics(self.model, self.data)
        low = np.inf
        for g in self._arm_geoms:
            R = self.data.geom_xmat[g].reshape(3, 3)
            r, h = self.model.geom_size[g, 0], self.model.geom_size[g, 1]
            az = abs(R[2, 2])
            if self.model.geom_type[g] == self._mj.mjtGeom.mjGEOM_CAPSULE:
                z = self.data.geom_xpos[g, 2] - az * h - r
            else:
                z = self.data.geom_xpos[g, 2] - az * h - r * np.sqrt(max(1.0 - az * az, 0.0))
            low = min(low, z)
        return float(low)

    def solve(self, T_world_target: np.ndarray, q_seeds: list[np.ndarray] | None = None):
        seeds = [np.asarray(s, float) for s in (q_seeds or [])] + list(Q_SEEDS) + self._random
        ref = seeds[0]
        best_ok, best_any = None, None
        for s in seeds:
            res = self.ik.solve(T_world_target, [s])
            clear = self.clearance(res.q) >= self.min_clearance_m
            if res.ok and clear:
                d = float(np.linalg.norm(res.q - ref))
                if best_ok is None or d < best_ok[0]:
                    best_ok = (d, res)
                if d < 0.5:  # the nearest branch found: stop searching
                    break
            elif clear and (best_any is None or res.pos_err_m < best_any.pos_err_m):
                best_any = res
        if best_ok is not None:
            return best_ok[1]
        if best_any is not None:
            return best_any
        return self.ik.solve(T_world_target, seeds[:1])

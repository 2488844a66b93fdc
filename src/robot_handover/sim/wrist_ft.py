"""The cell's wrist force/torque sensor, from the gripper's own dynamics.

MuJoCo's force and torque sensors read the interaction force that its recursive Newton-Euler
pass computes from the *explicit* joint accelerations of the step. With the cell's
``implicitfast`` integrator the arm's position servos (force ``kp (ctrl - q) - kv dq``) are
integrated implicitly in their velocity term, so the state moves differently from those
accelerations, and the sensor reads the arm's servo damping as a force on the gripper:
measured on the default carry, the sensor's vertical force swung by +-2.5 N while the
gripper's centre of mass accelerated by less than 0.1 m/s^2 vertically, and at an even
0.6-0.7 m/s it read a 0.96 N screwdriver as 1.37 N.

A real sensor between flange and gripper reads what holds the gripper up. This one takes
Newton's law for the gripper (every body below the sensor's site) with its actual motion:

    F = m g - m a_com + sum_c f_c,
    tau = (p_com - p_site) x (m g - m a_com) + sum_c ((p_c - p_site) x f_c + t_c),

with ``m`` the gripper's mass, ``a_com`` its centre of mass's acceleration by second
differences of its positions over the last three steps (one step late), and ``f_c``,
``t_c`` the forces and torques of the contacts of the gripper's geoms with anything outside
it (the held tool, a hand, the table), from ``mj_contactForce``. The gripper's rotational
inertia (its angular momentum's rate) is left out: below 0.01 N m in the cell's turns.
"""

from __future__ import annotations

from collections import deque

import mujoco
import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]


def subtree_bodies(model: mujoco.MjModel, root: int) -> frozenset[int]:
    """Body ids of ``root`` and every body below it."""
    out = set()
    for b in range(model.nbody):
        x = b
        while x > 0 and x != root:
            x = int(model.body_parentid[x])
        if x == root:
            out.add(b)
    return frozenset(out)


class GripperWrench:
    """The wrench (force (3,) [N], torque (3,) [N m], world frame) the gripper below the
    site ``site_id`` exerts on the flange; call :meth:`record` after every step."""

    def __init__(self, model: mujoco.MjModel, site_id: int) -> None:
        self.site_id = int(site_id)
        self.root = int(model.site_bodyid[site_id])
        self.bodies = subtree_bodies(model, self.root)
        self.geoms = frozenset(g for g in range(model.ngeom) if int(model.geom_bodyid[g]) in self.bodies)
        self.mass_kg = float(sum(model.body_mass[b] for b in self.bodies))
        self._com: deque[Array] = deque(maxlen=3)
        self._f6 = np.zeros(6)

    def reset(self) -> None:
        """Forget the motion (after a reset of the simulation)."""
        self._com.clear()

    def record(self, data: mujoco.MjData) -> None:
        """Remember the gripper's centre of mass of this step."""
        self._com.append(data.subtree_com[self.root].copy())

    def com_accel(self, dt: float) -> Array:
        """The centre of mass's acceleration (3,) [m/s^2]: zero until three steps are known."""
        if len(self._com) < 3:
            return np.zeros(3)
        c0, c1, c2 = self._com
        return (c2 - 2.0 * c1 + c0) / (dt * dt)

    def wrench(self, model: mujoco.MjModel, data: mujoco.MjData, dt: float) -> tuple[Array, Array]:
        """(force (3,) [N], torque (3,) [N m] about the site), world frame."""
        p_site = data.site_xpos[self.site_id]
        weight_less_inertia = self.mass_kg * (np.asarray(model.opt.gravity, float) - self.com_accel(dt))
        force = weight_less_inertia.copy()
        torque = np.cross(data.subtree_com[self.root] - p_site, weight_less_inertia)
        for i in range(data.ncon):
            con = data.contact[i]
            in1 = int(con.geom1) in self.geoms
            in2 = int(con.geom2) in self.geoms
            if in1 == in2:
                continue  # not the gripper's, or inside it
            mujoco.mj_contactForce(model, data, i, self._f6)
            frame = con.frame.reshape(3, 3)
            # mj_contactForce: the force and torque on geom2, in the contact frame.
            sign = 1.0 if in2 else -1.0
            f = sign * (frame.T @ self._f6[:3])
            force += f
            torque += np.cross(con.pos - p_site, f) + sign * (frame.T @ self._f6[3:])
        return force, torque

"""The wrist force/torque sensor's reading from the motion the simulator integrated.

MuJoCo's ``force``/``torque`` sensors are evaluated in ``mj_forward`` from the explicit
forward-dynamics acceleration ``qacc``. With the ``implicitfast`` integrator the step then
integrates a different acceleration: the actuators' velocity gains (the UR5e's position
servos, ``kv`` 100-400 N m s/rad on joints of ~0.1 kg m^2 inertia, ``h kv / M`` up to 2
at 2 ms) are taken implicitly, so the joint really accelerates by ``(M - h D)^-1 f``, not
by ``M^-1 f``. The sensor then reports the inertial force of an acceleration the gripper
never had. Measured on a held 66 g stick in the cell's carry: the sensor's vertical force
departed from Newton's law for the gripper and tool (their centres of mass, differentiated
twice) by up to 1.5 N for 0.2 s and more, so a carry read the stick at three times its
weight; a real strain gauge reads the force the motion needs.

:func:`integrated_wrench` evaluates the same sensor, the interaction force between the
gripper's mount and the flange, with the acceleration the step integrated,
``(qvel_after - qvel_before) / h``, at the state the step started from (what MuJoCo's own
sensor reading refers to). It agrees with Newton's law to the finite differences' noise
(the same stick: 0.003 N) and with MuJoCo's sensor at rest.
"""

from __future__ import annotations

import mujoco
import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]


def integrated_wrench(model: mujoco.MjModel, data: mujoco.MjData, body_id: int, site_id: int,
                      qvel_before: Array) -> tuple[Array, Array]:
    """Force and torque (3,), (3,) [N], [N m], world frame, that the body ``body_id``'s
    subtree exerts on its parent at the site ``site_id``, from the acceleration integrated
    by the last ``mj_step``.

    Call it right after ``mj_step``: ``data``'s positions-dependent quantities and contact
    forces still refer to the step's start, ``data.qvel`` to its end. ``data.qvel`` and
    ``data.qacc`` are left as they were.
    """
    qvel, qacc = data.qvel, data.qacc  # views; attribute access is the costly part here
    qvel_after = qvel.copy()
    qacc_explicit = qacc.copy()
    try:
        qvel[:] = qvel_before
        np.subtract(qvel_after, qvel_before, out=qacc)
        qacc *= 1.0 / model.opt.timestep
        mujoco.mj_rnePostConstraint(model, data)
        # cfrc_int: the force the parent exerts on the subtree, as a spatial force
        # (torque, force) about the root's subtree centre of mass.
        tx, ty, tz, fx, fy, fz = data.cfrc_int[body_id].tolist()
        cx, cy, cz = data.subtree_com[model.body_rootid[body_id]].tolist()
        sx, sy, sz = data.site_xpos[site_id].tolist()
    finally:
        qvel[:] = qvel_after
        qacc[:] = qacc_explicit
    rx, ry, rz = sx - cx, sy - cy, sz - cz
    # The flange feels the opposite of what the parent exerts; the torque about the site.
    f = np.array([-fx, -fy, -fz])
    tq = np.array([-(tx - (ry * fz - rz * fy)), -(ty - (rz * fx - rx * fz)), -(tz - (rx * fy - ry * fx))])
    return f, tq

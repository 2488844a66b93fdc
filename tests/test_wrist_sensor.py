"""The cell's wrist force sensor reads the force the gripper's motion needs (Newton's law on
the gripper's centre of mass), not the implicit integrator's explicit acceleration."""

from __future__ import annotations

import numpy as np

from robot_handover.robot import description as rd
from robot_handover.sim.cell import CellConfig, make_cell
from robot_handover.tools import get_tool

G_WORLD = np.array([0.0, 0.0, -9.81])


def _swing(cell, seconds: float = 3.0):
    """Swing the shoulder lift and a wrist joint (0.5 rad, 0.5 and 0.7 Hz) with the gripper
    empty; per tick the wrist force (n, 3) [N] and the gripper's centre of mass (n, 3) [m]
    at the instant the reading refers to, and the times (n,) [s]."""
    m, d = cell.model, cell.data
    body = m.body(rd.GRIPPER_PREFIX + "base_mount").id
    q0 = d.qpos[cell._arm_q].copy()
    n = int(round(seconds / m.opt.timestep))
    f, com, t = np.zeros((n, 3)), np.zeros((n, 3)), np.zeros(n)
    for i in range(n):
        q = q0.copy()
        q[1] += 0.5 * np.sin(2 * np.pi * 0.5 * d.time)
        q[4] += 0.5 * np.sin(2 * np.pi * 0.7 * d.time)
        d.ctrl[cell._arm_act] = q
        cell.step()
        f[i] = cell.wrist_wrench().force
        com[i] = d.subtree_com[body]  # still the step's start, as the reading
        t[i] = d.time
    return f, com, t, float(m.body_subtreemass[body])


def test_wrist_force_follows_newton_while_the_arm_swings():
    cell = make_cell(get_tool("screwdriver"), CellConfig())
    f, com, t, mass = _swing(cell)
    a = np.gradient(np.gradient(com, t, axis=0), t, axis=0)
    newton = -mass * (a - G_WORLD)  # what the gripper's mount pushes on the flange
    err = np.linalg.norm(f - newton, axis=1)[10:-10]
    # The accelerations reach ~3 m/s^2 (the gripper's ~1 kg: ~3 N of inertial force);
    # MuJoCo's own sensor departs from Newton by 1.1 N median there (the implicit
    # integrator's velocity gains). The integrated reading: finite differences' noise.
    assert np.max(np.linalg.norm(newton + mass * G_WORLD, axis=1)) > 2.0  # the swing is real
    assert np.median(err) < 0.01 and np.max(err) < 0.05


def test_wrist_force_at_rest_is_the_gripper_weight():
    cell = make_cell(get_tool("screwdriver"), CellConfig())
    for _ in range(50):
        cell.step()
    mass = float(cell.model.body_subtreemass[cell.model.body(rd.GRIPPER_PREFIX + "base_mount").id])
    np.testing.assert_allclose(cell.wrist_wrench().force, [0.0, 0.0, -mass * 9.81], atol=0.01)

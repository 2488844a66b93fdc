"""The squeeze the cell's 2F-85 gives for a commanded force, the ceiling its servo sets, and
the squeeze a grasp needs to hold a tool (``planning.grasp_hold``)."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

import robot_handover.sim.robot_model as rd
from robot_handover.errors import ConfigError
from robot_handover.planning.grasp_hold import HoldConfig, hold_squeeze_n, moment_arm_m
from robot_handover.robot.description import PAD_GEOMS, PAD_SLIDING_FRICTION, PAD_TORSIONAL_FRICTION_M, build_robot_spec
from robot_handover.sim.cell_config import CellConfig


def _squeeze_on_box(width_m: float, force_limit_n: float) -> float:
    """Squeeze [N] of the closed gripper on a fixed box ``width_m`` wide between its pads,
    the actuator's force range set as the cell sets it for ``force_limit_n``."""
    spec = build_robot_spec()
    m0 = spec.compile()
    d0 = mujoco.MjData(m0)
    d0.qpos[:6] = rd.Q_HOME
    mujoco.mj_forward(m0, d0)
    tcp = m0.site("gripper/tcp").id
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, d0.site_xmat[tcp])
    body = spec.worldbody.add_body(name="box", pos=d0.site_xpos[tcp].copy(), quat=q)
    body.add_geom(name="box", type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.011, width_m / 2, 0.006])
    m = spec.compile()
    d = mujoco.MjData(m)
    grip = next(i for i in range(m.nu) if "finger" in m.actuator(i).name)
    arm = [i for i in range(m.nu) if i != grip]
    d.qpos[:6] = rd.Q_HOME
    d.ctrl[arm] = rd.Q_HOME
    f_act = force_limit_n / CellConfig().pad_force_per_actuator_n
    m.actuator_forcerange[grip] = [-f_act, f_act]
    d.ctrl[grip] = 255.0
    for _ in range(1500):
        mujoco.mj_step(m, d)
    box, pads = m.geom("box").id, {m.geom(n).id for n in PAD_GEOMS}
    f6, total = np.zeros(6), 0.0
    for i in range(d.ncon):
        g1, g2 = int(d.contact[i].geom1), int(d.contact[i].geom2)
        if (g1 == box and g2 in pads) or (g2 == box and g1 in pads):
            mujoco.mj_contactForce(m, d, i, f6)
            total += abs(f6[0])
    return total / 2.0


@pytest.mark.parametrize("width_m,force_n", [(0.014, 20.0), (0.026, 80.0), (0.055, 150.0)])
def test_the_cell_squeezes_as_hard_as_it_is_told(width_m, force_n):
    """Where the servo does not cap it, the squeeze is the commanded force within 10 %
    (with the old 5 N per actuator unit it was 1.75-1.9 times larger)."""
    assert _squeeze_on_box(width_m, force_n) == pytest.approx(force_n, rel=0.10)


@pytest.mark.parametrize("width_m", [0.006, 0.014, 0.026])
def test_the_ceiling_table_is_the_models(width_m):
    """Asked for far more than it can give, the gripper squeezes its ceiling at that width."""
    ceiling = HoldConfig().max_squeeze_n_at(width_m)
    assert _squeeze_on_box(width_m, 400.0) == pytest.approx(ceiling, rel=0.10)


def test_the_hold_config_matches_the_robots_pads():
    c = HoldConfig()
    assert c.sliding_friction == PAD_SLIDING_FRICTION
    assert c.torsional_friction_m == PAD_TORSIONAL_FRICTION_M


def test_the_squeeze_needed_grows_with_the_lever():
    w = 6.2
    at_com = hold_squeeze_n(w, 0.0)
    # At the centre of mass only sliding: SF W / (2 mu).
    assert at_com == pytest.approx(2.0 * w / (2 * 0.6), rel=1e-12)
    # Far from it the twist governs: SF W r / (2 mu_t), the release's moment rule.
    assert hold_squeeze_n(w, 0.116) == pytest.approx(2.0 * w * 0.116 / (2 * 0.005), rel=0.01)
    levers = np.linspace(0.0, 0.2, 9)
    assert np.all(np.diff([hold_squeeze_n(w, r) for r in levers]) > 0)


def test_the_moment_arm_is_the_distance_from_the_closing_axis():
    T = np.eye(4)
    T[:3, 3] = [0.05, 0.0, 0.0]
    # COM along the closing axis (TCP y): no lever.
    assert moment_arm_m(T, [0.05, 0.03, 0.0]) == pytest.approx(0.0, abs=1e-12)
    assert moment_arm_m(T, [0.15, 0.03, 0.04]) == pytest.approx(math.hypot(0.10, 0.04), rel=1e-12)


def test_bad_hold_inputs_are_refused():
    with pytest.raises(ConfigError, match="weight_n"):
        hold_squeeze_n(-1.0, 0.0)
    with pytest.raises(ConfigError, match="lever_m"):
        hold_squeeze_n(1.0, float("nan"))
    with pytest.raises(ConfigError, match="safety_factor"):
        HoldConfig(safety_factor=0.0)

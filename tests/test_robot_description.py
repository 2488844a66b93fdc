"""The robot description's contact model of the pads."""

import mujoco
import numpy as np

from robot_handover.robot.description import PAD_CONDIM, PAD_GEOMS, PAD_TORSIONAL_FRICTION_M, build_robot_spec


def test_pads_resist_twist_about_their_normal():
    m = build_robot_spec().compile()
    for name in PAD_GEOMS:
        g = m.geom(name)
        # condim 4 = sliding + torsional friction; the pads' priority makes theirs govern.
        assert int(g.condim[0]) == PAD_CONDIM == 4
        assert float(g.friction[1]) == PAD_TORSIONAL_FRICTION_M
        assert int(g.priority[0]) >= 1
    assert np.all(np.array([m.geom(n).friction[0] for n in PAD_GEOMS]) >= 0.6)
    assert mujoco.mjtDisableBit.mjDSBL_MULTICCD.value & m.opt.disableflags == 0  # multi-point contacts on

"""Shared test set-up: headless rendering, quiet MuJoCo spec warnings, and the cell's IK."""

import os
import warnings

os.environ.setdefault("MUJOCO_GL", "egl")
os.environ.setdefault("PYOPENGL_PLATFORM", "egl")
warnings.filterwarnings("ignore", message=".*Attach conflict.*")
warnings.filterwarnings("ignore", message=".*empty prefix.*")


import pytest  # noqa: E402


@pytest.fixture(scope="module")
def ik():
    """The IK solver on the cell's UR5e + 2F-85 (built from a screwdriver cell, then closed)."""
    from robot_handover.kinematics.ik import DampedLeastSquaresIK
    from robot_handover.sim.cell import SimCell
    from robot_handover.tools import get_tool

    c = SimCell(get_tool("screwdriver"))
    k = c.kinematics()
    c.close()
    return DampedLeastSquaresIK(k)

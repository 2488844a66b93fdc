"""The arm's way home clear of itself (``planning.home_route``)."""

from __future__ import annotations

import numpy as np
import pytest

from robot_handover.planning.home_route import home_route, leg_clear, meets_itself

#: Where the Workshop screwdriver's retreat left the arm at seed 1 (fixed budget): the
#: straight line home swings the gripper's coupler into wrist 1.
Q_WRIST_TURNED = np.array([-0.37, -1.21, 2.40, -2.37, -3.41, -1.92])


def test_home_is_clear_and_its_route_is_itself(ik):
    q_home = ik.kin.q_home
    assert not meets_itself(ik, q_home)
    route = home_route(ik, q_home, q_home)
    assert route is not None and len(route) == 1 and np.allclose(route[0], q_home)


def test_a_wrist_turned_far_goes_home_by_a_detour_whose_legs_are_clear(ik):
    q_home = ik.kin.q_home
    assert not meets_itself(ik, Q_WRIST_TURNED)
    assert not leg_clear(ik, Q_WRIST_TURNED, q_home)
    route = home_route(ik, Q_WRIST_TURNED, q_home)
    assert route is not None and len(route) >= 2
    assert np.allclose(route[-1], q_home)
    q = Q_WRIST_TURNED
    for q_next in route:
        assert leg_clear(ik, q, q_next)
        q = q_next


def test_a_start_inside_itself_has_no_route(ik):
    """The wrist folded back onto the forearm: every leg from there starts in contact."""
    q = ik.kin.q_home.copy()
    q[3] = 0.0
    q[2] = 2.9
    if not meets_itself(ik, q):
        pytest.skip("this configuration does not fold the wrist onto the arm in this model")
    assert home_route(ik, q, ik.kin.q_home) is None

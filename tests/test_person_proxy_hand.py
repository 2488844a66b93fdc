"""The simulator's proxy hand and the planner's model of it are separate sources that agree
today: the planner was designed against this hand; a change to either shows up here."""

from __future__ import annotations

import numpy as np

from robot_handover.planning import receiver_hand as planner_model
from robot_handover.sim.person import proxy_hand


def test_the_planners_hand_model_matches_the_proxy_the_cell_builds():
    assert proxy_hand.hand_chain_local is not planner_model.hand_chain_local
    for name in ("PALM_HALF_EXTENTS", "FINGER_RADIUS", "FINGER_LENGTHS", "THUMB_LENGTH", "CURL_CLOSED",
                 "SEGMENT_SHARES"):
        assert getattr(proxy_hand, name) == getattr(planner_model, name), name
    for curl in np.linspace(0.0, proxy_hand.CURL_CLOSED, 5):
        kp_sim, fr_sim = proxy_hand.hand_chain_local(float(curl))
        kp_plan, fr_plan = planner_model.hand_chain_local(float(curl))
        np.testing.assert_allclose(kp_sim, kp_plan, atol=1e-12)
        for k in fr_sim:
            np.testing.assert_allclose(fr_sim[k], fr_plan[k], atol=1e-12)

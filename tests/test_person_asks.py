"""The physical person asks for the tool (001's open palm): relaxed at rest, then, once it
has seen the tool lifted, the open hand turned up and held out toward it; it reaches for the
handle as the tool comes near, and a tracker reads its asking hand as an open palm."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

pytest.importorskip("gymnasium_robotics", reason="the physical hand needs the 'person' extra")

from robot_handover.geometry import make_T  # noqa: E402
from robot_handover.sim.person.behaviour import (  # noqa: E402
    ASK_BELOW_TOOL_M,
    REST_CLOSURE,
    Person,
    PersonSense,
)
from robot_handover.sim.person.handle import SeenHandle  # noqa: E402
from robot_handover.sim.person.load import HandLoad  # noqa: E402
from robot_handover.sim.person.population import PersonProfile, draw_profile  # noqa: E402
from robot_handover.tools.registry import get_tool  # noqa: E402

T_REST = make_T(np.column_stack([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]]), [0.5, 0.72, 0.92])


def _person(**kw) -> Person:
    pf = replace(PersonProfile(), gesture_delay_s=0.4, hold_out_m=0.2, reach_s=1.2)
    return Person(pf, SeenHandle.of(get_tool("screwdriver")), 0.96, 1.0, T_REST, np.array([0.5, 0.95, 1.2]), **kw)


def _sense(t: float, T_tool: np.ndarray, lifted: bool, T_palm: np.ndarray = T_REST) -> PersonSense:
    return PersonSense(t, T_tool, False, lifted, None, T_palm, HandLoad(np.zeros(3), 0, np.zeros((0, 3)), np.zeros(0)), lifted)


def test_the_asking_person_rests_relaxed_then_holds_the_open_hand_out_palm_up():
    p = _person(asks=True)
    T_tool = make_T(np.eye(3), [0.48, 0.1, 1.05])
    c = p.command(_sense(0.0, T_tool, False))
    assert c.closure == REST_CLOSURE and np.allclose(c.T_world_palm_target, T_REST)
    p.command(_sense(1.0, T_tool, True))  # sees the tool lifted
    c = p.command(_sense(1.3, T_tool, True))
    assert p.state == "wait" and c.closure == REST_CLOSURE  # before its gesture delay
    p.command(_sense(1.45, T_tool, True))
    assert p.state == "ask"
    c = p.command(_sense(1.45 + 1.2, T_tool, True))  # the hold-out done
    T = c.T_world_palm_target
    assert c.closure == 0.0
    assert T[2, 2] > 0.99  # palm up
    v = T[:2, 3] - T_REST[:2, 3]
    assert np.linalg.norm(v) == pytest.approx(0.2, abs=1e-9)
    u = (T_tool[:2, 3] - T_REST[:2, 3]) / np.linalg.norm(T_tool[:2, 3] - T_REST[:2, 3])
    assert v @ u == pytest.approx(0.2, abs=1e-9)  # toward the tool
    assert T[2, 3] == pytest.approx(min(1.05 - ASK_BELOW_TOOL_M, 0.92 + 0.2))


def test_a_person_who_does_not_ask_rests_open_and_waits():
    p = _person()
    T_tool = make_T(np.eye(3), [0.48, 0.1, 1.05])
    for t in (0.0, 1.0, 2.0, 4.0):
        c = p.command(_sense(t, T_tool, True))
        assert p.state == "wait" and c.closure == 0.0 and np.allclose(c.T_world_palm_target, T_REST)


def test_the_profile_draws_its_asking_values_last():
    """The new draws come after the old ones: a seed's person is the one it was."""
    a = draw_profile(np.random.default_rng(7))
    assert 0.3 <= a.gesture_delay_s <= 0.8 and 0.17 <= a.hold_out_m <= 0.27
    with pytest.raises(ValueError, match="hold_out_m"):
        PersonProfile(hold_out_m=-0.1)
    with pytest.raises(ValueError, match="gesture_delay_s"):
        PersonProfile(gesture_delay_s=0.0)


def test_the_physical_hand_at_rest_is_no_open_palm_and_asking_it_is():
    """The hand tracker's rule (``perception.hand.classify_gesture``) on the articulated
    hand's keypoints: relaxed at ``REST_CLOSURE`` it is no open palm, open it is."""
    import mujoco

    from robot_handover.perception.hand import OPEN_PALM, classify_gesture
    from robot_handover.sim.cell import CellConfig, make_cell
    from robot_handover.sim.person import hand_model as hm

    cell = make_cell(get_tool("screwdriver"), CellConfig(hand="physical", person_asks=True), None, 0)
    for closure, want in ((REST_CLOSURE, False), (0.0, True)):
        cell.data.ctrl[cell.receiver.actuator_ids] = hm.synergy_targets(closure)
        for _ in range(300):
            mujoco.mj_step(cell.model, cell.data)
        assert (classify_gesture(cell.receiver_hand().keypoints_world) == OPEN_PALM) is want, closure

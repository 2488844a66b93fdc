"""The physical receiver holds the tool by contact alone: it falls from a hand that has not
closed, stays in one that has for 2 s after the giver has gone, and the contacts carry its
weight. On a bench without the robot (``person_rig``): the cell runs the same person."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("gymnasium_robotics", reason="the physical hand needs the 'person' extra")

from person_rig import make_rig  # noqa: E402


def test_a_giver_that_lets_go_before_the_hand_closes_drops_the_tool():
    """The giver opens as the open hand arrives at the handle (0.1 s before it would start
    to close): nothing but contacts could hold the tool, and the open hand has none."""
    from robot_handover.sim.person.behaviour import APPROACH_S

    rig = make_rig()
    assert rig.run_until(lambda r: r.person.state == "approach", 4.0), rig.person.state
    rig.run_until(lambda r: False, float(rig.data.time) + APPROACH_S - 0.1)
    z0 = float(rig.data.xpos[rig.tool_body][2])
    rig.let_go()
    rig.run_until(lambda r: False, float(rig.data.time) + 1.0)
    assert float(rig.data.xpos[rig.tool_body][2]) < z0 - 0.5, "the tool must fall to the floor"
    assert not rig.load().holds(rig.weight_n)


def _let_go_once_half_taken(rig) -> None:
    """Run ``rig`` until its hand has carried half the weight for 50 ms, then let go (as a
    threshold release would)."""
    since = []

    def half_taken(r):
        if r.load().force_world_n[2] >= 0.5 * r.weight_n:
            since.append(r.data.time)
            return r.data.time - since[0] >= 0.05
        since.clear()
        return False

    assert rig.run_until(half_taken, 6.0), f"the hand never took half the load (state {rig.person.state})"
    rig.let_go()


@pytest.fixture(scope="module")
def taken():
    """The giver lets go as a threshold release would: the hand carries half the weight for 50 ms."""
    rig = make_rig()
    _let_go_once_half_taken(rig)
    return rig


def test_the_hand_holds_the_tool_2_s_after_the_giver_has_gone(taken):
    rig = taken
    t_end = float(rig.data.time) + 2.0
    while rig.data.time < t_end:
        rig.step()
        T_palm, T_tool = rig.T_world_palm(), rig.T_world_tool()
        assert np.linalg.norm(T_tool[:3, 3] - T_palm[:3, 3]) < 0.15, "the tool left the hand"
    assert rig.load().holds(rig.weight_n)
    assert float(rig.data.xpos[rig.tool_body][2]) > 0.8


def test_the_contacts_carry_the_tools_weight_when_held_still(taken):
    rig = taken
    rig.run_until(lambda r: r.person.state == "rest", float(rig.data.time) + 3.0)
    rig.run_until(lambda r: False, float(rig.data.time) + 0.3)
    loads = []
    for _ in range(250):
        rig.step()
        loads.append(rig.load().force_world_n)
    F = np.mean(loads, axis=0)
    assert F[2] == pytest.approx(rig.weight_n, rel=0.10)
    assert np.linalg.norm(F[:2]) < 0.1 * rig.weight_n


def test_the_grip_follows_the_load_not_the_hands_strength(taken):
    """Held still at rest, the contacts' total normal force is what the load needs with the
    person's margin (``GRIP_MIN_N + GRIP_PER_LOAD * W``), not the ~100 N of the hand's full
    strength, and still more than the weight."""
    from robot_handover.sim.person.behaviour import GRIP_LEVER_M, GRIP_MIN_N, GRIP_PER_LOAD

    rig = taken
    rig.run_until(lambda r: r.person.state == "rest", float(rig.data.time) + 3.0)
    rig.run_until(lambda r: False, float(rig.data.time) + 0.3)
    sums = []
    for _ in range(100):
        rig.step()
        sums.append(float(np.sum(rig.load().forces_n)))
    T_tool, p_palm = rig.T_world_tool(), rig.T_world_palm()[:3, 3]
    centre = T_tool[:3, :3] @ rig.person.tool_points.mean(axis=0) + T_tool[:3, 3]
    lever = float(np.hypot(*(centre - p_palm)[:2]))
    target = GRIP_MIN_N + GRIP_PER_LOAD * rig.weight_n * (1.0 + lever / GRIP_LEVER_M)
    assert target < 30.0  # the screwdriver's need, far below the hand's ~100 N
    assert rig.weight_n < np.median(sums) < 1.5 * target, (np.median(sums), target)


def test_a_pad_off_the_tool_for_a_tick_is_no_release_felt():
    """Mid-take, a giver whose fingers leave the tool for one tick still holds as the person
    feels it; gone for longer than the grip reflex's latency, it has let go."""
    from robot_handover.sim.person.behaviour import GIVER_LET_GO_FELT_S, PersonSense

    rig = make_rig()
    assert rig.run_until(lambda r: r.person.state == "take", 8.0), rig.person.state
    t = float(rig.data.time)

    def sense(dt: float, holding: bool) -> PersonSense:
        return PersonSense(t + dt, rig.T_world_tool(), True, holding, None, rig.T_world_palm(), rig.load())

    rig.person.command(sense(0.002, False))
    assert rig.person.state == "take"
    rig.person.command(sense(0.004 + GIVER_LET_GO_FELT_S, False))
    assert rig.person.state == "carry"


def test_the_hand_holds_a_hammer_by_its_handle_2_s_after_the_giver_has_gone():
    """A tool whose weight acts far out from the hand (the hammer's head) stays in it. (On this
    bench it does without ``GRIP_LEVER_M`` too; in the cell, physical hammer seeds 5 and 6 at a
    fixed budget turned out of the hand without it and are handed over with it.)"""
    rig = make_rig("hammer")
    _let_go_once_half_taken(rig)
    z0 = float(rig.data.xpos[rig.tool_body][2])
    rig.run_until(lambda r: False, float(rig.data.time) + 2.0)
    assert np.linalg.norm(rig.T_world_tool()[:3, 3] - rig.T_world_palm()[:3, 3]) < 0.25, "the hammer left the hand"
    assert float(rig.data.xpos[rig.tool_body][2]) > z0 - 0.15
    assert rig.load().holds(rig.weight_n)

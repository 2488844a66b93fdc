"""Robot-receiver contacts against the ISO/TS 15066 body model: regions, transient and
quasi-static limits, the record's figures, and the episode failing on a contact over them."""

from __future__ import annotations

import numpy as np
import pytest

from robot_handover.episode.failures import FAILURES
from robot_handover.sim.contact_limits import (PRESSURE_AREA_CM2, REGION_LIMITS, TRANSIENT_FACTOR, TRANSIENT_MAX_S,
                                               ContactTally, region_of_body)

DT = 0.002


@pytest.mark.parametrize("name, region", [
    ("receiver/palm", "palm"), ("receiver/index3", "finger_pad"), ("receiver/middle1", "finger_joint"),
    ("receiver/thumb1", "thenar"), ("receiver/torso", "chest"), ("person/ffdistal", "finger_pad"),
    ("person/thdistal", "finger_pad"), ("person/mfproximal", "finger_joint"), ("person/lfmetacarpal", "palm"),
    ("person/thbase", "thenar"), ("person/forearm", "forearm"), ("person/something", "hand_back"),
])
def test_each_receiver_body_has_its_body_model_region(name: str, region: str) -> None:
    assert region_of_body(name) == region
    assert region in REGION_LIMITS


def test_the_hand_limits_are_those_of_the_standard() -> None:
    """ISO/TS 15066 Table A.2, the lower of the two hands: 140 N on the hand and fingers,
    260 N/cm^2 on the palm, 270 on the index finger pad."""
    assert REGION_LIMITS["palm"].force_n == 140.0 and REGION_LIMITS["palm"].pressure_n_cm2 == 260.0
    assert REGION_LIMITS["finger_pad"].pressure_n_cm2 == 270.0
    assert TRANSIENT_FACTOR == 2.0 and TRANSIENT_MAX_S == 0.5


def test_a_light_brief_touch_is_counted_but_within_the_limits() -> None:
    tally = ContactTally()
    t = 0.0
    for k in range(50):  # 0.1 s at 5 N on the palm, then nothing
        t += DT
        assert tally.update(t, DT, {"palm": 5.0} if k < 25 else {}) == ""
    s = tally.summary()
    assert s["robot_receiver_contacts"] == 1.0
    assert s["robot_receiver_contact_s"] == pytest.approx(25 * DT)
    assert s["contact_peak_n_palm"] == 5.0
    assert s["robot_receiver_contact_peak_pressure_n_cm2"] == pytest.approx(5.0 / PRESSURE_AREA_CM2)
    assert s["robot_receiver_contact_limit_share"] == pytest.approx(5.0 / 140.0)
    assert tally.over_limit == ""


def test_a_transient_contact_may_reach_twice_the_quasi_static_limit_a_lasting_one_may_not() -> None:
    """150 N on the palm: within the transient 280 N for the first 0.5 s, over the
    quasi-static 140 N once the contact has lasted that long (a clamp)."""
    tally = ContactTally()
    t, first = 0.0, ""
    for _ in range(int(round(0.6 / DT))):
        t += DT
        why = tally.update(t, DT, {"palm": 150.0})
        if why and not first:
            first, t_first = why, t
    assert first and "quasi-static" in first and "palm" in first
    assert t_first == pytest.approx(TRANSIENT_MAX_S, abs=2 * DT)
    assert tally.over_limit == first


def test_a_transient_contact_above_twice_the_limit_fails_at_once() -> None:
    tally = ContactTally()
    assert tally.update(DT, DT, {"finger_pad": 10.0, "chest": 300.0})  # chest: 280 N transient force
    assert "chest" in tally.over_limit and "transient" in tally.over_limit


def test_separate_touches_are_separate_contacts_a_chattering_one_is_one() -> None:
    tally = ContactTally()
    t = 0.0
    for k in range(150):  # touches of 6 ms every 0.1 s
        t += DT
        tally.update(t, DT, {"finger_joint": 1.0} if k % 50 < 3 else {})
    assert tally.summary()["robot_receiver_contacts"] == 3.0
    chatter = ContactTally()
    for k in range(100):  # on and off every other tick for 0.2 s
        chatter.update(k * DT, DT, {"palm": 1.0} if k % 2 == 0 else {})
    assert chatter.summary()["robot_receiver_contacts"] == 1.0


def test_the_failure_is_in_the_taxonomy() -> None:
    assert "contact_over_limit" in FAILURES


class _IntoTheGripper:
    """A receiver who puts the palm onto the robot's gripper (a test of the instrument)."""

    def __init__(self, cell) -> None:
        self.cell = cell

    def reset(self, rng, p_world_palm_start, p_world_handover, t0) -> None:
        self.p0 = np.asarray(p_world_palm_start, float)

    def command(self, t, sense):
        from robot_handover.sim.receiver import ReceiverCommand

        tcp = self.cell.data.site_xpos[self.cell._tcp_site].copy()
        s = min(1.0, t / 0.3)
        return ReceiverCommand(self.p0 + s * (tcp - self.p0), False)


def test_the_cell_monitor_measures_a_contact_of_the_robot_with_the_receivers_hand() -> None:
    """The palm driven into the robot's gripper: the monitor counts the contact, names the
    region and its force, and reports it as a contact with the receiver."""
    from robot_handover.sim.cell import CellConfig, SimCell
    from robot_handover.sim.truth import SimMonitor
    from robot_handover.tools import get_tool

    cell = SimCell(get_tool("screwdriver"), CellConfig(depth_noise=False), seed=0)
    cell.behaviour = _IntoTheGripper(cell)
    cell.behaviour.reset(None, cell.p_world_palm.copy(), None, 0.0)
    mon = SimMonitor(cell)
    q = cell.joint_state().q.copy()
    violation = None
    for _ in range(400):
        cell.command_joints(q)
        cell.step()
        mon.sample()
        violation = violation or mon.violation()
    s = mon.summary()
    assert violation is not None and violation[0] in ("contact_with_receiver", "contact_over_limit")
    assert s["robot_receiver_contacts"] >= 1.0
    assert s["robot_receiver_contact_s"] > 0.0
    assert s["robot_receiver_contact_peak_n"] > 0.0
    assert any(k.startswith("contact_peak_n_") for k in s)

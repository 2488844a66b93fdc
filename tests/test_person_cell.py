"""The cell with the physical receiver: selected by ``CellConfig.hand``; the person's hand
rests open at its place, the proxy's bodies neither collide nor show, and nothing holds the
tool but the robot (the cell's episodes: ``handover batch --hand physical``)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

pytest.importorskip("gymnasium_robotics", reason="the physical hand needs the 'person' extra")

from robot_handover.sim.cell import CellConfig, SimCell, make_cell  # noqa: E402
from robot_handover.tools import get_tool  # noqa: E402


@pytest.fixture(scope="module")
def cell():
    c = make_cell(get_tool("screwdriver"), replace(CellConfig(), hand="physical", depth_noise=False), "left-hand", seed=3)
    yield c
    c.close()


def test_the_hand_kind_selects_the_cell(cell):
    assert type(cell).__name__ == "PhysicalHandCell" and cell.profile.side == "left"
    with pytest.raises(ValueError, match=r"unknown receiver hand 'robotic'; valid: \('proxy', 'physical'\)"):
        make_cell(get_tool("screwdriver"), replace(CellConfig(), hand="robotic"))
    with pytest.raises(KeyError, match="valid"):
        make_cell(get_tool("screwdriver"), replace(CellConfig(), hand="physical"), "clumsy")


def test_the_person_rests_open_and_holds_nothing(cell):
    m = cell.model
    proxy = [g for g in range(m.ngeom) if m.geom(g).name.startswith("receiver/")]
    assert proxy and all(m.geom_contype[g] == 0 and m.geom_conaffinity[g] == 0 for g in proxy)
    for _ in range(100):
        cell.step()
    hand = cell.receiver_hand()
    assert hand.valid and hand.keypoints_world.shape == (21, 3) and np.all(np.isfinite(hand.keypoints_world))
    # The palm stays at its rest within the arm's compliance.
    assert np.linalg.norm(cell.truth_T_world_palm()[:3, 3] - cell.person.T_world_rest[:3, 3]) < 0.005
    assert np.allclose(cell.truth_receiver_load_n(), 0.0) and not cell.truth_receiver_holds()
    assert cell.person.state == "wait" and cell.first_robot_receiver_contact is None
    assert not cell.truth_tool_dropped()


def test_the_person_is_its_own_object_that_the_cell_steps(cell):
    from robot_handover.sim.person.physical_hand import PhysicalHand

    r = cell.receiver
    assert isinstance(r, PhysicalHand) and cell.person is r.person and cell.profile is r.profile
    assert cell.p_world_palm is r.p_world_palm and cell.hand_spec is r.hand_spec
    # The cell's tick steps the person, once a control period, with the cell as its world.
    stepped = []
    step = r.step
    r.step = lambda world: (stepped.append(world), step(world))
    try:
        for _ in range(20):
            cell.step()
    finally:
        del r.step
    assert len(stepped) == 20 and all(w is cell for w in stepped)
    assert cell.hand_load() is r.load(cell.tick) and cell.receiver_grasp_failure is None

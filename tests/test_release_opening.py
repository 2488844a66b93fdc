"""The release that keeps the hand's finger in place (planning.release_opening): the rule,
the planner's retreat that models it, and an episode in the cell where the opening finger
used to swing into the receiver's palm (the metal spoon grasped along its axis)."""

from __future__ import annotations

import mujoco
import numpy as np
from scipy.spatial.transform import Rotation

from robot_handover.eval.scenarios import run_scenario
from robot_handover.eval.studies.presentation_study import Cell, ContactMonitor, PresentationStudyConfig, scenario_for
from robot_handover.geometry import make_T
from robot_handover.planning.presentation import PresentationConfig, release_and_retract_way, retract_way
from robot_handover.planning.receiver_hand import HandleGeometry
from robot_handover.planning.release_opening import RELEASE_FREE_M, release_shift, release_shift_direction
from robot_handover.tools import get_tool

#: A TCP at the origin with its closing axis (y) along world x.
T_TCP = make_T(np.array([[0.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]), np.zeros(3))


def test_the_tcp_moves_away_from_a_palm_beyond_a_pad_along_the_closing_axis():
    y = T_TCP[:3, 1]
    # handle along the closing axis, palm 60 mm out past the pad (width 48 mm): move away
    d = release_shift_direction(T_TCP, 0.06 * y, y, 0.048)
    np.testing.assert_allclose(d, -y, atol=1e-12)
    d = release_shift_direction(T_TCP, -0.06 * y + np.array([0.0, 0.0, 0.01]), -y, 0.048)
    np.testing.assert_allclose(d, y, atol=1e-12)
    # half the opening gained beyond the first 2 mm: 48 -> 85 mm moves the TCP 17.5 mm,
    # the near pad ends 1 mm off where it was (off the tool), not 18.5 mm
    s = release_shift(d, 0.048, 0.085)
    assert np.isclose(np.linalg.norm(s), 0.0175)
    near_pad_before = -0.5 * 0.048 * y
    near_pad_after = s - 0.5 * 0.085 * y
    np.testing.assert_allclose(near_pad_after, near_pad_before - 0.001 * y, atol=1e-12)
    assert np.all(release_shift(d, 0.048, 0.040) == 0.0)  # closing gains nothing
    # both pads leave the tool first: the TCP starts slowly (no velocity step), continuous
    # in value and slope where the blend ends
    assert np.linalg.norm(release_shift(d, 0.048, 0.0485)) < 0.0001
    g = 2 * RELEASE_FREE_M
    a, b = release_shift(d, 0.048, 0.048 + g - 1e-7), release_shift(d, 0.048, 0.048 + g + 1e-7)
    assert np.linalg.norm(b - a) < 1e-7


def test_grasps_across_the_handle_and_an_unseen_palm_keep_the_tcp_in_place():
    y, x = T_TCP[:3, 1], T_TCP[:3, 0]
    # the handle runs across the closing axis (the usual top-down grasp): no shift even
    # with the palm off to the side
    assert not np.any(release_shift_direction(T_TCP, 0.06 * y + 0.1 * x, x, 0.02))
    # the palm between the pads, or lost by the tracker
    assert not np.any(release_shift_direction(T_TCP, 0.01 * y, y, 0.048))
    assert not np.any(release_shift_direction(T_TCP, np.full(3, np.nan), y, 0.048))


def test_the_planned_retreat_starts_from_the_shifted_pose_only_for_the_along_grasp():
    spoon = get_tool("metal_spoon")
    hg = HandleGeometry.of(spoon)
    cfg = PresentationConfig()
    base = np.zeros(3)
    # the handle's axis (toward the bowl) along the TCP's closing axis y, its centre 90 mm
    # from the TCP on the -y side: the hand on it lies beyond the -y pad
    T_tcp = make_T(np.eye(3), np.array([0.3, 0.5, 1.0]))
    R_tool = Rotation.align_vectors([[0.0, 1.0, 0.0]], [hg.axis])[0].as_matrix()
    T_tool = make_T(R_tool, T_tcp[:3, 3] - R_tool @ hg.center + np.array([0.0, -0.09, 0.0]))
    body = np.array([0.3, 1.0, 1.2])
    way = release_and_retract_way(T_tcp, T_tool, hg, body, None, 0.048, base, cfg)
    plain = retract_way(T_tcp, base, cfg)
    assert len(way) == len(plain) + 1
    shift = way[0][0][:3, 3] - T_tcp[:3, 3]
    assert np.isclose(np.linalg.norm(shift), 0.5 * (cfg.gripper_open_width_m - 0.048 - RELEASE_FREE_M))
    # away from the hand on the handle
    p_hand = T_tool[:3, :3] @ hg.center + T_tool[:3, 3]
    assert np.dot(shift, p_hand - T_tcp[:3, 3]) < 0.0
    # without the receiver's hand (no handle geometry) the retreat is the plain one
    assert len(release_and_retract_way(T_tcp, T_tool, None, None, None, 0.048, base, cfg)) == len(plain)


class _PalmGap(ContactMonitor):
    """Records the least distance between the receiver's palm and the gripper's geoms while
    the receiver holds the tool."""

    def __init__(self, cell) -> None:
        super().__init__(cell)
        m = cell.model
        self.palm = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "receiver/palm_geom")
        self.gripper = [g for g in range(m.ngeom)
                        if (mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, m.geom_bodyid[g]) or "").startswith("gripper/")
                        and m.geom_contype[g] | m.geom_conaffinity[g]]
        self.gaps: list[float] = []

    def sample(self) -> dict[str, float]:
        s = super().sample()
        c = self.cell
        if c.truth_receiver_holds():
            ft = np.zeros(6)
            self.gaps.append(min(mujoco.mj_geomDistance(c.model, c.data, self.palm, g, 0.05, ft) for g in self.gripper))
        return s


def test_the_spoon_is_released_without_the_finger_swinging_into_the_palm():
    monitors: list[_PalmGap] = []

    def factory(cell):
        monitors.append(_PalmGap(cell))
        return monitors[-1]

    cell = Cell("metal_spoon", "stir")
    res = run_scenario(scenario_for(cell, "task", 0, PresentationStudyConfig()), None, plots=False,
                       monitor_factory=factory).result
    assert res.success, (res.failure, res.failure_detail)
    assert any(e["event"] == "release_shift" for e in res.events)
    gaps = np.asarray(monitors[-1].gaps)
    assert gaps.size > 100
    # the palm took the handle 8 mm short of the gripper (the planner's least gap, less the
    # tool's settling); opening in place would have closed it to 0 (measured: contact)
    assert float(gaps.min()) > 0.003

"""The proxy receiver's own rule for taking a handle (sim/person/proxy_grasp.py): the palm on
the handle's free part, clear of a gripper on the handle and on the handle at the butt; the
seeded per-receiver variation within its documented spread, drawn from its own generator;
the receiver's own expected handover place; bad input refused by name."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from robot_handover.geometry import R_from_axis_angle, make_T
from robot_handover.sim.cell import SimCell
from robot_handover.sim.person import proxy_grasp as pg
from robot_handover.sim.person.behaviour import CLEARANCE_M
from robot_handover.sim.person.handover_place import expected_handover_place
from robot_handover.tools import get_tool
from robot_handover.tools.model import ToolModel, ToolPart

BODY = np.array([0.5, 0.95, 1.2])


def _pose() -> np.ndarray:
    return make_T(R_from_axis_angle([0, 0, 1], 0.4), [0.4, 0.5, 1.0])


def _gripper_on(h: pg.ProxyHandle, T: np.ndarray, t_from: float, length: float = 0.04) -> np.ndarray:
    """Points (N, 3) of a gripper closed around the handle's axis from ``t_from`` [m] on:
    rings from the handle's surface out to 3 cm beyond it."""
    o, a = h.seen.world(T)
    u = np.cross(a, [0.0, 0.0, 1.0])
    u /= np.linalg.norm(u)
    v = np.cross(a, u)
    pts = [o + a * t + r * (np.cos(phi) * u + np.sin(phi) * v)
           for t in np.linspace(t_from, t_from + length, 9)
           for phi in np.linspace(0, 2 * np.pi, 12, endpoint=False)
           for r in (h.seen.radius_m + 0.002, h.seen.radius_m + 0.03)]
    return np.asarray(pts)


def _along(h: pg.ProxyHandle, T: np.ndarray, p: np.ndarray) -> float:
    o, a = h.seen.world(T)
    return float((p - o) @ a)


def test_the_palm_lies_on_the_free_part_clear_of_a_gripper_on_the_handle():
    h = pg.ProxyHandle.of(get_tool("hammer"))
    T = _pose()
    o, a = h.seen.world(T)
    t_g = h.seen.t_lo_m + 0.15  # the gripper closed on the handle, 15 cm from the butt
    P = _gripper_on(h, T, t_g)
    free = pg.free_end_m(h, T, P)
    assert free == pytest.approx(t_g - CLEARANCE_M, abs=1e-9)
    for seed in range(30):
        T_palm = pg.palm_pose(T, h, pg.style_for_seed(seed), BODY, free)
        t_c = _along(h, T, T_palm[:3, 3])
        # the hand's thumb side ends the clearance short of the gripper, its little-finger
        # side lies on the handle
        assert t_c + pg.THUMB_SIDE_REACH_M <= t_g - CLEARANCE_M + 1e-9
        assert t_c - pg.LITTLE_SIDE_REACH_M >= h.seen.t_lo_m - 1e-9
        # every gripper point lies ahead of the hand's reach along the handle
        assert np.min((P - o) @ a) - (t_c + pg.THUMB_SIDE_REACH_M) >= CLEARANCE_M - 1e-9
        # the palm against the handle: y along it toward the functional end, its centre its
        # half thickness (13 mm) and 2 mm out from the surface, no farther than the radius
        R = T_palm[:3, :3]
        assert R[:, 1] @ a == pytest.approx(1.0, abs=1e-12)
        np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
        d = T_palm[:3, 3] - o
        radial = np.linalg.norm(d - (d @ a) * a)
        assert 0.013 + 0.002 < radial <= h.seen.radius_m + 0.013 + 0.002 + 1e-9


def test_the_free_part_is_the_whole_handle_without_a_gripper_near_it():
    h = pg.ProxyHandle.of(get_tool("hammer"))
    T = _pose()
    o, a = h.seen.world(T)
    assert pg.free_end_m(h, T, None) == h.seen.t_hi_m
    far = _gripper_on(h, T, h.seen.t_lo_m + 0.05) + 0.2 * np.cross(a, [0.0, 0.0, 1.0])  # 20 cm beside the axis
    beyond_butt = _gripper_on(h, T, h.seen.t_lo_m - 0.08)  # holding nothing of the handle
    assert pg.free_end_m(h, T, far) == h.seen.t_hi_m
    assert pg.free_end_m(h, T, beyond_butt) == h.seen.t_hi_m
    # the middle of the room the hand has on the whole handle, moved by the style
    style = pg.ProxyGraspStyle(0.004, 0.0)
    lo, hi = h.seen.t_lo_m + pg.LITTLE_SIDE_REACH_M, h.seen.t_hi_m - pg.THUMB_SIDE_REACH_M
    t_c = _along(h, T, pg.palm_pose(T, h, style, BODY, h.seen.t_hi_m)[:3, 3])
    assert t_c == pytest.approx(0.5 * (lo + hi) + 0.004, abs=1e-9)


def test_a_free_part_too_short_keeps_the_palm_clear_but_on_the_handle():
    h = pg.ProxyHandle.of(get_tool("hammer"))
    T = _pose()
    s = h.seen
    # room for less than the whole hand: the palm keeps clear of the gripper, overhanging the butt
    free = s.t_lo_m + 0.07
    assert pg.palm_centre_along_m(h, free, pg.ProxyGraspStyle(0.01, 0.0)) == pytest.approx(free - pg.THUMB_SIDE_REACH_M)
    # no room at all: the palm centre stays at the butt's end of the handle
    assert pg.palm_centre_along_m(h, s.t_lo_m + 0.03, pg.ProxyGraspStyle()) == pytest.approx(s.t_lo_m)


def test_the_palm_faces_the_handle_from_the_body_turned_by_the_style():
    h = pg.ProxyHandle.of(get_tool("screwdriver"))
    T = _pose()
    o, a = h.seen.world(T)
    R0 = pg.palm_orientation(T, h, BODY)
    v = o - BODY
    v_perp = (v - (v @ a) * a) / np.linalg.norm(v - (v @ a) * a)
    np.testing.assert_allclose(R0[:, 2], v_perp, atol=1e-12)
    R1 = pg.palm_orientation(T, h, BODY, np.radians(4.0))
    assert np.degrees(np.arccos(np.clip(R0[:, 2] @ R1[:, 2], -1, 1))) == pytest.approx(4.0, abs=1e-9)
    np.testing.assert_allclose(R1[:, 1], a, atol=1e-12)
    # a body nearly on the handle's axis: the palm comes from above
    R_up = pg.palm_orientation(T, h, o - 0.5 * a + np.array([0, 0, 0.01]))
    assert R_up[2, 2] < -0.99


def test_the_variation_is_seeded_and_within_its_documented_spread():
    assert pg.ALONG_SPREAD_M == 0.010 and pg.ROLL_SPREAD_RAD == pytest.approx(np.radians(5.0))
    assert pg.style_for_seed(3) == pg.style_for_seed(3)
    styles = [pg.style_for_seed(s) for s in range(200)]
    assert len({(x.along_offset_m, x.palm_roll_rad) for x in styles}) == 200
    along = np.array([x.along_offset_m for x in styles])
    roll = np.array([x.palm_roll_rad for x in styles])
    assert np.all(np.abs(along) <= pg.ALONG_SPREAD_M) and np.all(np.abs(roll) <= pg.ROLL_SPREAD_RAD)
    # uniform over the spread: both ends are reached
    assert along.min() < -0.8 * pg.ALONG_SPREAD_M and along.max() > 0.8 * pg.ALONG_SPREAD_M
    assert roll.min() < -0.8 * pg.ROLL_SPREAD_RAD and roll.max() > 0.8 * pg.ROLL_SPREAD_RAD


@pytest.fixture(scope="module")
def cell():
    c = SimCell(get_tool("hammer"))
    yield c
    c.close()


def test_the_cell_draws_the_variation_from_its_own_generator(cell):
    """Same seed, same placement; another seed, another one within the spread; the cell's
    other draws (tool pose, resting palm) are the ones the seed gave before."""
    along = {}
    for seed in (4, 9, 4):
        cell.reset(seed)
        rng = np.random.default_rng(seed)
        c = cell.config
        rng.uniform(-1, 1, 2)
        yaw = c.tool_yaw_rad + rng.uniform(-1, 1) * c.tool_yaw_range_rad
        rest = np.asarray(c.hand_rest_m) + rng.uniform(-1, 1, 3) * np.asarray(c.hand_rest_range_m)
        assert cell.tool_yaw_rad == pytest.approx(yaw, abs=1e-15)
        np.testing.assert_allclose(cell.p_hand_rest, rest, atol=1e-15)
        assert cell.grasp_style == pg.style_for_seed(seed)
        T = cell.truth_T_world_tool()
        t = _along(cell.handle, T, cell.truth_palm_grasp_target())
        if seed in along:
            assert t == pytest.approx(along[seed], abs=1e-9)
        along[seed] = t
    assert along[4] != pytest.approx(along[9], abs=1e-4)
    assert abs(along[4] - along[9]) <= 2 * pg.ALONG_SPREAD_M + 1e-9


def test_the_cell_keeps_its_palm_clear_of_the_real_gripper(cell):
    """The handle held against the gripper's pads as the cell poses them: the receiver's palm
    target keeps its hand the clearance short of every gripper point near the handle."""
    cell.reset(0)
    h = cell.handle
    T_tcp = cell.truth_T_world_tcp()
    # the handle's axis against the approach, its functional end 4 cm past the TCP toward the
    # gripper's base: the pads lie over the handle's end
    ax = -T_tcp[:3, 2]
    v = np.cross(h.seen.axis, ax)
    ang = float(np.arctan2(np.linalg.norm(v), h.seen.axis @ ax))
    R_tool = R_from_axis_angle(v if np.linalg.norm(v) > 1e-9 else [1.0, 0, 0], ang)
    p_end = T_tcp[:3, 3] + 0.04 * ax
    T = make_T(R_tool, p_end - R_tool @ (h.seen.origin + h.seen.axis * h.seen.t_hi_m))
    P = cell.seen_giver_points()
    free = pg.free_end_m(h, T, P)
    assert free < h.seen.t_hi_m - 0.03 - CLEARANCE_M  # the pads over the handle bound its free part
    o, a = h.seen.world(T)
    d = P - o
    t = d @ a
    near = np.linalg.norm(d - np.outer(t, a), axis=1) < h.seen.radius_m + pg.NEAR_AXIS_M
    T_palm = pg.palm_pose(T, h, cell.grasp_style, cell.p_world_receiver_body, free)
    t_c = _along(h, T, T_palm[:3, 3])
    assert np.min(t[near]) - (t_c + pg.THUMB_SIDE_REACH_M) >= CLEARANCE_M - 1e-9
    assert t_c - pg.LITTLE_SIDE_REACH_M >= h.seen.t_lo_m - 1e-9


def test_the_receiver_expects_the_handover_midway_between_the_bodies(cell):
    cell.reset(2)
    p_shoulder = cell.data.xpos[cell.model.body("shoulder_link").id]
    np.testing.assert_allclose(cell.p_world_handover_expected, 0.5 * (p_shoulder + cell.p_world_receiver_body),
                               atol=1e-12)
    np.testing.assert_allclose(expected_handover_place([0, 0, 1.0], [1.0, 2.0, 1.2]), [0.5, 1.0, 1.1])


def test_bad_input_is_refused_by_name():
    box = trimesh.creation.box([0.1, 0.03, 0.03])
    brick = ToolModel(name="brick", parts=(ToolPart("body", box, role="functional"),), mass_kg=0.2,
                      com_tool_m=np.zeros(3), inertia_com_kgm2=np.eye(3) * 1e-4)
    with pytest.raises(ValueError, match=r"brick.*no part with role 'handle'.*body"):
        pg.ProxyHandle.of(brick)
    with pytest.raises(ValueError, match="along_offset_m must be finite"):
        pg.ProxyGraspStyle(float("nan"), 0.0)
    with pytest.raises(ValueError, match="palm_roll_rad must be finite"):
        pg.ProxyGraspStyle(0.0, float("inf"))
    with pytest.raises(ValueError, match=r"finite \(3,\) points"):
        expected_handover_place([0.0, 0.0], [1.0, 1.0, 1.0])

"""The simulated cell: the model compiles and steps, the sensors read physical values,
the IK reaches what it claims, the receiver proxy behaves."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from robot_handover.kinematics.ik import DampedLeastSquaresIK
from robot_handover.geometry import R_from_axis_angle, angle_between_rotations, make_T
from robot_handover.robot import description as rd
from robot_handover.sim import receiver as rx
from robot_handover.sim.cell import CellConfig, SimCell
from robot_handover.tools import get_tool

G = 9.81


@pytest.fixture(scope="module")
def cell() -> SimCell:
    return SimCell(get_tool("screwdriver"), seed=0)


def test_model_compiles_and_steps(cell: SimCell) -> None:
    t0 = cell.time()
    for _ in range(50):
        cell.step()
    assert cell.time() == pytest.approx(t0 + 50 * cell.control_dt)
    assert np.all(np.isfinite(cell.data.qpos))


def test_wrist_sensor_reads_the_gripper_weight_at_rest(cell: SimCell) -> None:
    # The flange carries the gripper's subtree: the wrist force is its weight, pointing down.
    m = cell.model
    mass = m.body_subtreemass[m.body(rd.GRIPPER_PREFIX + "base_mount").id]
    for _ in range(100):
        cell.step()
    f = cell.wrist_wrench().force
    assert f[2] == pytest.approx(-mass * G, rel=0.02)
    assert np.linalg.norm(f[:2]) < 0.02 * mass * G


def test_tool_rests_on_the_table_where_the_seed_put_it(cell: SimCell) -> None:
    T = cell.truth_T_world_tool()
    c = cell.config
    assert abs(T[0, 3] - c.tool_xy_m[0]) <= c.tool_xy_range_m[0] + 0.01
    assert abs(T[1, 3] - c.tool_xy_m[1]) <= c.tool_xy_range_m[1] + 0.01
    # Lying z-up: the tool's z axis is vertical, its lowest point on the table top.
    assert T[2, 2] == pytest.approx(1.0, abs=0.01)
    zmin = cell.tool.bounds_m()[0, 2]
    assert T[2, 3] + zmin == pytest.approx(c.scene.table_height_m, abs=0.003)


def test_seed_changes_tool_pose_and_receiver_and_is_reproducible() -> None:
    tool = get_tool("screwdriver")
    a, b, a2 = SimCell(tool, seed=1), SimCell(tool, seed=2), SimCell(tool, seed=1)
    assert not np.allclose(a.truth_T_world_tool(), b.truth_T_world_tool(), atol=1e-3)
    assert not np.allclose(a.p_hand_rest, b.p_hand_rest)
    np.testing.assert_allclose(a.truth_T_world_tool(), a2.truth_T_world_tool(), atol=1e-12)
    np.testing.assert_allclose(a.p_hand_rest, a2.p_hand_rest)


def test_the_receiver_is_its_own_object_that_the_cell_steps() -> None:
    from robot_handover.sim.cell_receiver import ProxyHand

    c = SimCell(get_tool("screwdriver"), seed=3)
    r = c.receiver
    assert isinstance(r, ProxyHand) and c.behaviour is r.behaviour
    assert c.p_world_palm is r.p_world_palm and c.p_hand_rest is r.p_hand_rest and c.grasp_style is r.grasp_style
    # The cell's tick steps the receiver, once a control period, with the cell as its world.
    stepped = []
    step = r.step
    r.step = lambda world: (stepped.append(world), step(world))
    for _ in range(20):
        c.step()
    assert len(stepped) == 20 and all(w is c for w in stepped)
    # The cell's names write the receiver's state (the physical-hand cell and tests set them).
    c.p_world_palm = np.zeros(3)
    assert np.array_equal(r.p_world_palm, np.zeros(3))


def test_gripper_opening_spans_the_2f85_stroke() -> None:
    c = SimCell(get_tool("screwdriver"), seed=0)
    assert c.gripper_state().opening_m == pytest.approx(rd.GRIPPER_MAX_OPENING_M, abs=0.003)
    c.command_gripper(1.0)
    for _ in range(400):
        c.step()
    assert c.gripper_state().opening_m < 0.002


def test_camera_frame_is_a_consistent_pinhole_view(cell: SimCell) -> None:
    f = cell.camera_frame()
    w, h = cell.config.scene.camera_resolution
    assert f.rgb.shape == (h, w, 3) and f.depth.shape == (h, w)
    # The table top lies in view: back-project the centre pixel's depth and check its height.
    u, v = w // 2, h // 2
    z = f.depth[v, u]
    assert 0.3 < z < 2.0
    p_cam = np.array([(u - f.intrinsics.cx) / f.intrinsics.fx * z, (v - f.intrinsics.cy) / f.intrinsics.fy * z, z])
    p_world = f.T_world_camera[:3, :3] @ p_cam + f.T_world_camera[:3, 3]
    assert p_world[2] == pytest.approx(cell.config.scene.table_height_m, abs=0.01)


def test_ik_solves_reachable_poses_to_tolerance(cell: SimCell) -> None:
    ik = DampedLeastSquaresIK(cell.kinematics())
    rng = np.random.default_rng(0)
    for _ in range(5):
        p = np.array([rng.uniform(0.35, 0.6), rng.uniform(-0.3, 0.3), rng.uniform(0.85, 1.1)])
        R = np.diag([1.0, -1.0, -1.0]) @ R_from_axis_angle([0, 0, 1], rng.uniform(-1, 1))
        res = ik.solve(make_T(R, p))
        assert res.ok
        T = ik.fk(res.q)
        assert np.linalg.norm(T[:3, 3] - p) < 1e-3
        assert angle_between_rotations(T[:3, :3], R) < 1e-2


def test_ik_reports_an_unreachable_pose(cell: SimCell) -> None:
    ik = DampedLeastSquaresIK(cell.kinematics())
    res = ik.solve(make_T(np.diag([1.0, -1.0, -1.0]), [1.6, 0.0, 1.0]))
    assert not res.ok and res.pos_err_m > 0.3


def test_hand_keypoints_follow_the_palm_and_the_palm_centre_is_inside_the_palm() -> None:
    T = make_T(R_from_axis_angle([0, 0, 1], 0.7), [0.4, 0.5, 1.0])
    kp, frames = rx.hand_chain(T, 0.0)
    assert kp.shape == (21, 3) and len(frames) == 15
    centre = kp[[0, 1, 5, 9, 13, 17]].mean(axis=0)
    local = T[:3, :3].T @ (centre - T[:3, 3])
    hx, hy, hz = rx.PALM_HALF_EXTENTS
    assert abs(local[0]) < hx and abs(local[1]) < hy and abs(local[2]) < hz
    # Closing curls the finger tips toward the palm normal (+z of the palm).
    kp_closed, _ = rx.hand_chain(T, rx.CURL_CLOSED)
    tip_flat = T[:3, :3].T @ (kp[8] - T[:3, 3])
    tip_closed = T[:3, :3].T @ (kp_closed[8] - T[:3, 3])
    assert tip_closed[2] > tip_flat[2] + 0.03


def test_bad_joint_command_is_refused(cell: SimCell) -> None:
    with pytest.raises(ValueError, match="6 finite"):
        cell.command_joints(np.array([0.0, np.nan, 0, 0, 0, 0]))

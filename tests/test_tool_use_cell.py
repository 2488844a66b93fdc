"""The tool-use cell: a bare-hand skill and a tool trial with eq 10 from noisy pairs (MuJoCo)."""

import numpy as np

from robot_handover.episode.tool_use import motion
from robot_handover.episode.tool_use.executor import execute, execute_no_tool
from robot_handover.episode.tool_use.kinematics import TableAwareIK
from robot_handover.planning.tool_use.selection import ToolNeed, select_tool
from robot_handover.robot.interface import RobotCell
from robot_handover.robot.tool_use import ToolUseWorld
from robot_handover.sim.tool_use.cell import ToolUseCell
from robot_handover.sim.tool_use.clouds import PresentedClouds
from robot_handover.sim.tool_use.scene import ToolUseSceneConfig, slot_pose
from robot_handover.sim.tool_use.tools import l_hook, plate, stick


def test_the_old_paths_re_export_the_executor_and_the_kinematics():
    from robot_handover.episode.tool_use import executor, kinematics
    from robot_handover.sim.tool_use import executor as old_executor, kinematics as old_kinematics

    for name in ("ExecutorConfig", "ExecutionResult", "execute", "execute_no_tool", "execute_with_tool", "run_skill_path"):
        assert getattr(old_executor, name) is getattr(executor, name), name
    for name in ("Q_SEEDS", "TableAwareIK", "reach_ik", "robot_kinematics"):
        assert getattr(old_kinematics, name) is getattr(kinematics, name), name


def test_the_cell_is_a_robot_cell_with_the_tool_use_extension():
    cell = ToolUseCell([], np.array([0.5, 0.05]), np.array([0.72, 0.05]))
    assert isinstance(cell, RobotCell) and isinstance(cell, ToolUseWorld)
    assert cell.control_dt == cell.model.opt.timestep
    t0, q0 = cell.time(), cell.joint_state().q_cmd
    # One step is one control period; a hold keeps the command and ticks round(d / dt) periods.
    cell.step()
    assert np.isclose(cell.time() - t0, cell.control_dt)
    motion.hold(cell, 0.01)
    assert np.isclose(cell.time() - t0, 6 * cell.control_dt)
    assert np.array_equal(cell.joint_state().q_cmd, q0)
    assert not cell.receiver_hand().valid and cell.gripper_state().command == 0.0
    cell.close()


def test_bare_hand_push_forward_reaches_goal_within_2cm():
    cell = ToolUseCell([], np.array([0.5, 0.05]), np.array([0.72, 0.05]))
    res = execute_no_tool(cell, "push_forward", TableAwareIK())
    assert res.ik_ok
    # Issue: object within 2 cm of the goal; it moved the full 22 cm.
    assert res.final_distance_m <= 0.02, res.final_distance_m
    assert res.object_moved_m > 0.18


def test_rake_pull_back_with_eq10_from_noisy_pairs_and_no_motion_without_a_tool():
    tools = [l_hook("rake", 0.6), stick("stick", 0.6), plate("plate")]
    poses = [slot_pose(ToolUseSceneConfig(), i, 0.1) for i in range(len(tools))]
    need = ToolNeed("pull_back", True, 0.4, None, 0.4)
    sel = select_tool(need, PresentedClouds(tools, poses, 0).clouds())
    assert sel.chosen_name == "rake"
    cell = ToolUseCell(list(zip(tools, poses)), np.array([1.2, 0.0]), np.array([0.95, 0.0]))
    res = execute(cell, need, sel, TableAwareIK())
    # Eq 10 from 12 pairs, tool point noise 1.5 mm/axis, hand 0.5 mm/axis: <= 5 mm (issue).
    assert res.tool_tip_error_m <= 0.005, res.tool_tip_error_m
    assert res.final_distance_m <= 0.02, res.final_distance_m
    # Bad input: nothing suitable -> the robot leaves the object where it is.
    bad = select_tool(ToolNeed("pull_back", True, 0.9, None, 0.9), PresentedClouds(tools, poses, 0).clouds())
    cell2 = ToolUseCell(list(zip(tools, poses)), np.array([1.2, 0.0]), np.array([0.95, 0.0]))
    r2 = execute(cell2, ToolNeed("pull_back", True, 0.9, None, 0.9), bad, TableAwareIK())
    assert r2.outcome == "unreachable_with_longest_tool" and not r2.moved_robot
    assert r2.object_moved_m < 1e-3


def test_a_via_point_out_of_reach_stops_the_arm_where_it_is():
    # The object 1.45 m out: the bare hand's first via-point lies ~0.5 m beyond the arm's
    # reach. The least-error posture of such a target can lie anywhere; the arm stays put.
    cell = ToolUseCell([], np.array([1.45, 0.0]), np.array([1.55, 0.0]))
    q0 = cell.joint_state().q.copy()
    res = execute_no_tool(cell, "push_forward", TableAwareIK())
    assert res.outcome == "unreachable_via_point" and not res.success and not res.ik_ok
    assert "out of reach" in res.message
    assert res.object_moved_m < 1e-3
    assert np.max(np.abs(cell.joint_state().q - q0)) < 0.01
    cell.close()

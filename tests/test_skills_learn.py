"""Learning from MuJoCo demonstrations (skills/learn.py, sim/demonstrations/) on a reduced set.

Reduced configuration: 6 demonstrations per task instead of the paper's 20; the
thresholds are the issue's (start orientation median <= 5 deg modulo the
contact-pose symmetry; contact area on the functional part >= 90 %).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import trimesh

from robot_handover.geometry.transforms import T_inv
from robot_handover.sim.demonstrations import DemoConfig, record_demonstrations
from robot_handover.skills.learn import keypoint_poses, learn_skill, start_orientation_errors, tool_cloud
from robot_handover.skills.tasks import get_task
from robot_handover.skills.types import (
    OTHER,
    POSE_CHANGE_GENERAL,
    POSE_CHANGE_SPECIFIC,
    SYMMETRY_CONTINUOUS,
    SYMMETRY_DISCRETE,
    SYMMETRY_NONE,
)
from robot_handover.tools.model import ToolModel, ToolPart
from robot_handover.tools.registry import get_tool

MAX_START_ERR_RAD = np.deg2rad(5.0)


def _learn(task: str, n: int):
    tool = get_tool(get_task(task).source_tool)
    demos = record_demonstrations(task, tool, DemoConfig(n_demos=n, seed=3, n_particles=10))
    return tool, demos, learn_skill(demos, tool)


@pytest.fixture(scope="module")
def screw():
    return _learn("screw", 6)


@pytest.fixture(scope="module")
def knock():
    return _learn("knock", 6)


def _functional_fraction(skill) -> float:
    roles = np.asarray(skill.source_part_roles)[skill.source_part_index[skill.contact_area.indices]]
    return float(np.mean(roles == "functional"))


def test_screw_skill(screw):
    tool, demos, skill = screw
    assert skill.task_type.category == POSE_CHANGE_SPECIFIC
    assert skill.task_type.goal_frame == "manipulandum"
    c = skill.contact_pose_class
    # A slotted screwdriver meets a slot two ways: angles 0 and pi about the screw axis (z).
    assert c.kind == SYMMETRY_DISCRETE and len(c.angles_rad) == 2
    assert abs(abs(c.angles_rad[0] - c.angles_rad[1]) - np.pi) < np.deg2rad(5)
    assert abs(c.axis_goal[2]) > np.cos(np.deg2rad(5))
    # The screwdriver points into the screw: tool x along -z of the screw.
    assert c.R_goal_tool_start[2, 0] < -np.cos(np.deg2rad(5))
    assert np.median(start_orientation_errors(skill, demos)) <= MAX_START_ERR_RAD
    assert _functional_fraction(skill) >= 0.9
    # The table and the wall demonstrations disagree in the world frame (mixed mounts).
    assert skill.task_type.frame_spread_world_rad > np.deg2rad(30)


def test_knock_skill(knock):
    _, demos, skill = knock
    assert skill.task_type.category == OTHER
    c = skill.contact_pose_class
    # A hammer meets a nail from any direction about the nail's axis.
    assert c.kind == SYMMETRY_CONTINUOUS and c.is_full_circle
    assert abs(c.axis_goal[2]) > np.cos(np.deg2rad(5))
    assert np.median(start_orientation_errors(skill, demos)) <= MAX_START_ERR_RAD
    assert _functional_fraction(skill) >= 0.9


@pytest.mark.parametrize("task, category, frame", [("push", POSE_CHANGE_GENERAL, "world"), ("cut", OTHER, "manipulandum")])
def test_push_and_cut_task_types(task, category, frame):
    _, demos, skill = _learn(task, 4)
    assert skill.task_type.category == category
    assert skill.task_type.goal_frame == frame
    assert skill.contact_pose_class.kind == SYMMETRY_NONE
    assert np.median(start_orientation_errors(skill, demos)) <= MAX_START_ERR_RAD
    assert _functional_fraction(skill) >= 0.9
    if task == "push":  # the block went along +x (the goal 12 cm ahead)
        assert skill.goal_direction_world[0] > np.cos(np.deg2rad(15))
        # Three straight lines (approach, push, withdrawal); the push may split once where
        # the block starts to slide: at most 4 segments, in at most 4 groups.
        assert len(skill.trajectory) <= 4


def test_trajectory_replays_the_demonstration(screw):
    """Key-point screws chained from the hover pose reproduce the demonstration's last pose."""
    _, demos, skill = screw
    d = demos[int(skill.stats["trajectory_demo_index"])]
    T_goal_last = T_inv(d.T_world_manip[0]) @ d.T_world_tool[-1]
    T_replay = keypoint_poses(skill)[-1]
    np.testing.assert_allclose(T_replay, T_goal_last, atol=1e-8)
    phases = [s.phase for s in skill.trajectory]
    assert phases[0] == "approach" and phases[-1] == "withdrawal" and "effective" in phases
    # Approach and withdrawal are straight min-jerk lines with tremor: one segment each once the
    # key points are chosen on low-passed poses and similar segments merged (was 4-7 each).
    assert phases.count("approach") == 1 and phases.count("withdrawal") == 1
    # The turn is a rotation about the screw axis: some effective segment has omega along the tool x
    # (the screw axis in the tool frame), so the segments did group rotations, not samples.
    eff = [s for s in skill.trajectory if s.phase == "effective" and np.linalg.norm(s.S[:3]) > 0.5]
    assert any(abs(s.S[0]) > 0.9 for s in eff)


def test_no_contact_is_an_error(screw):
    _, demos, _ = screw
    tool = get_tool("screwdriver")
    empty = [dataclasses.replace(d, contact_frame=d.contact_frame[:0], p_tool_contact=d.p_tool_contact[:0]) for d in demos]
    with pytest.raises(ValueError, match="no tool-manipulandum contact"):
        learn_skill(empty, tool)


def test_unknown_task_lists_the_known_ones():
    with pytest.raises(KeyError, match="known tasks: stir, push, cut, knock, screw"):
        get_task("sweep")
    with pytest.raises(KeyError, match="unknown task 'sweep'"):
        record_demonstrations("sweep", get_tool("spoon"), DemoConfig(n_demos=1))


def test_tool_mesh_with_too_few_points():
    tri = trimesh.Trimesh(vertices=[[0, 0, 0], [0.1, 0, 0], [0, 0.1, 0]], faces=[[0, 1, 2]], process=False)
    tool = ToolModel(name="flake", parts=(ToolPart("body", tri, role="functional"),), mass_kg=0.01,
                     com_tool_m=np.zeros(3), inertia_com_kgm2=np.eye(3) * 1e-6)
    with pytest.raises(ValueError, match="too few points"):
        tool_cloud(tool)

"""Substitution onto novel tools, skill files, skill_for and the CLI (reduced configuration:
skills learned from 4-6 demonstrations). Thresholds from the issue: >= 90 % of the transferred
contact points on the part the ground truth names; level III start orientations 90 +- 5 deg."""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pytest
import trimesh

from robot_handover.cli.main import main
from robot_handover.geometry.transforms import angle_between_rotations, make_T
from robot_handover.sim.demonstrations import DemoConfig, record_demonstrations
from robot_handover.sim.demonstrations.scenes import TABLE_TOP_Z_M
from robot_handover.skills.io import load_skill, save_skill
from robot_handover.skills.learn import learn_skill
from robot_handover.skills.substitution import LOCAL, GLOBAL, SubstitutionConfig, _contact_patches, substitute
from robot_handover.skills.tasks import get_task
from robot_handover.skills.usage import skill_for
from robot_handover.tools.registry import get_tool

WORKSHOP = Path(os.environ.get("HANDOVER_WORKSHOP_TOOLS", Path(__file__).resolve().parents[1] / ".." / "shared" / "datasets" / "workshop-tools"))
R_WALL = np.column_stack([[0, 0, 1.0], [0, 1.0, 0], [-1.0, 0, 0]])  # screw axis (z) along -x world


def _learn(task: str, n: int):
    tool = get_tool(get_task(task).source_tool)
    return learn_skill(record_demonstrations(task, tool, DemoConfig(n_demos=n, seed=5, n_particles=10)), tool)


@pytest.fixture(scope="module")
def screw_skill():
    return _learn("screw", 6)


@pytest.fixture(scope="module")
def stir_skill():
    return _learn("stir", 6)


def _fraction_on(sub, tool, role: str) -> float:
    roles = np.asarray([p.role for p in tool.parts])[sub.novel_part_index[sub.contact_indices]]
    return float(np.mean(roles == role))


def test_stubby_screwdriver_screw_and_level_three(screw_skill):
    tool = get_tool("stubby_screwdriver")
    sub = substitute(screw_skill, tool)
    assert sub.reliable
    assert _fraction_on(sub, tool, "functional") >= 0.9
    table = skill_for("screw", tool, make_T(np.eye(3), [0.45, 0, TABLE_TOP_Z_M + 0.01]), skill=screw_skill)
    wall = skill_for("screw", tool, make_T(R_WALL, [0.55, 0, TABLE_TOP_Z_M + 0.2]), skill=screw_skill)
    assert len(table.T_world_tool_candidates) == 2  # two ways into the slot
    ang = np.rad2deg(angle_between_rotations(table.R_world_tool_candidates[0], wall.R_world_tool_candidates[0]))
    assert abs(ang - 90.0) <= 5.0
    # Into the table the tool points down; into the wall it points along +x (into the wall).
    assert table.R_world_tool_candidates[0][2, 0] < -np.cos(np.deg2rad(5))
    assert wall.R_world_tool_candidates[0][0, 0] > np.cos(np.deg2rad(5))


def test_metal_spoon_stir_is_vertical_whatever_the_pot(stir_skill):
    tool = get_tool("metal_spoon")
    sub = substitute(stir_skill, tool)
    assert sub.reliable and _fraction_on(sub, tool, "functional") >= 0.9
    tilted = make_T(R_WALL, [0.4, 0, TABLE_TOP_Z_M])  # a goal defined in the world ignores the pot's rotation
    use = skill_for("stir", tool, tilted, skill=stir_skill)
    assert use.goal_frame == "world"
    down = use.R_world_tool_candidates[:, 2, 0]  # world z of the tool x axis, every candidate
    assert np.all(down < -np.cos(np.deg2rad(8)))
    assert len(use.T_world_tool_candidates) == 24  # full circle every 15 deg


def test_unreliable_substitution_is_reported(screw_skill):
    ball = np.asarray(trimesh.creation.icosphere(3, radius=0.05).sample(2000, seed=0))
    sub = substitute(screw_skill, points_tool=ball, tool_name="ball")
    assert not sub.reliable and sub.reason
    with pytest.raises(ValueError, match="at least 100"):
        substitute(screw_skill, points_tool=ball[:50])


def test_skill_file_round_trip(screw_skill, tmp_path):
    p = save_skill(screw_skill, tmp_path / "screw")
    s = load_skill(p)
    np.testing.assert_array_equal(s.contact_area.indices, screw_skill.contact_area.indices)
    np.testing.assert_allclose(s.R_goal_tool_start, screw_skill.R_goal_tool_start)
    np.testing.assert_allclose(s.functional_points_tool, screw_skill.functional_points_tool)
    assert len(s.functional_points_tool) == 1000  # dense functional sample (LearnConfig default)
    assert s.contact_pose_class.angles_rad == screw_skill.contact_pose_class.angles_rad
    assert s.task_type == screw_skill.task_type and len(s.trajectory) == len(screw_skill.trajectory)
    (tmp_path / "bad.json").write_text('{"format": "something else"}')
    with pytest.raises(ValueError, match="not a robot_handover skill file"):
        load_skill(tmp_path / "bad.json")


@pytest.mark.skipif(not (WORKSHOP / "screwdriver").is_dir(), reason=f"Workshop Tools data set not found at {WORKSHOP}")
def test_workshop_screwdriver_by_dataset_labels(screw_skill):
    from robot_handover.tools.loaders import load_workshop_cloud

    tool = get_tool("workshop:screwdriver")
    wc = load_workshop_cloud(WORKSHOP / "screwdriver", tool)
    names = [p.name for p in tool.parts]
    gt = np.array([names.index(wc.label_to_part[int(lab)]) for lab in wc.labels])
    sub = substitute(screw_skill, points_tool=wc.points_m, part_index=wc.point_part,
                     part_roles=tuple(p.role for p in tool.parts), tool_name="workshop:screwdriver")
    assert sub.reliable
    assert np.mean(np.asarray([p.role for p in tool.parts])[gt[sub.contact_indices]] == "functional") >= 0.9


def test_cli_learn_show_transfer(tmp_path, capsys):
    out = tmp_path / "screw.json"
    assert main(["skills", "learn", "--task", "screw", "--demos", "3", "--seed", "1", "--out", str(out)]) == 0
    assert main(["skills", "show", str(out)]) == 0
    shown = json.loads(capsys.readouterr().out.split("\n", 1)[1])
    assert shown["task"] == "screw" and shown["goal_frame"] == "manipulandum"
    assert main(["skills", "transfer", "--skill", str(out), "--tool", "stubby_screwdriver", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["alignment"] in ("global", "local") and doc["reliable"] is True
    assert np.asarray(doc["start_orientation_manipulandum"]).shape == (3, 3)
    assert np.asarray(doc["contact_points_tool"]).shape[1] == 3
    assert main(["skills", "learn", "sweep"]) == 2  # unknown task: one clear line, exit 2
    assert "known tasks" in capsys.readouterr().err


@pytest.fixture(scope="module")
def cut_skill():
    return _learn("cut", 4)


@pytest.fixture(scope="module")
def push_skill():
    return _learn("push", 4)


def test_cut_with_metal_spoon_takes_the_bowl(cut_skill):
    """The knife's global (box-scaled) fit is the higher raw score but lands on the spoon's
    handle; the functional parts match (local score >= its threshold), so local wins and the
    contact area lies on the bowl."""
    tool = get_tool("metal_spoon")
    sub = substitute(cut_skill, tool)
    assert sub.alignment == LOCAL and sub.reliable
    assert sub.scores[LOCAL] >= SubstitutionConfig().local_min_fitness
    assert _fraction_on(sub, tool, "functional") >= 0.9


def test_improvised_push_with_a_screwdriver_uses_its_handle(push_skill):
    """A spatula's blade and a screwdriver's tip do not match (local score far below its
    threshold): the global alignment carries the push onto the wide handle end."""
    tool = get_tool("stubby_screwdriver")
    sub = substitute(push_skill, tool)
    assert sub.scores[LOCAL] < 0.4
    assert sub.alignment == GLOBAL and sub.reliable
    assert _fraction_on(sub, tool, "handle") >= 0.9


def test_contact_patches_count_separate_places():
    cfg = SubstitutionConfig()
    rng = np.random.default_rng(0)
    cloud = np.column_stack([rng.uniform(0, 0.3, 3000), rng.uniform(0, 0.02, 3000), np.zeros(3000)])
    one = cloud[cloud[:, 0] < 0.02]
    two = np.vstack([one, cloud[cloud[:, 0] > 0.28]])  # both ends of a 30 cm tool: 2 places
    assert _contact_patches(one, cloud, cfg) == 1
    assert _contact_patches(two, cloud, cfg) == 2


def test_version_one_skill_file_still_loads(screw_skill, tmp_path):
    p = save_skill(screw_skill, tmp_path / "screw")
    doc = json.loads(p.read_text())
    doc["version"] = 1
    p.write_text(json.dumps(doc))
    with np.load(p.with_suffix(".npz")) as a:
        arrays = {k: a[k] for k in a.files if k != "functional_points_tool"}
    np.savez_compressed(p.with_suffix(".npz"), **arrays)
    s = load_skill(p)
    assert s.functional_points_tool is None
    np.testing.assert_array_equal(s.functional_cloud_tool, s.source_points_tool[s.functional_mask])
    doc["version"] = 7
    p.write_text(json.dumps(doc))
    with pytest.raises(ValueError, match="version 7"):
        load_skill(p)

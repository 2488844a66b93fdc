"""The robot's view of a tool-use task (paper 004 §III-C): the arm folds away, one RGB-D
frame, the table plane, the clusters, the object's top, the goal disc and the channel's
boxes; a task decided on what the camera saw (MuJoCo, rendered offscreen)."""

import os

import numpy as np
import pytest

os.environ.setdefault("MUJOCO_GL", "egl")

from robot_handover.episode.tool_use.kinematics import robot_kinematics  # noqa: E402
from robot_handover.episode.tool_use.observe import Q_LOOK, observe_task  # noqa: E402
from robot_handover.eval.studies import tool_use_study as study  # noqa: E402
from robot_handover.eval.studies.tool_use_seen import cloud_identities  # noqa: E402
from robot_handover.perception.self_filter import RobotSelfFilter  # noqa: E402
from robot_handover.planning.tool_use import augmentation  # noqa: E402
from robot_handover.planning.tool_use.clouds import ObjectCloud  # noqa: E402
from robot_handover.perception.segmentation import chromaticity  # noqa: E402
from robot_handover.planning.tool_use.scene_view import SceneViewConfig  # noqa: E402
from robot_handover.planning.tool_use.selection import select_tool  # noqa: E402
from robot_handover.sim.tool_use import scene as tus  # noqa: E402
from robot_handover.sim.tool_use.cell import ToolUseCell  # noqa: E402
from robot_handover.sim.tool_use.clouds import sample_cloud  # noqa: E402
from robot_handover.sim.tool_use.tools import l_hook, random_tool_set, stick  # noqa: E402

CFG = study.ToolUseStudyConfig()


def _trial_cell(kind: str, i: int):
    """The cell of study trial ``i`` (its design: placement, need, candidates)."""
    rng = np.random.default_rng(CFG.seed * 1000 + (500 if kind == "tool" else 0) + i)
    skill = study.SKILLS[i % 4]
    o, g, w_c, need, _ = study._placement(rng, skill, kind == "tool", CFG)
    tools = random_tool_set(rng, skill, max(need.length_shortfall_m, 0.05), CFG.candidates_per_set, need.max_length_m) \
        if kind == "tool" else []
    poses = study.present(rng, tools)
    return study._cell(tools, poses, o, g, w_c, CFG), tools, need, g, w_c


@pytest.fixture(scope="module")
def channel_trial():
    """Tool trial 3: Task B, six candidates, the channel's boxes; seen once."""
    cell, tools, need, g, w_c = _trial_cell("tool", 3)
    p_obj = cell.p_world_object().copy()
    view, look_s = observe_task(cell)
    yield cell, tools, need, g, w_c, p_obj, view, look_s
    cell.close()


def test_the_view_finds_the_object_goal_channel_and_every_candidate(channel_trial):
    cell, tools, need, g, w_c, p_obj, view, look_s = channel_trial
    assert view.ok, view.reason
    assert abs(view.z_table) < 0.003  # the table top is z = 0 in this cell
    # The object from its top face's rim: within 6 mm (the depth noise 1.5 m away is
    # ~3.5 mm; the 2 cm success tolerance leaves room); the goal disc within 2 mm.
    assert np.linalg.norm(view.p_world_object[:2] - p_obj[:2]) < 0.006
    assert view.p_world_object[2] == pytest.approx(cell.obj.height_m / 2, abs=0.003)
    assert np.linalg.norm(view.p_goal_xy - g[:2]) < 0.002
    # The channel from its boxes: width within 4 mm, the mouth within 5 mm of the scene's.
    assert view.channel is not None
    assert view.channel.width_m == pytest.approx(w_c, abs=0.004)
    assert view.channel.mouth_x_m == pytest.approx(study.mouth_x(p_obj, CFG), abs=0.005)
    # One cluster per candidate, each on a different one (the handle posts joined to
    # their bodies; no cluster on the robot, the object or the boxes).
    ids = cloud_identities(cell, list(view.candidates))
    assert len(view.candidates) == len(tools) and sorted(ids) == list(range(len(tools)))
    # The look folds the arm away and back: the arm ends where it began and nothing moved.
    assert 2.0 < look_s < 12.0
    assert np.linalg.norm(cell.p_world_object()[:2] - p_obj[:2]) < 1e-4


def test_the_camera_choice_is_the_mesh_choice(channel_trial):
    cell, tools, need, *_rest = channel_trial
    view = channel_trial[6]
    sel = select_tool(need, list(view.candidates))
    assert sel.reason == "tool_chosen"
    ids = cloud_identities(cell, list(view.candidates))
    assert tools[ids[sel.chosen]].name == "cand_good"
    # The stick as the camera measures it: within 4 cm shorter than it is (its foot hides
    # under the handle's post), never longer; its width within 4 mm of the 20 mm shaft.
    c = sel.candidates[sel.chosen]
    assert tools[ids[sel.chosen]].shaft_length_m - 0.04 < c.length_m <= tools[ids[sel.chosen]].shaft_length_m + 0.005
    assert c.width_m == pytest.approx(0.02, abs=0.004)


def test_a_view_without_the_object_says_so():
    cell, *_ = _trial_cell("no_tool", 0)
    q = cell._obj_q
    cell.data.qpos[q:q + 3] = [3.0, 3.0, -1.0]  # the object taken off the table
    import mujoco

    mujoco.mj_forward(cell.model, cell.data)
    view, _ = observe_task(cell)
    assert not view.ok and view.reason == "the object was not seen"
    cell.close()


def test_a_bare_hand_trial_on_what_the_camera_saw_reaches_the_goal():
    # No-tool trial 0 (pull back): the arm at home hangs over the object and the goal;
    # the look folds it away, the skill runs from the seen positions.
    row, _ = study.run_trial("no_tool", 0, CFG)
    assert row["perception"] == "camera" and row["seen"]
    assert row["obj_err_mm"] < 6.0 and row["goal_err_mm"] < 2.0
    assert not row["needed"] and row["success"] and row["final_dist_m"] <= 0.02


def test_the_self_filter_removes_the_arm_and_keeps_the_table():
    kin = robot_kinematics()
    sf = RobotSelfFilter(kin, margin_m=0.01)
    hulls = sf._posed_hulls(Q_LOOK)
    on_arm = np.vstack([h.mean(axis=0) for h in hulls])  # each hull's centre lies inside it
    beside = np.array([[0.6, 0.0, 0.05], [-0.4, 0.4, 0.02], [0.0, 0.0, 0.9]])
    mask = sf.mask(np.vstack([on_arm, beside]), Q_LOOK)
    assert mask[: len(on_arm)].all() and not mask[len(on_arm):].any()
    with pytest.raises(ValueError, match="margin_m"):
        RobotSelfFilter(kin, margin_m=-0.01)


def test_the_told_colours_tell_the_object_from_the_boxes_and_the_candidates():
    c = SceneViewConfig()
    obj, wall = np.array(c.object_chroma), np.array(c.wall_chroma)
    cand = chromaticity(np.array(tus.CANDIDATE_RGBA[:3]) * 255)
    assert np.abs(obj - wall).sum() > 2 * c.colour_tol
    assert min(np.abs(obj - cand).sum(), np.abs(wall - cand).sum()) > 4 * c.colour_tol
    # The seen colours keep the paints' hue order: yellow's green share above orange's.
    assert chromaticity(np.array(tus.OBJECT_RGBA[:3]))[1] > chromaticity(np.array(tus.WALL_RGBA[:3]))[1]
    assert obj[1] > wall[1]


def test_a_stick_whose_foot_is_hidden_is_measured_from_its_handle():
    # A camera above sees the body beside the handle's post only in part: drop the body
    # within 5 cm of the handle from a mesh cloud, as the post's shadow does.
    rng = np.random.default_rng(3)
    tool = stick("s", 0.40)
    T = np.eye(4)
    T[:3, 3] = [0.35, 0.45, 0.0]
    full = sample_cloud(tool, T, rng)
    P = full.points_world
    u = P[:, 0] - 0.35
    keep = (P[:, 2] > 0.045) | (u > 0.05) | (u < 0.0)
    seg_full = augmentation.segment_tool(full)
    seg_hidden = augmentation.segment_tool(ObjectCloud("hidden", P[keep], 0.0))
    assert seg_full.handle_found and seg_hidden.handle_found
    assert seg_full.length_m == pytest.approx(tool.shaft_length_m, abs=0.02)
    # Measured from the handle (the post's half width behind the stick's start is not
    # counted), not from the first point seen 5 cm out.
    assert seg_hidden.length_m == pytest.approx(tool.shaft_length_m, abs=0.02)


def test_a_sparse_bin_beside_the_handle_does_not_set_the_shaft_width():
    rng = np.random.default_rng(4)
    tool = l_hook("rake", 0.45)
    T = np.eye(4)
    T[:3, 3] = [0.3, -0.4, 0.0]
    P = sample_cloud(tool, T, rng).points_world
    u = P[:, 0] - 0.3
    # Keep only a thin sliver of the body 1-5 cm out (a partly hidden stretch): its few
    # points read a width of a few millimetres in three of the five bins 1-6 cm out.
    sliver = (u > 0.01) & (u < 0.05) & (P[:, 2] < 0.045) & (np.abs(P[:, 1] + 0.4) > 0.004)
    seg = augmentation.segment_tool(ObjectCloud("partly", P[~sliver], 0.0))
    assert seg.length_m == pytest.approx(tool.shaft_length_m, abs=0.035)
    assert seg.has_head


def test_the_cli_perception_choices_are_the_study_modes():
    from robot_handover.cli.commands.study_tool_use import PERCEPTION_CHOICES

    assert PERCEPTION_CHOICES == study.PERCEPTION_MODES
    with pytest.raises(ValueError, match="perception"):
        study.ToolUseStudyConfig(perception="sonar")


def test_candidate_at_names_the_candidate_under_a_point():
    tools = [l_hook("rake", 0.5), stick("stick", 0.4)]
    poses = [tus.slot_pose(tus.ToolUseSceneConfig(), i) for i in range(2)]
    cell = ToolUseCell(list(zip(tools, poses)), np.array([0.6, 0.0]), np.array([0.8, 0.0]))
    for i in range(2):
        p = cell.T_world_candidate(i)[:3, 3] + cell.T_world_candidate(i)[:3, 0] * 0.2 + [0, 0, 0.02]
        assert cell.candidate_at(p) == i
    assert cell.candidate_at(np.array([0.6, 0.0, 0.04])) is None  # the object, not a candidate
    cell.close()


def test_the_object_centre_comes_from_the_rim_not_the_part_seen():
    from robot_handover.planning.tool_use.scene_view import _object_centre_xy

    # The top face of the 3 cm object on a 2.4 mm pixel grid, the camera's nadir 0.3 m
    # toward -x: on its far side (+x) the rim reads 4.5 mm inside (the depth edge against
    # the table behind), on its near side whole; a box hides the part beyond y = +12 mm.
    c = np.array([0.61, -0.04])
    cam = c - [0.3, 0.0]
    g = np.arange(-0.03, 0.03, 0.0024)
    cfg = SceneViewConfig()
    pts = []
    for x in g:
        for y in g:
            r_here = 0.03 - cfg.rim_erosion_m * max(0.0, x / max(np.hypot(x, y), 1e-9))
            if np.hypot(x, y) <= r_here and y <= 0.012:
                pts.append((x, y))
    xy = np.array(pts) + c
    P = np.column_stack([xy, np.full(len(xy), 0.08)])
    assert np.linalg.norm(xy.mean(axis=0) - c) > 0.004  # the centroid of what is seen is off
    assert np.linalg.norm(_object_centre_xy(P, 0.03, cfg, cam) - c) < 0.0015

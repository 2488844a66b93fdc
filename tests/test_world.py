"""The world fixtures add what they say, and the scene builders made of them compile the
models the scenes had before (key positions, sizes and element counts, from parameters)."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from robot_handover.geometry.transforms import R_from_axis_angle, R_to_quat, make_T
from robot_handover.robot.description import RobotMount, tcp_site_name
from robot_handover.sim import world as w
from robot_handover.sim.task_props import prop_pose
from robot_handover.tools import library

TOL = 1e-9


def _geom(m: mujoco.MjModel, name: str) -> int:
    return mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, name)


def _forward(spec: mujoco.MjSpec) -> tuple[mujoco.MjModel, mujoco.MjData]:
    m = spec.compile()
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    return m, d


def _assert_looks_at(m: mujoco.MjModel, d: mujoco.MjData, name: str, p_eye, p_target) -> None:
    """The camera ``name`` is at ``p_eye``, its -z axis toward ``p_target``, x horizontal, y up."""
    c = m.camera(name).id
    R = d.cam_xmat[c].reshape(3, 3)
    f = np.asarray(p_target, float) - np.asarray(p_eye, float)
    np.testing.assert_allclose(d.cam_xpos[c], p_eye, atol=TOL)
    np.testing.assert_allclose(-R[:, 2], f / np.linalg.norm(f), atol=TOL)
    assert abs(R[2, 0]) < TOL and R[2, 1] > 0


# --- fixtures ------------------------------------------------------------------------------


def test_floor_and_table_with_legs_stand_where_their_parameters_say():
    spec = mujoco.MjSpec()
    w.add_floor(spec, w.FloorParams(z_m=-0.1, rgba=(0.1, 0.2, 0.3, 1), contype=0, conaffinity=0))
    table = w.TableParams(half_extents_m=(0.5, 0.7), center_xy_m=(0.4, -0.1), top_z_m=0.8, half_thickness_m=0.025,
                          friction=(0.8, 0.005, 0.0001), legs=w.TableLegs(half_width_m=0.02, inset_m=0.06))
    w.add_table(spec, table)
    m, _ = _forward(spec)
    fl = _geom(m, "floor")
    assert m.geom_type[fl] == mujoco.mjtGeom.mjGEOM_PLANE and m.geom_contype[fl] == 0
    np.testing.assert_allclose(m.geom_pos[fl], [0, 0, -0.1], atol=TOL)
    np.testing.assert_allclose(m.geom_size[fl], [3, 3, 0.1], atol=TOL)
    top = _geom(m, "table")
    np.testing.assert_allclose(m.geom_size[top], [0.5, 0.7, 0.025], atol=TOL)
    np.testing.assert_allclose(m.geom_pos[top], [0.4, -0.1, 0.8 - 0.025], atol=TOL)
    np.testing.assert_allclose(m.geom_friction[top], [0.8, 0.005, 0.0001], atol=TOL)
    legs = [g for g in range(m.ngeom) if g not in (fl, top)]
    assert len(legs) == 4
    for g in legs:
        half_h = m.geom_size[g][2]
        assert m.geom_contype[g] == 0 and m.geom_conaffinity[g] == 0
        np.testing.assert_allclose(m.geom_size[g][:2], [0.02, 0.02], atol=TOL)
        # From the floor (z = 0) to the top's underside.
        assert abs(m.geom_pos[g][2] - half_h) < TOL and abs(2 * half_h - (0.8 - 0.05)) < TOL
        assert abs(abs(m.geom_pos[g][0] - 0.4) - (0.5 - 0.06)) < TOL
        assert abs(abs(m.geom_pos[g][1] + 0.1) - (0.7 - 0.06)) < TOL


def test_light_fixture():
    spec = mujoco.MjSpec()
    w.add_light(spec, w.LightParams(name="sun", p_world_m=(0.5, 0, 3), dir_world=(0, 0, -1), diffuse=(0.6, 0.6, 0.6),
                                    directional=True, castshadow=False))
    w.add_light(spec, w.LightParams(p_world_m=(1, 1, 2)))
    m, _ = _forward(spec)
    sun = m.light("sun").id
    np.testing.assert_allclose(m.light_pos[sun], [0.5, 0, 3], atol=TOL)
    np.testing.assert_allclose(m.light_diffuse[sun], [0.6, 0.6, 0.6], atol=TOL)
    assert m.light_type[sun] == mujoco.mjtLightType.mjLIGHT_DIRECTIONAL and not m.light_castshadow[sun]
    assert m.nlight == 2 and m.light_type[1] == mujoco.mjtLightType.mjLIGHT_SPOT


def test_camera_fixture_looks_at_its_target_or_takes_an_orientation():
    spec = mujoco.MjSpec()
    spec.worldbody.add_geom(size=[0.1, 0, 0])
    w.add_camera(spec, w.CameraParams("a", (1.05, 0.0, 1.55), (0.48, -0.05, 0.75), fovy_deg=58.0))
    w.add_camera(spec, w.CameraParams("down", (0.5, 0.2, 1.8), (0.5, 0.2, 0.0)))
    q = R_to_quat(R_from_axis_angle([1, 0, 0], 0.3))
    w.add_camera(spec, w.CameraParams("fixed", (0.1, 0.2, 0.3), quat_world_cam=tuple(q)))
    m, d = _forward(spec)
    _assert_looks_at(m, d, "a", (1.05, 0.0, 1.55), (0.48, -0.05, 0.75))
    assert abs(m.cam_fovy[m.camera("a").id] - 58.0) < TOL and abs(m.cam_fovy[m.camera("down").id] - 45.0) < TOL
    down = d.cam_xmat[m.camera("down").id].reshape(3, 3)
    np.testing.assert_allclose(down[:, 0], w.X_IF_VERTICAL, atol=TOL)  # a vertical view: x is the fallback
    np.testing.assert_allclose(down[:, 2], [0, 0, 1], atol=TOL)
    np.testing.assert_allclose(m.cam_quat[m.camera("fixed").id], q, atol=TOL)
    with pytest.raises(ValueError, match="target or an orientation"):
        w.add_camera(spec, w.CameraParams("none", (0, 0, 1)))


def test_look_at_axes_are_orthonormal_and_right_handed():
    rng = np.random.default_rng(1)
    for _ in range(50):
        eye, target = rng.uniform(-2, 2, 3), rng.uniform(-2, 2, 3)
        R = w.look_at_R_world_cam(eye, target)
        np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
        assert abs(np.linalg.det(R) - 1.0) < 1e-12
        fwd, x = w.look_at_axes(eye, target)
        np.testing.assert_allclose(-R[:, 2], fwd, atol=0)
        np.testing.assert_allclose(R[:, 0], x, atol=0)
        np.testing.assert_allclose(w.look_at_quat(eye, target), R_to_quat(R), atol=0)


def test_robot_world_mounts_the_robot_and_sets_the_step():
    spec = w.robot_world(w.RobotParams(RobotMount((0.1, -0.2, 0.75), -np.pi / 2), timestep_s=0.001))
    m, _ = _forward(spec)
    np.testing.assert_allclose(m.body_pos[m.body("base").id], [0.1, -0.2, 0.75], atol=TOL)
    assert m.opt.timestep == 0.001 and m.site(tcp_site_name()).id >= 0


def test_tool_body_and_mocap_tool_fixtures():
    tool = library.build("hammer")
    spec = mujoco.MjSpec()
    w.add_tool_body(spec, tool, w.ToolBodyParams(p_world_m=(0.45, -0.2, 0.85), friction=(0.9, 0.01, 0.0001)))
    m, _ = _forward(spec)
    b = m.body("tool").id
    np.testing.assert_allclose(m.body_pos[b], [0.45, -0.2, 0.85], atol=TOL)
    assert abs(m.body_mass[b] - tool.mass_kg) < TOL and m.joint("tool_free").type == mujoco.mjtJoint.mjJNT_FREE
    np.testing.assert_allclose(m.body_ipos[b], tool.com_tool_m, atol=TOL)
    for part in tool.parts:
        g = _geom(m, f"tool/{part.name}")
        assert g >= 0 and m.geom_bodyid[g] == b and m.geom_condim[g] == 4
        np.testing.assert_allclose(m.geom_friction[g], [0.9, 0.01, 0.0001], atol=TOL)
    assert m.site("tool_origin").bodyid == b
    spec = mujoco.MjSpec()
    w.add_tool_mocap(spec, tool)
    m, _ = _forward(spec)
    assert m.nmocap == 1 and m.ngeom == len(tool.parts)
    assert all(m.geom_contype[_geom(m, f"tool_geom{k}")] == 0 for k in range(len(tool.parts)))


def test_props_fixture_places_each_prop_at_its_pose():
    spec = mujoco.MjSpec()
    w.add_task_props(spec, w.PropsParams(("screw_table", "xylophone_90"), 0.8))
    m, _ = _forward(spec)
    for name in ("screw_table", "xylophone_90"):
        np.testing.assert_allclose(m.body_pos[m.body(f"prop/{name}").id], prop_pose(name, 0.8)[:3, 3], atol=TOL)


# --- the builders made of them --------------------------------------------------------------


@pytest.mark.parametrize("kw, counts", [
    ({}, (40, 84, 3)),
    ({"table_height_m": 0.8, "camera_pos_m": (1.2, 0.3, 1.6), "camera_target_m": (0.5, 0.1, 0.8),
      "props": ("screw_table", "screw_wall", "xylophone_90")}, (43, 92, 3)),
])
def test_cell_scene_as_before(kw, counts):
    from robot_handover.sim.scene import CLOSE_CAMERA, SCENE_CAMERA, VIDEO_CAMERA, SceneConfig, build_scene_spec

    cfg = SceneConfig(**kw)
    h = cfg.table_height_m
    (tx, ty), (cx, cy) = cfg.table_half_extents_m, cfg.table_center_xy_m
    m, d = _forward(build_scene_spec(library.build("screwdriver" if kw else "hammer"), cfg))
    assert (m.nbody, m.ngeom, m.ncam) == counts
    np.testing.assert_allclose(m.body_pos[m.body("base").id], [0, 0, h], atol=TOL)
    np.testing.assert_allclose(m.body_pos[m.body("tool").id], [0.45, -0.2, h + 0.1], atol=TOL)
    t = _geom(m, "table")
    np.testing.assert_allclose(m.geom_pos[t], [cx, cy, h - 0.02], atol=TOL)
    np.testing.assert_allclose(m.geom_size[t], [tx, ty, 0.02], atol=TOL)
    np.testing.assert_allclose(m.geom_friction[t], [0.8, 0.005, 0.0001], atol=TOL)
    legs = [g for g in range(t + 1, t + 5)]  # the four legs follow the top
    for g, (sx, sy) in zip(legs, [(-1, -1), (-1, 1), (1, -1), (1, 1)]):
        np.testing.assert_allclose(m.geom_pos[g], [cx + sx * (tx - 0.05), cy + sy * (ty - 0.05), (h - 0.04) / 2], atol=TOL)
        np.testing.assert_allclose(m.geom_size[g], [0.03, 0.03, (h - 0.04) / 2], atol=TOL)
    assert t == _geom(m, "floor") + 1
    np.testing.assert_allclose(m.light_pos[m.light("sun").id], [0.5, 0, 3], atol=TOL)
    _assert_looks_at(m, d, SCENE_CAMERA, cfg.camera_pos_m, cfg.camera_target_m)
    _assert_looks_at(m, d, VIDEO_CAMERA, (1.55, -1.15, 1.65), (0.45, 0.25, 0.9))
    _assert_looks_at(m, d, CLOSE_CAMERA, (1.0, 0.12, 1.38), (0.38, 0.55, 1.0))
    assert [m.camera(i).name for i in range(3)] == [SCENE_CAMERA, VIDEO_CAMERA, CLOSE_CAMERA]
    for name in cfg.props:
        np.testing.assert_allclose(m.body_pos[m.body(f"prop/{name}").id], prop_pose(name, h)[:3, 3], atol=TOL)


@pytest.mark.parametrize("channel", [False, True])
def test_tool_use_scene_as_before(channel):
    from robot_handover.sim.tool_use import scene as tus
    from robot_handover.sim.tool_use.tools import l_hook, stick

    cfg = tus.ToolUseSceneConfig(table_half_extents_m=(1.0, 1.1), table_center_xy_m=(0.2, 0.1)) if channel \
        else tus.ToolUseSceneConfig()
    tools = [l_hook("rake", 0.6), stick("stick", 0.5)]
    cands = [(tl, tus.slot_pose(cfg, i)) for i, tl in enumerate(tools)]
    ch = tus.Channel(0.5, 0.05, 0.12) if channel else None
    m, d = _forward(tus.build_tool_use_spec(cands, channel=ch, config=cfg))
    assert (m.nbody, m.ngeom - sum(len(tl.boxes) for tl in tools), m.ncam, m.nlight) == (26, 62 if channel else 60, 2, 2)
    np.testing.assert_allclose(m.body_pos[m.body("base").id], [0, 0, 0], atol=TOL)
    t = _geom(m, "table")
    (tx, ty), (cx, cy) = cfg.table_half_extents_m, cfg.table_center_xy_m
    np.testing.assert_allclose(m.geom_pos[t], [cx, cy, -0.02], atol=TOL)
    np.testing.assert_allclose(m.geom_size[t], [tx, ty, 0.02], atol=TOL)
    np.testing.assert_allclose(m.geom_friction[t], [cfg.table_friction, 0.005, 0.0001], atol=TOL)
    _assert_looks_at(m, d, tus.CAMERA, (0.55, -1.6, 1.6), (0.55, 0.1, 0.0))
    assert abs(m.cam_fovy[0] - 45.0) < TOL
    # The robot's RGB-D camera looks straight down, its image x along world +x.
    c = m.camera(tus.RGBD_CAMERA).id
    np.testing.assert_allclose(d.cam_xpos[c], cfg.rgbd_p_world_m, atol=TOL)
    np.testing.assert_allclose(d.cam_xmat[c].reshape(3, 3)[:, 2], [0, 0, 1], atol=TOL)
    np.testing.assert_allclose(d.cam_xmat[c].reshape(3, 3)[:, 0], [1, 0, 0], atol=TOL)
    assert abs(m.cam_fovy[c] - cfg.rgbd_fovy_deg) < TOL
    np.testing.assert_allclose(m.light_pos[m.nlight - 1], [0.5, 0, 2.5], atol=TOL)  # after the robot's own


@pytest.mark.parametrize("moved", [False, True])
def test_perception_scene_as_before(moved):
    from robot_handover.sim import perception_scenes as ps

    cfg = ps.PerceptionSceneConfig(table_half_size_m=(0.5, 0.3, 0.03), table_top_z=0.1,
                                   camera=ps.look_at_camera([0.3, -0.5, 0.6], [0.0, 0.1, 0.1])) if moved \
        else ps.PerceptionSceneConfig()
    scene = ps.PerceptionScene.__new__(ps.PerceptionScene)
    scene.tool, scene.config = library.build("mallet"), cfg
    m = scene._build()
    assert (m.nbody, m.ngeom, m.ncam, m.nmocap) == (2, 5, 1, 1)
    hx, hy, hz = cfg.table_half_size_m
    t, fl = _geom(m, "table"), _geom(m, "floor")
    np.testing.assert_allclose(m.geom_pos[t], [0, 0, cfg.table_top_z - hz], atol=TOL)
    np.testing.assert_allclose(m.geom_size[t], [hx, hy, hz], atol=TOL)
    np.testing.assert_allclose(m.geom_pos[fl], [0, 0, 0], atol=TOL)  # the floor is z = 0
    assert m.geom_contype[t] == m.geom_contype[fl] == 0
    T = cfg.camera.T_world_camera
    np.testing.assert_allclose(m.cam_pos[0], T[:3, 3], atol=TOL)
    np.testing.assert_allclose(m.cam_quat[0], R_to_quat(T[:3, :3] @ ps.R_CV_MJ), atol=TOL)
    # The OpenCV camera looks at its target along +z, x horizontal, y down.
    f = np.array([0.0, 0.1, 0.1] if moved else [0.0, 0.0, ps.TABLE_TOP_Z_M]) - T[:3, 3]
    np.testing.assert_allclose(T[:3, 2], f / np.linalg.norm(f), atol=TOL)
    assert abs(T[2, 0]) < TOL and T[2, 1] < 0


@pytest.mark.parametrize("tilted", [False, True])
def test_demonstration_scenes_as_before(tilted):
    from robot_handover.sim.demonstrations import scenes as ds

    top = ds.TABLE_TOP_Z_M
    T = make_T(R_from_axis_angle([0.3, 0.2, 1.0], 0.7), [0.12, -0.05, top + 0.01]) if tilted \
        else make_T(np.eye(3), [0.1, 0.05, top])
    tool = library.build("hammer")
    counts = {"pot": (21, 47), "block": (4, 5), "soft_block": (3, 5), "nail": (3, 7), "screw": (4, 8)}
    for manip, (nbody, ngeom) in counts.items():
        sc = ds.build_scene(tool, manip, T, np.random.default_rng(3))
        m = sc.model
        assert (m.nbody, m.ngeom) == (nbody, ngeom), manip
        t = _geom(m, "table")
        np.testing.assert_allclose(m.geom_pos[t], [0, 0, top - 0.02], atol=TOL)
        np.testing.assert_allclose(m.geom_size[t], [1, 1, 0.02], atol=TOL)
        assert (m.geom_contype[t], m.geom_conaffinity[t]) == (2, 2)
        assert m.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST and m.opt.cone == mujoco.mjtCone.mjCONE_ELLIPTIC
        np.testing.assert_allclose(m.eq_data[0][3:10], [0, 0, 0, 1, 0, 0, 0], atol=0)
        np.testing.assert_allclose(m.eq_solref[0], ds.WELD_SOLREF, atol=0)
        assert m.body_gravcomp[m.body(ds.TOOL_BODY).id] == 1.0
    sc = ds.build_scene(tool, "nail", T, np.random.default_rng(3))
    head = T[:3, 3] + T[:3, :3] @ [0, 0, -0.002]
    np.testing.assert_allclose(sc.model.geom_pos[_geom(sc.model, "nail_head")], head, atol=1e-6)  # 6 digits


def test_perception_and_demonstration_scenes_are_in_the_common_frame():
    """The table tops of the perception scene and of the demonstration scenes are at the
    handover cell's table height above the floor z = 0 (not at the origin), and the default
    camera and the scripted manipulanda stand on them."""
    from robot_handover.sim import perception_scenes as ps
    from robot_handover.sim.demonstrations import scenes as ds
    from robot_handover.sim.demonstrations.scripts import DemoVariation, make_script
    from robot_handover.sim.scene import SceneConfig

    h = SceneConfig().table_height_m
    assert h > 0.5
    scene = ps.PerceptionScene.__new__(ps.PerceptionScene)
    scene.tool, scene.config = library.build("mallet"), ps.PerceptionSceneConfig()
    m = scene._build()
    t, fl = _geom(m, "table"), _geom(m, "floor")
    assert abs(m.geom_pos[t][2] + m.geom_size[t][2] - h) < TOL
    assert abs(m.geom_pos[fl][2]) < TOL
    cam = scene.config.camera.T_world_camera
    assert abs(cam[2, 3] - (h + 0.55)) < TOL
    scene._poses, scene._pose_probs = ps.stable_poses(scene.tool)
    T_tool = scene.sample_tool_pose(np.random.default_rng(0))  # resting on the table top
    assert abs((scene.tool.mesh().vertices @ T_tool[:3, :3].T + T_tool[:3, 3])[:, 2].min() - h) < 1e-6
    box = ps.scene_cloud_config(scene.config)  # perception's workspace box lies on that top
    assert box.workspace_lo_world[2] < h < box.workspace_hi_world[2]

    hammer = library.build("hammer")
    script = make_script("push", library.build("spatula"), 0, np.random.default_rng(1), DemoVariation())
    assert abs(script.T_world_manip[2, 3] - h) < TOL  # the block's bottom on the table top
    sc = ds.build_scene(hammer, "block", script.T_world_manip, np.random.default_rng(1))
    t = _geom(sc.model, "table")
    assert abs(sc.model.geom_pos[t][2] + sc.model.geom_size[t][2] - h) < TOL
    d = mujoco.MjData(sc.model)
    mujoco.mj_forward(sc.model, d)
    block = sc.model.body(ds.MANIP_BODY).id
    assert abs(d.xpos[block][2] - 0.02 - h) < 1e-6  # resting on the top, 2 cm half height
    world_geoms = [g for g in range(sc.model.ngeom) if sc.model.geom_bodyid[g] == 0]
    assert all(d.geom_xpos[g][2] > 0 for g in world_geoms)  # nothing below the floor z = 0

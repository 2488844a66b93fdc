"""Any mesh is a tool: a bare mesh file is checked for units and size, repaired before its
mass properties, validated, segmented into parts when unlabelled (refused when unsure),
built in the cell even with flat parts, and handed over by ``handover demo``."""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pytest
import trimesh

from robot_handover.cli.main import main
from robot_handover.planning import tool_cache
from robot_handover.planning.tool_prep import PartInferenceRefused, prepare_tool
from robot_handover.tools import get_tool
from robot_handover.tools.loaders import load_mesh_tool
from robot_handover.tools.model import ToolModel, ToolPart

WORKSHOP = Path(os.environ.get("HANDOVER_WORKSHOP_TOOLS")
                or Path(__file__).resolve().parents[1] / ".." / "shared" / "datasets" / "workshop-tools")
needs_workshop = pytest.mark.skipif(not (WORKSHOP / "hammer" / "mesh.ply").is_file(),
                                    reason=f"Workshop Tools data set not found at {WORKSHOP} (set HANDOVER_WORKSHOP_TOOLS)")


@pytest.fixture(autouse=True)
def _own_cache(tmp_path, monkeypatch):
    monkeypatch.setenv("HANDOVER_CACHE_DIR", str(tmp_path / "cache"))
    tool_cache._MEMORY.clear()


def _stick(handle_r=0.014, handle_l=0.10, blade_r=0.004, blade_l=0.10) -> trimesh.Trimesh:
    """A screwdriver-like stick along x: a handle cylinder then a thin blade, in metres."""
    h = trimesh.creation.cylinder(radius=handle_r, height=handle_l, sections=24)
    h.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, [0, 1, 0]))
    h.apply_translation([-handle_l / 2, 0, 0])
    b = trimesh.creation.cylinder(radius=blade_r, height=blade_l, sections=16)
    b.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, [0, 1, 0]))
    b.apply_translation([blade_l / 2, 0, 0])
    return trimesh.util.concatenate([h, b])


def test_stl_is_repaired_before_its_mass_properties(tmp_path):
    m = _stick()
    path = tmp_path / "stick.stl"
    m.export(path)
    raw = trimesh.load(path, process=False)
    assert not raw.is_watertight  # an STL stores each triangle's corners apart
    tool = load_mesh_tool(path, units=None, density_kg_m3=1000.0)
    assert tool.info["volume_source"] == "mesh" and "convex hull" not in tool.source
    assert tool.mass_kg == pytest.approx(1000.0 * m.volume, rel=1e-6)
    # A small hole (one triangle missing) is filled; the volume stays the solid's.
    holed = trimesh.Trimesh(m.vertices, m.faces[1:], process=False)
    holed.export(tmp_path / "holed.stl")
    t2 = load_mesh_tool(tmp_path / "holed.stl", units=None)
    assert t2.info["repair"]["holes_filled"] and t2.info["volume_source"] == "mesh"
    assert t2.mass_kg == pytest.approx(tool.mass_kg, rel=1e-3)
    # A large opening is not closed: the hull gives the mass, and the model says so.
    keep = np.asarray(m.face_normals)[:, 0] < 0.99
    trimesh.Trimesh(m.vertices, m.faces[keep], process=False).export(tmp_path / "open.stl")
    t3 = load_mesh_tool(tmp_path / "open.stl", units=None)
    assert t3.info["volume_source"] == "convex hull" and "convex hull" in t3.info["mass_note"]
    # A given mass wins and scales the inertia.
    t4 = get_tool(str(path), mass_kg=0.25)
    assert t4.mass_kg == 0.25 and t4.info["mass_source"] == "given"
    assert np.allclose(t4.inertia_com_kgm2, tool.inertia_com_kgm2 * 0.25 / tool.mass_kg)


def test_units_rule_and_things_that_are_not_hand_tools(tmp_path, capsys):
    mm = _stick()
    mm.apply_scale(1000.0)
    mm.export(tmp_path / "in_mm.stl")
    with pytest.raises(ValueError, match=r"200 m, which is no hand tool.*in mm it would be 200 mm.*--units"):
        get_tool(str(tmp_path / "in_mm.stl"))
    t = get_tool(str(tmp_path / "in_mm.stl"), units="mm")
    assert np.max(t.mesh().extents) == pytest.approx(0.2, rel=1e-6)
    trimesh.creation.icosphere(radius=0.05).export(tmp_path / "ball.stl")
    with pytest.raises(ValueError, match="no elongated axis"):
        get_tool(str(tmp_path / "ball.stl"))
    trimesh.creation.box((2.0, 1.6, 0.01)).export(tmp_path / "plate.stl")
    with pytest.raises(ValueError, match="larger than a hand tool"):
        get_tool(str(tmp_path / "plate.stl"), units="m")
    # Through the command line: exit 2 and the reason, before any simulation.
    assert main(["demo", "--tool", str(tmp_path / "ball.stl"), "--out", str(tmp_path / "r")]) == 2
    assert "no elongated axis" in capsys.readouterr().err


def test_tool_model_validates_its_fields():
    box = trimesh.creation.box((0.1, 0.02, 0.02))
    part = ToolPart("handle", box, role="handle")
    ok = dict(name="t", parts=(part,), mass_kg=0.1, com_tool_m=np.zeros(3), inertia_com_kgm2=np.eye(3) * 1e-5)
    ToolModel(**ok)
    for change, msg in (({"mass_kg": 0.0}, "mass_kg"), ({"mass_kg": float("nan")}, "mass_kg"),
                        ({"parts": ()}, "at least one part"), ({"com_tool_m": np.zeros(2)}, "com_tool_m"),
                        ({"inertia_com_kgm2": np.diag([1e-5, 1e-5, -1e-6])}, "positive definite")):
        with pytest.raises(ValueError, match=msg):
            ToolModel(**{**ok, **change})
    with pytest.raises(ValueError, match="role 'blade'"):
        ToolPart("tip", box, role="blade")


def test_flat_part_that_crashed_the_build_now_builds():
    import mujoco

    from robot_handover.sim.scene import build_scene_spec, collision_hull

    handle = trimesh.creation.box((0.12, 0.03, 0.03))
    handle.apply_translation([-0.06, 0, 0])
    flat = trimesh.Trimesh([[0, -0.02, 0], [0.08, -0.02, 0], [0.08, 0.02, 0], [0, 0.02, 0], [0.04, 0, 0]],
                           [[0, 1, 4], [1, 2, 4], [2, 3, 4], [3, 0, 4]], process=False)
    tool = ToolModel("flat", (ToolPart("handle", handle, role="handle"), ToolPart("functional", flat, role="functional")),
                     0.2, np.zeros(3), np.eye(3) * 1e-4)
    # What the build used to hand MuJoCo: the part's own hull, which it refuses.
    spec = mujoco.MjSpec()
    hull = flat.convex_hull
    spec.add_mesh(name="tool_part1_functional", uservert=np.asarray(hull.vertices, float).ravel().tolist(),
                  userface=np.asarray(hull.faces, int).ravel().tolist())
    spec.worldbody.add_body().add_geom(type=mujoco.mjtGeom.mjGEOM_MESH, meshname="tool_part1_functional")
    with pytest.raises(ValueError, match="coplanar"):
        spec.compile()
    box = collision_hull(flat)
    assert np.sort(box.extents) == pytest.approx([0.001, 0.04, 0.08], abs=1e-6)
    model = build_scene_spec(tool).compile()
    assert model.ngeom > 0


def test_unsure_inference_is_refused_unless_confirmed_and_cached(tmp_path):
    trimesh.creation.box((0.25, 0.10, 0.03)).export(tmp_path / "slab.stl")
    with pytest.raises(PartInferenceRefused, match=r"confidence 0\.00 < 0\.60.*--infer-parts"):
        prepare_tool(str(tmp_path / "slab.stl"))
    t = prepare_tool(str(tmp_path / "slab.stl"), infer_parts=True)
    assert t.info["inferred_parts"]["confirmed"] and [p.role for p in t.parts] == ["handle", "functional"]
    _stick().export(tmp_path / "stick.stl")
    s = prepare_tool(str(tmp_path / "stick.stl"))
    assert s.info["inferred_parts"]["confidence"] > 0.9
    files = list((tmp_path / "cache").glob("*.pkl"))
    assert len(files) == 2  # one per prepared mesh; refusals are not cached
    tool_cache._MEMORY.clear()
    again = prepare_tool(str(tmp_path / "stick.stl"))
    assert again is not s and [len(p.mesh.faces) for p in again.parts] == [len(p.mesh.faces) for p in s.parts]


def test_wide_head_is_pinched_by_its_edge_clear_of_the_handle():
    from robot_handover.eval.plan_report import _kinematics
    from robot_handover.geometry import make_T
    from robot_handover.planning.grasp_handle_free import plan_handle_free_grasp

    handle = trimesh.creation.box((0.12, 0.025, 0.02))
    handle.apply_translation([-0.06, 0, 0.01])
    head = trimesh.creation.box((0.03, 0.11, 0.02))
    head.apply_translation([0.015, 0, 0.01])
    tool = ToolModel("tee", (ToolPart("handle", handle, role="handle"), ToolPart("head", head, role="functional")),
                     0.3, np.array([-0.02, 0, 0.01]), np.eye(3) * 1e-4)
    kin, ik = _kinematics(0.75)
    c, s = np.cos(np.pi / 2), np.sin(np.pi / 2)
    T = make_T(np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]]), [0.48, -0.22, 0.75])
    g, _ = plan_handle_free_grasp(tool, T, 0.75, ik, kin.gripper_max_opening_m)
    assert g.feasible, g.reason
    assert g.info["grasp_rule"] == "footprint" and "wider than the gripper" in g.info["topdown_refused"]
    p_tool = (np.linalg.inv(T) @ g.T_world_tcp_grasp)[:3, 3]
    assert p_tool[0] > 0.0 and abs(p_tool[1]) > 0.03  # on the head's arm, off the handle's line
    assert g.info["closing_angle_deg"] != 0.0 and g.width_m + 0.012 <= kin.gripper_max_opening_m


def test_bare_mesh_is_handed_over_by_demo(tmp_path):
    path = tmp_path / "stick.stl"
    _stick().export(path)
    out = tmp_path / "run"
    assert main(["demo", "--tool", str(path), "--seed", "0", "--out", str(out), "--no-plots"]) == 0
    rec = json.loads((out / "episode.json").read_text())
    assert rec["success"]
    m = rec["metrics"]
    # The load the wrist sees at rest after the lift (0.1 s averaged, the grasp check) is
    # the inferred solid's weight (1000 kg/m^3 x its volume): within the pads' hold's
    # ~0.02 N shift and 3 %, 0.04 N of the stick's 0.65 N (a density off by 10 % is told
    # apart). The carry's median, over its steady and accelerating ticks alike, is the
    # weight within 10 %: the wrist reads the force the motion needs (``sim.wrist_sensor``;
    # MuJoCo's own sensor read this stick at 1.00 N in the carry).
    weight = m["tool_weight_n"]
    lifted = next(e for e in rec["events"] if e["event"] == "lifted")
    assert lifted["expected_n"] == pytest.approx(weight)
    assert lifted["load_n"] == pytest.approx(weight, abs=0.02 + 0.03 * weight)
    assert m["carry_load_median_n"] == pytest.approx(weight, rel=0.10)


def test_huge_mesh_is_decimated_before_dense_steps(tmp_path):
    m = _stick()
    m = m.subdivide().subdivide().subdivide()  # ~2.6k faces
    path = tmp_path / "dense.stl"
    m.export(path)
    t = load_mesh_tool(path, units=None, max_faces=800)
    assert t.info["decimated_from_faces"] == len(m.faces)
    assert sum(len(p.mesh.faces) for p in t.parts) <= 1.05 * 800
    assert t.mass_kg == pytest.approx(1000.0 * m.volume, rel=0.03)  # the shape survives


def test_demo_options_reach_the_scenario_and_the_record():
    from robot_handover.cli.commands.demo import _config
    from robot_handover.cli.main import build_parser

    args = build_parser().parse_args(["demo", "--tool", "scan.stl", "--units", "mm", "--mass", "0.4", "--infer-parts"])
    cfg = _config(args)
    assert cfg.options == {"units": "mm", "mass_kg": 0.4, "infer_parts": True}
    assert _config(build_parser().parse_args(["demo"])).options == {}


def test_a_bent_arm_is_closed_on_squarely_not_across_its_slant():
    """An L key's short arm (12 mm thick, 60 mm long) bent 30 deg off the lateral axis:
    crossed along the lateral axis (the first direction tried) the pads would meet it
    24 mm wide and turn it flat between them as they close (the Workshop allen key,
    planned at 18 mm, closed to 10 mm and was refused as missed); the grasp closes across
    the arm instead, at its own width."""
    from robot_handover.eval.plan_report import _kinematics
    from robot_handover.geometry import make_T
    from robot_handover.planning.grasp_footprint import plan_footprint_grasp

    long_arm = trimesh.creation.box((0.15, 0.012, 0.011))
    long_arm.apply_translation([-0.075, 0, 0.0055])
    d = np.array([np.cos(np.radians(-60.0)), np.sin(np.radians(-60.0)), 0.0])  # the short arm's axis
    u = np.array([-d[1], d[0], 0.0])
    short = trimesh.creation.box((0.06, 0.012, 0.011),
                                 transform=make_T(np.column_stack([d, u, [0.0, 0.0, 1.0]]),
                                                  np.array([0.006, 0.0, 0.0055]) + 0.03 * d))
    tool = ToolModel("key", (ToolPart("long_arm", long_arm, role="handle"),
                             ToolPart("short_arm", short, role="functional")),
                     0.13, np.array([-0.06, 0.0, 0.0055]), np.eye(3) * 1e-5)
    kin, ik = _kinematics(0.75)
    T = make_T(np.eye(3), [0.45, -0.2, 0.75])
    g = plan_footprint_grasp(tool, T, 0.75, ik, kin.gripper_max_opening_m)
    assert g.feasible, g.reason
    assert g.part == "short_arm"
    assert g.width_m < 0.016  # the arm's own 12 mm (+ sampling), not the slanted 24 mm
    closing = g.T_world_tcp_grasp[:3, 1]
    assert abs(float(np.dot(closing, d))) < np.sin(np.radians(20.0))  # across the arm


def test_a_round_bowl_is_not_gripped_near_its_rim():
    """A ladle-like tool: a handle and an 80 mm round, 30 mm deep bowl. Across its middle
    the bowl is too wide for the opening; near its rim the pads would meet it on a side
    that curves away from them and squeeze it out (the library ladle, gripped 38 mm from
    its bowl's centre: the pads closed to 3 mm in every full-chain episode). The footprint
    search refuses the bowl and closes on the neck instead."""
    from robot_handover.eval.plan_report import _kinematics
    from robot_handover.geometry import make_T
    from robot_handover.planning.grasp_footprint import plan_footprint_grasp

    handle = trimesh.creation.box((0.20, 0.016, 0.03))
    handle.apply_translation([-0.16, 0.0, 0.015])
    neck = trimesh.creation.box((0.05, 0.014, 0.012))
    neck.apply_translation([-0.035, 0.0, 0.024])
    bowl = trimesh.creation.cylinder(radius=0.04, height=0.03, sections=64)
    bowl.apply_translation([0.04, 0.0, 0.015])
    tool = ToolModel("round-ladle", (ToolPart("handle", handle, role="handle"), ToolPart("neck", neck, role="other"),
                                     ToolPart("bowl", bowl, role="functional")),
                     0.2, np.array([0.0, 0.0, 0.015]), np.eye(3) * 1e-4)
    kin, ik = _kinematics(0.75)
    g = plan_footprint_grasp(tool, make_T(np.eye(3), [0.45, -0.2, 0.75]), 0.75, ik, kin.gripper_max_opening_m)
    assert g.feasible, g.reason
    assert g.part == "neck", (g.part, g.width_m)
    only_bowl = ToolModel("bowl", (ToolPart("handle", handle, role="handle"), ToolPart("bowl", bowl, role="functional")),
                          0.2, np.array([0.04, 0.0, 0.015]), np.eye(3) * 1e-4)
    g2 = plan_footprint_grasp(only_bowl, make_T(np.eye(3), [0.45, -0.2, 0.75]), 0.75, ik, kin.gripper_max_opening_m)
    assert not g2.feasible and "curving away" in g2.reason, g2.reason

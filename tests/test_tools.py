"""The tools layer: procedural library, Workshop Tools loader, mesh-file loader, registry, CLI."""

from __future__ import annotations

import json
import os
import time
from pathlib import Path

import numpy as np
import pytest
import trimesh
import yaml
from scipy.spatial import ConvexHull

from robot_handover.tools import (
    get_tool,
    library_names,
    list_tools,
    load_mesh_tool,
    load_workshop_cloud,
    load_workshop_tool,
)
from robot_handover.tools.library import combine_mass_properties, make_screwdriver
from robot_handover.tools.model import FUNCTIONAL, HANDLE

WORKSHOP = Path(
    os.environ.get("HANDOVER_WORKSHOP_TOOLS")
    or Path(__file__).resolve().parents[1] / ".." / "shared" / "datasets" / "workshop-tools"
)
needs_workshop = pytest.mark.skipif(
    not (WORKSHOP / "hammer" / "mesh.ply").is_file(),
    reason=f"Workshop Tools data set not found at {WORKSHOP} (set HANDOVER_WORKSHOP_TOOLS)",
)

#: Robotiq 2F-85 maximum opening [m]; a grasp region must be at most ~70 mm wide to leave margin.
GRIPPER_MAX_OPENING_M = 0.085
GRASP_REGION_MAX_WIDTH_M = 0.070

PROCEDURAL = library_names()


# --------------------------------------------------------------------------- procedural library


def test_library_has_the_required_tools_and_builds_fast():
    required = {"screwdriver", "spoon", "knife", "hammer", "spatula", "metal_spoon", "stubby_screwdriver"}
    assert required <= set(PROCEDURAL)
    t0 = time.perf_counter()
    for name in PROCEDURAL:
        get_tool(name)
    assert time.perf_counter() - t0 < 0.5  # cached or not, the whole library is cheap


@pytest.mark.parametrize("name", PROCEDURAL)
def test_procedural_tool_parts_and_frame(name):
    tool = get_tool(name)
    assert tool.parts_with_role(HANDLE) and tool.parts_with_role(FUNCTIONAL)
    assert tool.part(HANDLE).role == HANDLE and tool.part(FUNCTIONAL).role == FUNCTIONAL
    for p in tool.parts:
        assert p.mesh.is_convex and p.mesh.is_volume, f"{name}.{p.name} must be one convex solid"
        assert p.name in tool.rgba
    b = tool.bounds_m()
    # Origin at the bounding-box centre; x is the longest extent (the primary axis).
    np.testing.assert_allclose((b[0] + b[1]) / 2, 0.0, atol=1e-9)
    ext = b[1] - b[0]
    assert ext[0] == ext.max()
    # Handle toward -x, functional end toward +x.
    assert tool.part(HANDLE).mesh.centroid[0] < tool.part(FUNCTIONAL).mesh.centroid[0]
    # Metres, not millimetres: hand tools are 5 cm .. 50 cm long and weigh 20 g .. 1 kg.
    assert 0.05 < ext[0] < 0.5
    assert 0.02 < tool.mass_kg < 1.0
    if tool.T_tool_humangrasp is not None:
        p_grasp = tool.T_tool_humangrasp[:3, 3]
        hb = tool.part(HANDLE).mesh.bounds
        assert np.all(p_grasp >= hb[0] - 1e-9) and np.all(p_grasp <= hb[1] + 1e-9)


def test_screwdriver_dimensions_in_metres():
    sd = get_tool("screwdriver")
    h = sd.part("handle").mesh.extents
    np.testing.assert_allclose(h, [0.100, 0.028, 0.028], atol=1e-9)
    assert sd.bounds_m()[1, 0] - sd.bounds_m()[0, 0] == pytest.approx(0.200, abs=1e-9)
    # Shaft: hexagon 6 mm across flats.
    assert sd.part("shaft").mesh.extents[2] == pytest.approx(0.006, abs=1e-9)
    # ~0.1 kg: handle 0.1 m x octagon area 8 a^2 tan(pi/8) (a = 14 mm) x 1150 kg/m^3 plus a steel shaft.
    assert sd.mass_kg == pytest.approx(0.10, rel=0.1)
    assert get_tool("hammer").mass_kg == pytest.approx(0.45, rel=0.1)


def test_stubby_and_metal_spoon_differ_from_source_tools():
    sd, st = get_tool("screwdriver"), get_tool("stubby_screwdriver")
    len_ratio = np.ptp(st.bounds_m()[:, 0]) / np.ptp(sd.bounds_m()[:, 0])
    assert len_ratio < 0.6
    assert len(st.part("handle").mesh.vertices) != len(sd.part("handle").mesh.vertices)  # 6 vs 8 sides
    wood, metal = get_tool("spoon"), get_tool("metal_spoon")
    assert np.ptp(metal.bounds_m()[:, 0]) < 0.75 * np.ptp(wood.bounds_m()[:, 0])
    assert metal.part("handle").mesh.extents[2] < 0.5 * wood.part("handle").mesh.extents[2]


def test_hazard_flags():
    for name in ("knife", "chisel", "screwdriver"):
        assert get_tool(name).part(FUNCTIONAL).hazardous, name
    for name in ("spoon", "hammer", "spatula", "ladle"):
        assert not any(p.hazardous for p in get_tool(name).parts), name


@pytest.mark.parametrize("name", PROCEDURAL)
def test_mass_properties_consistent_with_geometry(name):
    tool = get_tool(name)
    # Mass and COM equal the density-weighted sums over the parts (densities set on the part meshes).
    masses = np.array([p.mesh.density * p.mesh.volume for p in tool.parts])
    assert tool.mass_kg == pytest.approx(masses.sum(), rel=1e-9)
    com = (masses[:, None] * np.array([p.mesh.center_mass for p in tool.parts])).sum(0) / masses.sum()
    np.testing.assert_allclose(tool.com_tool_m, com, atol=1e-12)
    b = tool.bounds_m()
    assert np.all(tool.com_tool_m > b[0]) and np.all(tool.com_tool_m < b[1])
    inertia = tool.inertia_com_kgm2
    np.testing.assert_allclose(inertia, inertia.T, atol=1e-15)
    ev = np.linalg.eigvalsh(inertia)
    assert ev.min() > 0
    # A rigid body's principal moments obey the triangle inequality.
    assert ev[0] + ev[1] >= ev[2] * (1 - 1e-9)
    # Smallest moment about the primary axis: a long thin body spins most easily about its length.
    assert np.argmin(np.diag(inertia)) == 0


def test_combine_mass_properties_two_point_masses():
    m, c, inertia = combine_mass_properties([1.0, 3.0], [[0, 0, 0], [0.4, 0, 0]], np.zeros((2, 3, 3)))
    assert m == 4.0
    np.testing.assert_allclose(c, [0.3, 0, 0])
    # I_yy = I_zz = sum m d^2 = 1 * 0.3^2 + 3 * 0.1^2 = 0.12.
    np.testing.assert_allclose(inertia, np.diag([0.0, 0.12, 0.12]), atol=1e-12)


@pytest.mark.parametrize("name", PROCEDURAL)
def test_rests_stably_on_a_table(name):
    """The convex hull's lowest face is flat (normal -z) and its support polygon contains
    the COM's projection with margin, so the tool neither rolls nor tips."""
    tool = get_tool(name)
    hull = tool.mesh().convex_hull
    z_min = hull.vertices[:, 2].min()
    down = hull.face_normals[:, 2] < -1 + 1e-9
    assert down.any(), "no face with a downward normal: the tool would roll"
    contact = hull.vertices[np.abs(hull.vertices[:, 2] - z_min) < 1e-7, :2]
    poly = ConvexHull(contact)
    # Signed distance of the COM projection to each support edge (negative inside).
    d = poly.equations[:, :2] @ tool.com_tool_m[:2] + poly.equations[:, 2]
    margin = -d.max()
    assert margin > 0.002, f"COM projection only {margin * 1e3:.1f} mm inside the support polygon"


@pytest.mark.parametrize("name", PROCEDURAL)
def test_graspable_top_down_away_from_handle(name):
    """Some non-handle part is narrow enough across the primary axis for a 2F-85 grasp."""
    tool = get_tool(name)
    widths = [p.mesh.extents[1] for p in tool.parts if p.role != HANDLE]
    assert min(widths) <= GRASP_REGION_MAX_WIDTH_M < GRIPPER_MAX_OPENING_M


def test_parametrised_variant():
    long_sd = make_screwdriver(shaft_length_m=0.2)
    assert np.ptp(long_sd.bounds_m()[:, 0]) == pytest.approx(0.3, abs=1e-9)
    assert long_sd.mass_kg > get_tool("screwdriver").mass_kg
    with pytest.raises(ValueError, match="shaft_length_m"):
        make_screwdriver(shaft_length_m=-0.1)


# --------------------------------------------------------------------------- registry and bad input


def test_unknown_name_lists_known_tools():
    with pytest.raises(KeyError) as exc:
        get_tool("sonic_screwdriver")
    msg = str(exc.value)
    assert "sonic_screwdriver" in msg
    for name in ("screwdriver", "hammer", "spoon"):
        assert name in msg
    assert list_tools() == sorted(list_tools())


def test_missing_file_names_the_path(tmp_path):
    missing = tmp_path / "nothing_here.stl"
    with pytest.raises(FileNotFoundError, match="nothing_here.stl"):
        get_tool(str(missing))
    with pytest.raises(FileNotFoundError, match="nothing_here.stl"):
        load_mesh_tool(missing)


def test_malformed_mesh_files_name_file_and_problem(tmp_path):
    empty = tmp_path / "empty.stl"
    empty.write_bytes(b"")
    with pytest.raises(ValueError, match=r"empty\.stl.*empty"):
        get_tool(str(empty))
    junk = tmp_path / "junk.ply"
    junk.write_bytes(b"this is not a mesh\x00\x01\x02")
    with pytest.raises(ValueError, match=r"junk\.ply"):
        get_tool(str(junk))
    nan = tmp_path / "nan.obj"
    nan.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 nan\nf 1 2 3\nf 1 2 4\nf 1 3 4\nf 2 3 4\n")
    with pytest.raises(ValueError, match=r"nan\.obj.*NaN"):
        get_tool(str(nan))
    flat = tmp_path / "flat.obj"
    flat.write_text("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3\nf 1 3 4\n")
    with pytest.raises(ValueError, match=r"flat\.obj.*zero volume"):
        get_tool(str(flat))
    wrong = tmp_path / "tool.step"
    wrong.write_text("ISO-10303-21;")
    with pytest.raises(ValueError, match="unsupported format"):
        load_mesh_tool(wrong)


def test_plain_mesh_units_mass_and_labels(tmp_path):
    # Two boxes along x in millimetres: a 100 mm handle and a 50 mm head, coloured by part.
    handle = trimesh.creation.box(bounds=[[0, -10, -10], [100, 10, 10]])
    head = trimesh.creation.box(bounds=[[100, -20, -10], [150, 20, 10]])
    handle.visual.face_colors = [200, 0, 0, 255]
    head.visual.face_colors = [0, 0, 200, 255]
    mesh = trimesh.util.concatenate([handle, head])
    path = tmp_path / "mallet.ply"
    mesh.export(path)
    body = load_mesh_tool(path, units="mm")
    assert [p.name for p in body.parts] == ["body"] and body.parts[0].role == "other"
    np.testing.assert_allclose(body.bounds_m(), [[0, -0.02, -0.01], [0.15, 0.02, 0.01]], atol=1e-9)
    volume = 0.1 * 0.02 * 0.02 + 0.05 * 0.04 * 0.02
    assert body.mass_kg == pytest.approx(1000.0 * volume, rel=1e-6)
    sidecar = tmp_path / "mallet.parts.json"
    sidecar.write_text(json.dumps({
        "handle": {"colour": [200, 0, 0]},
        "head": {"colour": [0, 0, 200], "role": "functional"},
    }))
    tool = load_mesh_tool(path, units="mm", mass_kg=0.3)
    assert tool.mass_kg == 0.3
    assert tool.part("handle").role == HANDLE and tool.part(FUNCTIONAL).name == "head"
    assert tool.part("head").mesh.bounds[0, 0] == pytest.approx(0.1, abs=1e-9)
    # Face indices work too, and a bad index is named.
    labels = tmp_path / "labels.yaml"
    labels.write_text(yaml.safe_dump({"parts": {"handle": {"faces": list(range(12))}}}))
    t2 = load_mesh_tool(path, units="mm", labels=labels)
    assert [p.name for p in t2.parts] == ["handle", "rest"]
    with pytest.raises(ValueError, match="out of range"):
        load_mesh_tool(path, units="mm", labels={"handle": {"faces": [99999]}})
    with pytest.raises(ValueError, match="units"):
        load_mesh_tool(path, units="inch")


# --------------------------------------------------------------------------- Workshop Tools


@needs_workshop
def test_workshop_hammer_units_parts_mass():
    hammer = get_tool("workshop:hammer")
    ext = hammer.bounds_m()[1] - hammer.bounds_m()[0]
    # Metres after the x 1e-3 conversion: ~0.31 m long, not 311.
    assert 0.25 < ext.max() < 0.35
    inertia = yaml.safe_load((WORKSHOP / "hammer" / "Inertia.yaml").read_text())["OBJECT"]
    assert hammer.mass_kg == pytest.approx(0.6897, abs=1e-9)
    np.testing.assert_allclose(hammer.com_tool_m, inertia["COM_WRT_MESH"], atol=1e-12)
    np.testing.assert_allclose(hammer.T_tool_humangrasp, inertia["GRASP_WRT_MESH"], atol=1e-12)
    assert {p.name: p.role for p in hammer.parts} == {"handle": HANDLE, "shaft": "other", "head": FUNCTIONAL}
    # The human grasp frame's origin lies on the handle.
    hb = hammer.part(HANDLE).mesh.bounds
    g = hammer.T_tool_humangrasp[:3, 3]
    assert np.all(g >= hb[0]) and np.all(g <= hb[1])
    # The COM lies within the bounds and toward the steel head (+y) from the grasp.
    assert hammer.com_tool_m[1] > g[1]


@needs_workshop
def test_workshop_cloud_agrees_with_converted_mesh():
    folder = WORKSHOP / "hammer"
    hammer = load_workshop_tool(folder)
    cloud = load_workshop_cloud(folder, hammer)
    assert cloud.points_m.shape == (2000, 3) and cloud.labels.shape == (2000,)
    # Same frame once the mesh is scaled by 1e-3: the points lie on the surface.
    assert np.median(cloud.distance_to_mesh_m) < 0.002
    assert np.percentile(cloud.distance_to_mesh_m, 99) < 0.002
    assert cloud.label_to_part == {0: "handle", 1: "head", 2: "shaft"}
    # Most points of each label lie on the part it maps to.
    names = np.array([p.name for p in hammer.parts])
    agree = np.mean(names[cloud.point_part] == np.array([cloud.label_to_part[int(l)] for l in cloud.labels]))
    assert agree > 0.9


@needs_workshop
def test_workshop_unscaled_mesh_would_not_agree():
    """The agreement check can fail: the mesh left in millimetres is 1000x off."""
    cloud_pts = load_workshop_cloud(WORKSHOP / "screwdriver").points_m
    raw = trimesh.load(WORKSHOP / "screwdriver" / "mesh.ply", process=False)
    assert np.ptp(raw.vertices[:, 2]) > 100 * np.ptp(cloud_pts[:, 2])


@needs_workshop
@pytest.mark.parametrize("name", ["adjustable-wrench", "c-clamp", "hacksaw", "screwdriver", "pliers", "vise-grip"])
def test_workshop_tools_have_handle_and_functional(name):
    tool = get_tool(f"workshop:{name}")
    assert tool.parts_with_role(HANDLE) and tool.parts_with_role(FUNCTIONAL)
    assert "rest" not in [p.name for p in tool.parts]  # every face claimed by the rule table
    # The parts tile the surface: cut triangles split, none lost or doubled.
    area_m2 = trimesh.load(WORKSHOP / name / "mesh.ply", process=False).area * 1e-6
    assert sum(p.mesh.area for p in tool.parts) == pytest.approx(area_m2, rel=1e-6)
    # The handle holds (or is nearest to) the grasp frame's origin, except where the
    # rule table documents otherwise (the hacksaw's grasp frame is on its frame bar).
    g = tool.T_tool_humangrasp[:3, 3]
    nearest = min(tool.parts, key=lambda p: np.min(np.linalg.norm(p.mesh.triangles_center - g, axis=1)))
    assert (nearest.role == HANDLE) == (name != "hacksaw")
    if name == "hacksaw":
        assert tool.part("blade").hazardous


def test_cli_list_and_show(capsys):
    from robot_handover.cli.main import main

    assert main(["tools", "list", "--no-workshop", "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert {r["name"] for r in rows} == set(PROCEDURAL)
    sd = next(r for r in rows if r["name"] == "screwdriver")
    assert sd["length_m"] == pytest.approx(0.2) and sd["parts"] == ["handle", "shaft", "tip"]
    assert main(["tools", "show", "knife", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert any(p["hazardous"] and p["role"] == FUNCTIONAL for p in d["parts"])
    assert main(["tools", "show", "sonic_screwdriver"]) == 2
    assert "screwdriver" in capsys.readouterr().err


# --------------------------------------------------------------------------- collision pieces


def _voxel_surface(occ: np.ndarray, pitch_m: float) -> trimesh.Trimesh:
    """Watertight surface of the union of filled voxels (nx, ny, nz), each ``pitch_m`` wide."""
    occ = np.pad(np.asarray(occ, bool), 1)
    quads = []
    for ax in range(3):
        u, v = [a for a in range(3) if a != ax]
        for sgn in (-1, 1):
            for idx in np.argwhere(occ & ~np.roll(occ, -sgn, axis=ax)):
                base = idx.astype(float)
                base[ax] += sgn > 0
                quad = []
                for du, dv in ((0, 0), (1, 0), (1, 1), (0, 1)):
                    c = base.copy()
                    c[u] += du
                    c[v] += dv
                    quad.append(c)
                quads.append(quad)
    q = np.array(quads) * pitch_m
    mesh = trimesh.Trimesh(**trimesh.triangles.to_kwargs(np.concatenate([q[:, [0, 1, 2]], q[:, [0, 2, 3]]])))
    mesh.fix_normals()
    return mesh


def test_convex_pieces_keep_convex_parts_and_split_a_u(monkeypatch, tmp_path):
    from robot_handover.tools.collision import coacd_available, concavity_m, convex_pieces, tool_convex_pieces

    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    sd = get_tool("screwdriver")
    pieces = tool_convex_pieces(sd)
    assert {k: len(v) for k, v in pieces.items()} == {"handle": 1, "shaft": 1, "tip": 1}
    assert pieces["handle"][0] is sd.part("handle").mesh
    # A U of 11 voxels of 20 mm: its hull adds the 30 mm-deep notch.
    occ = np.zeros((5, 4, 1), bool)
    occ[:, 0] = occ[0, :] = occ[4, :] = True
    u = _voxel_surface(occ, 0.02)
    assert u.is_watertight and u.volume == pytest.approx(11 * 0.02**3, rel=1e-9)
    assert concavity_m(u) == pytest.approx(0.03, abs=2e-3)
    if not coacd_available():
        pytest.skip("coacd not installed: convex_pieces falls back to one hull per part")
    split = convex_pieces(u)
    assert len(split) >= 2 and all(p.is_convex for p in split)
    # The pieces cover the U without filling the notch (the hull would be 16 voxels).
    assert sum(p.volume for p in split) < 1.1 * u.volume


@needs_workshop
def test_workshop_cut_planes_split_triangles_exactly():
    wrench = get_tool("workshop:adjustable-wrench")
    assert wrench.part("handle").mesh.bounds[1, 0] <= 1e-9
    assert wrench.part("jaws").mesh.bounds[0, 0] >= 0.07 - 1e-9
    neck = wrench.part("neck").mesh.bounds
    assert neck[0, 0] >= -1e-9 and neck[1, 0] <= 0.07 + 1e-9
    # A folder path works the same as workshop:<name>.
    assert get_tool(str(WORKSHOP / "adjustable-wrench")) is wrench

"""Load tools from files: the Workshop Tools format and plain mesh files (layer 2).

Workshop Tools (Nadeau, Giamou and Kelly, ICRA 2023; one folder per tool):

* ``mesh.ply`` -- watertight triangle mesh in **millimetres**, faces coloured by
  CAD part. Converted here to metres (x 1e-3) *in the file's own frame*, so the
  tool frame of a loaded tool is the dataset's mesh frame and its points compare
  directly with the point cloud and with ``Inertia.yaml``.
* ``point-cloud.ply`` -- 2,000 surface points in metres, one ``segmentation``
  label per point (:func:`load_workshop_cloud`).
* ``Inertia.yaml`` -- MASS [kg], COM_WRT_MESH [m], INERTIA_WRT_COM [kg m^2],
  GRASP_WRT_MESH (4x4, the frame where a person would intuitively hold it).

The face colours are the CAD appearance, not always one colour per part (the
adjustable wrench is one steel colour from its handle to its jaws, pliers arms
share a colour), and the point-cloud labels do not always separate a handle from
a working end either. So each tool has a documented rule table
(:data:`WORKSHOP_PART_RULES`) that names the parts from the face colours and,
where the colours do not separate handle and working end, from a cut plane
across the tool's primary axis (triangles cut along it), chosen from the
geometry and ``Materials.txt``. A tool folder not in the table gets generic
parts: one per face colour, the one containing (or nearest) the grasp frame's
origin is the handle, the one farthest from it the functional end.

Plain meshes (``.stl``, ``.obj``, ``.ply``): :func:`load_mesh_tool` with an
optional part labelling (argument or sidecar ``<mesh>.parts.json`` /
``<mesh>.parts.yaml``) mapping face indices or face colours to part names.
"""

from __future__ import annotations

import functools
import json
import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping

import numpy as np
import trimesh
import yaml
from numpy.typing import NDArray

from robot_handover.geometry.bbox import min_volume_obb
from robot_handover.geometry.transforms import check_transform
from robot_handover.tools.mesh_checks import (
    MAX_FACES,
    check_hand_tool_shape,
    check_units_plausible,
    decimate,
    is_closed_surface,
    mass_properties,
    repair_mesh,
    unit_scale,
)
from robot_handover.tools.model import FUNCTIONAL, HANDLE, ROLES, ToolModel, ToolPart

Array = NDArray[np.float64]

#: Scale of the Workshop Tools meshes: millimetres to metres.
WORKSHOP_MESH_SCALE = 1e-3

#: Environment variable that overrides the Workshop Tools folder.
WORKSHOP_ENV = "HANDOVER_WORKSHOP_TOOLS"

MESH_SUFFIXES = (".stl", ".obj", ".ply")


def default_workshop_root() -> Path:
    """The Workshop Tools folder: ``$HANDOVER_WORKSHOP_TOOLS`` or ``shared/datasets/workshop-tools``
    beside the repository root (may not exist)."""
    env = os.environ.get(WORKSHOP_ENV)
    if env:
        return Path(env)
    return (Path(__file__).resolve().parents[3] / ".." / "shared" / "datasets" / "workshop-tools").resolve()


def workshop_tool_names(root: Path | None = None) -> list[str]:
    """Names of the tool folders under ``root`` (default :func:`default_workshop_root`); [] if absent."""
    root = default_workshop_root() if root is None else Path(root)
    if not root.is_dir():
        return []
    return sorted(p.name for p in root.iterdir() if is_workshop_folder(p))


def is_workshop_folder(path: Path) -> bool:
    """True when ``path`` is a folder with ``mesh.ply`` and ``Inertia.yaml``."""
    path = Path(path)
    return path.is_dir() and (path / "mesh.ply").is_file() and (path / "Inertia.yaml").is_file()


# --------------------------------------------------------------------------- part rules


@dataclass(frozen=True)
class PartRule:
    """Which faces of a Workshop mesh make one named part.

    Surface belongs to the first rule (in table order) whose colour set contains
    its face colour (``colours`` None: any colour) and, when ``axis`` is set,
    whose interval ``[lo_m, hi_m)`` along that mesh-frame axis [m] contains it;
    triangles that cross a bound are cut along the plane.

    Attributes:
        name: part name.
        role: "handle", "functional" or "other".
        hazardous: True for blades and teeth.
        colours: face colours (r, g, b) 0-255 of this part, or None.
        axis: 0, 1, 2 for a cut across the mesh-frame x, y, z axis, or None.
        lo_m: lower cut bound [m] (inclusive).
        hi_m: upper cut bound [m] (exclusive).
    """

    name: str
    role: str
    hazardous: bool = False
    colours: tuple[tuple[int, int, int], ...] | None = None
    axis: int | None = None
    lo_m: float = -math.inf
    hi_m: float = math.inf


_STEEL_WRENCH = ((165, 158, 150),)

#: Per-tool part rules (the choices, from ``Materials.txt`` and the geometry):
#:
#: =================  ==========================================================
#: tool               handle / functional / other (why)
#: =================  ==========================================================
#: adjustable-wrench  handle x < 0 (grasp frame at x = -0.075); neck 0 <= x < 0.07;
#:                    jaws x >= 0.07 functional (fixed and movable jaw, worm);
#:                    spindle: the brass thumbwheel spindle (Materials.txt).
#: allen-key          long_arm (y < -0.01, holds the grasp frame) handle;
#:                    short_arm (y >= -0.01, the end driven into the screw) functional.
#: c-clamp            frame (cast steel C, holds the grasp frame) handle; screw
#:                    (chrome) and swivel_pad functional (they clamp);
#:                    t_bar: the brass turning handle of the screw, other.
#: hacksaw            handle: the oak handle (Materials.txt "Handle"); blade
#:                    (carbon steel, 1 mm plate) functional, hazardous (teeth);
#:                    frame (main link and butterfly nut), blade_holders, washer
#:                    other. The dataset's grasp frame lies on the frame's back
#:                    bar (the second hand's hold), not on the handle: kept as
#:                    given in T_tool_humangrasp.
#: hammer             handle (rubber), shaft (aluminium) other, head (steel) functional.
#: measuring-tape     case handle; tape (the yellow faces) functional.
#: pliers             handles x >= 0.095 (grasp frame at x = 0.24) handle;
#:                    jaws x < 0.095 (jaws and pivot) functional.
#: ruler              grip x < 0.04 (grasp frame at x = 0.02) handle; scale x >= 0.04
#:                    functional (the measuring edge).
#: screwdriver        handle (PVC) handle; blade (chrome steel shaft and tip)
#:                    functional, hazardous (tip).
#: vise-grip          jaws z < 0.005 functional; handles z >= 0.04 (both arms, the
#:                    grasp frame at z = 0.1 lies between them) handle; body
#:                    0.005 <= z < 0.04 (pivots, spring, rivets) other.
#: =================  ==========================================================
WORKSHOP_PART_RULES: dict[str, tuple[PartRule, ...]] = {
    "adjustable-wrench": (
        PartRule("spindle", "other", colours=((165, 132, 0),)),
        PartRule("handle", HANDLE, colours=_STEEL_WRENCH, axis=0, hi_m=0.0),
        PartRule("neck", "other", colours=_STEEL_WRENCH, axis=0, lo_m=0.0, hi_m=0.07),
        PartRule("jaws", FUNCTIONAL, colours=_STEEL_WRENCH, axis=0, lo_m=0.07),
    ),
    "allen-key": (
        PartRule("long_arm", HANDLE, axis=1, hi_m=-0.01),
        PartRule("short_arm", FUNCTIONAL, axis=1, lo_m=-0.01),
    ),
    "c-clamp": (
        PartRule("frame", HANDLE, colours=((135, 140, 140),)),
        PartRule("swivel_pad", FUNCTIONAL, colours=((192, 192, 192),)),
        PartRule("screw", FUNCTIONAL, colours=((229, 229, 229),)),
        PartRule("t_bar", "other", colours=((165, 132, 0),)),
    ),
    "hacksaw": (
        PartRule("handle", HANDLE, colours=((232, 113, 8),)),
        PartRule("blade", FUNCTIONAL, hazardous=True, colours=((135, 140, 140),)),
        PartRule("frame", "other", colours=((229, 229, 229),)),
        PartRule("blade_holders", "other", colours=((0, 0, 0),)),
        PartRule("washer", "other", colours=((198, 193, 188),)),
    ),
    "hammer": (
        PartRule("handle", HANDLE, colours=((75, 75, 75),)),
        PartRule("shaft", "other", colours=((229, 234, 237),)),
        PartRule("head", FUNCTIONAL, colours=((192, 192, 192),)),
    ),
    "measuring-tape": (
        PartRule("tape", FUNCTIONAL, colours=((255, 255, 128),)),
        PartRule("case", HANDLE),
    ),
    "pliers": (
        PartRule("handles", HANDLE, axis=0, lo_m=0.095),
        PartRule("jaws", FUNCTIONAL, axis=0, hi_m=0.095),
    ),
    "ruler": (
        PartRule("grip", HANDLE, axis=0, hi_m=0.04),
        PartRule("scale", FUNCTIONAL, axis=0, lo_m=0.04),
    ),
    "screwdriver": (
        PartRule("handle", HANDLE, colours=((2, 61, 210),)),
        PartRule("blade", FUNCTIONAL, hazardous=True, colours=((229, 229, 229),)),
    ),
    "vise-grip": (
        PartRule("jaws", FUNCTIONAL, axis=2, hi_m=0.005),
        PartRule("handles", HANDLE, axis=2, lo_m=0.04),
        PartRule("body", "other", axis=2, lo_m=0.005, hi_m=0.04),
    ),
}


# --------------------------------------------------------------------------- mesh validation


def _read_mesh(path: Path, units: str = "m") -> trimesh.Trimesh:
    """Read one triangle mesh, scaled to metres; clear errors naming ``path``.

    Raises:
        FileNotFoundError: the file does not exist.
        ValueError: wrong suffix, unreadable, empty, non-finite, or unknown ``units``.
    """
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"mesh file not found: {path}")
    if not path.is_file():
        raise ValueError(f"mesh path is not a file: {path}")
    if path.suffix.lower() not in MESH_SUFFIXES:
        raise ValueError(f"mesh file {path}: unsupported format {path.suffix!r}; expected one of {MESH_SUFFIXES}")
    scale = unit_scale(units)
    if path.stat().st_size == 0:
        raise ValueError(f"mesh file {path} is empty (0 bytes)")
    try:
        loaded = trimesh.load(str(path), force="mesh", process=False)
    except Exception as exc:  # trimesh raises many types for corrupt files
        raise ValueError(f"mesh file {path} is unreadable: {type(exc).__name__}: {exc}") from exc
    if not isinstance(loaded, trimesh.Trimesh):
        raise ValueError(f"mesh file {path} holds no triangle mesh (got {type(loaded).__name__})")
    if len(loaded.faces) == 0 or len(loaded.vertices) < 4:
        raise ValueError(f"mesh file {path} has no triangles ({len(loaded.vertices)} vertices, {len(loaded.faces)} faces)")
    if not np.all(np.isfinite(loaded.vertices)):
        n_bad = int((~np.isfinite(loaded.vertices)).any(axis=1).sum())
        raise ValueError(f"mesh file {path} has {n_bad} vertices with NaN or inf coordinates")
    if scale != 1.0:
        loaded.apply_scale(scale)
    hull_volume = _hull_volume(loaded.vertices)
    if not hull_volume > 1e-12:
        raise ValueError(f"mesh file {path} encloses zero volume (flat or degenerate: convex hull {hull_volume:.3e} m^3)")
    return loaded


def _hull_volume(vertices: Array) -> float:
    """Volume [m^3] of the convex hull of ``vertices`` (N, 3); 0 when degenerate."""
    from scipy.spatial import ConvexHull, QhullError

    try:
        return float(ConvexHull(np.asarray(vertices, dtype=float)).volume)
    except (QhullError, ValueError):
        return 0.0


def _face_rgb(mesh: trimesh.Trimesh) -> NDArray[np.uint8]:
    """Face colours (F, 3) 0-255 of a mesh (from face or vertex colours)."""
    return np.asarray(mesh.visual.face_colors, dtype=np.uint8)[:, :3]


def _submesh(mesh: trimesh.Trimesh, face_index: NDArray[np.int64]) -> trimesh.Trimesh:
    """The faces ``face_index`` of ``mesh`` as their own mesh (unused vertices removed)."""
    sub = mesh.submesh([face_index], append=True, repair=False)
    return sub


# --------------------------------------------------------------------------- Workshop Tools


@dataclass(frozen=True, eq=False)
class WorkshopCloud:
    """The labelled point cloud of a Workshop tool, in the tool (mesh) frame.

    Attributes:
        points_m: surface points (N, 3) [m].
        labels: the dataset's ``segmentation`` label per point (N,).
        rgb: point colours (N, 3) in [0, 1].
        point_part: index into the loaded tool's ``parts`` of the part whose
            surface is nearest to each point (N,).
        label_to_part: for each dataset label, the name of the part most of its
            points lie on.
        distance_to_mesh_m: distance of each point to the converted mesh (N,) [m].
    """

    points_m: Array
    labels: NDArray[np.int64]
    rgb: Array
    point_part: NDArray[np.int64]
    label_to_part: dict[int, str]
    distance_to_mesh_m: Array


def _read_workshop_cloud_raw(path: Path) -> tuple[Array, Array, NDArray[np.int64]]:
    """Points (N, 3) [m], colours (N, 3) and labels (N,) of a ``point-cloud.ply`` (ASCII PLY)."""
    if not path.is_file():
        raise FileNotFoundError(f"point cloud not found: {path}")
    text = path.read_text()
    head, sep, body = text.partition("end_header\n")
    if not sep or "segmentation" not in head:
        raise ValueError(f"point cloud {path}: expected an ASCII PLY with a 'segmentation' property")
    props = [ln.split()[-1] for ln in head.splitlines() if ln.startswith("property")]
    data = np.loadtxt(body.splitlines(), ndmin=2)
    if data.shape[1] != len(props):
        raise ValueError(f"point cloud {path}: {data.shape[1]} columns but {len(props)} properties in the header")
    col = {p: i for i, p in enumerate(props)}
    pts = data[:, [col["x"], col["y"], col["z"]]]
    rgb = data[:, [col["red"], col["green"], col["blue"]]] if "red" in col else np.zeros_like(pts)
    labels = data[:, col["segmentation"]].astype(np.int64)
    if not np.all(np.isfinite(pts)):
        raise ValueError(f"point cloud {path} has NaN or inf coordinates")
    return pts, rgb, labels


def _read_inertia_yaml(path: Path) -> dict[str, Any]:
    """MASS, COM_WRT_MESH, INERTIA_WRT_COM, GRASP_WRT_MESH of an ``Inertia.yaml``, validated."""
    try:
        doc = yaml.safe_load(path.read_text())
        obj = doc["OBJECT"]
        mass = float(obj["MASS"])
        com = np.asarray(obj["COM_WRT_MESH"], dtype=float).reshape(3)
        inertia = np.asarray(obj["INERTIA_WRT_COM"], dtype=float).reshape(3, 3)
        grasp = np.asarray(obj["GRASP_WRT_MESH"], dtype=float).reshape(4, 4)
    except FileNotFoundError:
        raise FileNotFoundError(f"inertia file not found: {path}") from None
    except (KeyError, TypeError, ValueError, yaml.YAMLError) as exc:
        raise ValueError(
            f"inertia file {path}: expected OBJECT with MASS, COM_WRT_MESH (3), INERTIA_WRT_COM (3x3), "
            f"GRASP_WRT_MESH (4x4): {type(exc).__name__}: {exc}"
        ) from exc
    if not mass > 0:
        raise ValueError(f"inertia file {path}: MASS must be positive, got {mass}")
    if np.any(np.linalg.eigvalsh(0.5 * (inertia + inertia.T)) <= 0):
        raise ValueError(f"inertia file {path}: INERTIA_WRT_COM is not positive definite: {inertia.tolist()}")
    check_transform(grasp, name=f"GRASP_WRT_MESH in {path}")
    return {"mass": mass, "com": com, "inertia": 0.5 * (inertia + inertia.T), "grasp": grasp}


def _keep_side(mesh: trimesh.Trimesh, axis: int, origin_m: float, positive: bool) -> trimesh.Trimesh | None:
    """The part of ``mesh`` with coordinate ``axis`` above (``positive``) or below ``origin_m``;
    triangles crossing the plane are cut along it (no cap: parts stay open surfaces)."""
    n = np.zeros(3)
    n[axis] = 1.0 if positive else -1.0
    o = np.zeros(3)
    o[axis] = origin_m
    out = trimesh.intersections.slice_faces_plane(mesh.vertices, mesh.faces, plane_normal=n, plane_origin=o)
    v, f = out[0], out[1]
    if len(f) == 0:
        return None
    return trimesh.Trimesh(v, f, process=False)


def _concat(meshes: list[trimesh.Trimesh | None]) -> trimesh.Trimesh | None:
    meshes = [m for m in meshes if m is not None and len(m.faces)]
    if not meshes:
        return None
    return meshes[0] if len(meshes) == 1 else trimesh.util.concatenate(meshes)


def _split_by_rules(
    mesh: trimesh.Trimesh, rules: tuple[PartRule, ...]
) -> tuple[list[tuple[PartRule, trimesh.Trimesh, tuple[int, int, int]]], trimesh.Trimesh | None]:
    """Split ``mesh`` into the parts of ``rules`` (in order, first match wins).

    Works per face colour: a rule takes the (remaining) surface of each of its
    colours, cut to its interval along ``axis`` where it has one; what is left
    stays for later rules. Returns (rule, part mesh, dominant colour) for each
    rule and the surface no rule claimed (or None).
    """
    rgb = _face_rgb(mesh)
    colours, inverse = np.unique(rgb, axis=0, return_inverse=True)
    inverse = inverse.ravel()
    remaining: dict[tuple[int, int, int], trimesh.Trimesh | None] = {
        tuple(int(x) for x in c): _submesh(mesh, np.flatnonzero(inverse == k)) for k, c in enumerate(colours)
    }
    out = []
    for rule in rules:
        pieces: list[tuple[trimesh.Trimesh, tuple[int, int, int]]] = []
        for col, m in remaining.items():
            if m is None or (rule.colours is not None and col not in rule.colours):
                continue
            if rule.axis is None:
                pieces.append((m, col))
                remaining[col] = None
                continue
            inside = m
            if math.isfinite(rule.lo_m):
                inside = _keep_side(inside, rule.axis, rule.lo_m, positive=True) if inside is not None else None
            if math.isfinite(rule.hi_m) and inside is not None:
                inside = _keep_side(inside, rule.axis, rule.hi_m, positive=False)
            below = _keep_side(m, rule.axis, rule.lo_m, positive=False) if math.isfinite(rule.lo_m) else None
            above = _keep_side(m, rule.axis, rule.hi_m, positive=True) if math.isfinite(rule.hi_m) else None
            remaining[col] = _concat([below, above])
            if inside is not None:
                pieces.append((inside, col))
        part = _concat([p for p, _ in pieces])
        if part is None:
            raise ValueError(f"part rule {rule.name!r} matches no surface (colours {rule.colours})")
        dominant = max(pieces, key=lambda pc: pc[0].area)[1]
        out.append((rule, part, dominant))
    return out, _concat(list(remaining.values()))


def _generic_rules(mesh: trimesh.Trimesh, p_mesh_grasp: Array) -> tuple[PartRule, ...]:
    """One rule per face colour; handle = the colour group containing or nearest the grasp
    origin, functional = the group whose centroid is farthest from it."""
    rgb = _face_rgb(mesh)
    colours, inverse = np.unique(rgb, axis=0, return_inverse=True)
    inverse = inverse.ravel()
    centre = mesh.triangles_center
    d_near, d_centroid = [], []
    for k in range(len(colours)):
        c = centre[inverse == k]
        d_near.append(float(np.min(np.linalg.norm(c - p_mesh_grasp, axis=1))))
        d_centroid.append(float(np.linalg.norm(c.mean(axis=0) - p_mesh_grasp)))
    i_handle = int(np.argmin(d_near))
    order = [k for k in np.argsort(d_centroid)[::-1] if k != i_handle]
    i_func = int(order[0]) if order else None
    rules = []
    for k, c in enumerate(colours):
        col = (tuple(int(v) for v in c),)
        if k == i_handle:
            rules.append(PartRule("handle", HANDLE, colours=col))
        elif k == i_func:
            rules.append(PartRule("functional", FUNCTIONAL, colours=col))
        else:
            rules.append(PartRule(f"part_{k}", "other", colours=col))
    return tuple(rules)


@functools.lru_cache(maxsize=32)
def _load_workshop_cached(folder: str, mtime_ns: int) -> ToolModel:
    path = Path(folder)
    inertia = _read_inertia_yaml(path / "Inertia.yaml")
    mesh = _read_mesh(path / "mesh.ply", units="mm")
    mesh.merge_vertices()
    # The handle-grasp origin in the mesh frame [m].
    p_grasp = inertia["grasp"][:3, 3]
    rules = WORKSHOP_PART_RULES.get(path.name) or _generic_rules(mesh, p_grasp)
    try:
        split, rest = _split_by_rules(mesh, rules)
    except ValueError as exc:
        raise ValueError(f"Workshop tool {path}: {exc}") from None
    parts: list[ToolPart] = []
    rgba: dict[str, tuple[float, float, float, float]] = {}
    for rule, sub, col in split:
        parts.append(ToolPart(name=rule.name, mesh=sub, hazardous=rule.hazardous, role=rule.role))
        rgba[rule.name] = (col[0] / 255.0, col[1] / 255.0, col[2] / 255.0, 1.0)
    if rest is not None:
        parts.append(ToolPart(name="rest", mesh=rest, role="other"))
        rgba["rest"] = (0.5, 0.5, 0.5, 1.0)
    return ToolModel(
        name=path.name,
        parts=tuple(parts),
        mass_kg=inertia["mass"],
        com_tool_m=inertia["com"],
        inertia_com_kgm2=inertia["inertia"],
        T_tool_humangrasp=inertia["grasp"],
        source=str(path),
        rgba=rgba,
    )


def load_workshop_tool(folder: str | Path) -> ToolModel:
    """A Workshop Tools folder as a :class:`ToolModel` in the file's frame, in metres.

    Parts come from :data:`WORKSHOP_PART_RULES` (generic colour parts for other
    folders); mass, COM, inertia and ``T_tool_humangrasp`` from ``Inertia.yaml``.
    Cached per folder and modification time; treat the result as read-only.

    Raises:
        FileNotFoundError: the folder, ``mesh.ply`` or ``Inertia.yaml`` is missing (named).
        ValueError: a file is malformed (named, with the problem).
    """
    path = Path(folder).resolve()
    if not path.is_dir():
        raise FileNotFoundError(f"Workshop Tools folder not found: {folder}")
    for f in ("mesh.ply", "Inertia.yaml"):
        if not (path / f).is_file():
            raise FileNotFoundError(f"Workshop Tools folder {path} lacks {f}")
    mtime = max((path / f).stat().st_mtime_ns for f in ("mesh.ply", "Inertia.yaml"))
    return _load_workshop_cached(str(path), mtime)


def load_workshop_cloud(folder: str | Path, tool: ToolModel | None = None) -> WorkshopCloud:
    """The labelled point cloud of a Workshop tool, related to the loaded tool's parts.

    Each point is assigned the part whose surface is nearest (exact point-to-
    triangle distances with Open3D's raycasting scene), and each dataset label
    the part most of its points lie on.

    Args:
        folder: the tool folder.
        tool: the already loaded tool (default: :func:`load_workshop_tool` of ``folder``).
    """
    import open3d as o3d  # core dependency; imported here to keep `import tools` light

    path = Path(folder)
    tool = load_workshop_tool(path) if tool is None else tool
    pts, rgb, labels = _read_workshop_cloud_raw(path / "point-cloud.ply")
    scene = o3d.t.geometry.RaycastingScene()
    for p in tool.parts:
        scene.add_triangles(
            o3d.core.Tensor(np.asarray(p.mesh.vertices, dtype=np.float32)),
            o3d.core.Tensor(np.asarray(p.mesh.faces, dtype=np.uint32)),
        )
    q = o3d.core.Tensor(pts.astype(np.float32))
    closest = scene.compute_closest_points(q)
    point_part = closest["geometry_ids"].numpy().astype(np.int64)
    dist = np.linalg.norm(closest["points"].numpy().astype(float) - pts, axis=1)
    label_to_part: dict[int, str] = {}
    for lab in np.unique(labels):
        ids, counts = np.unique(point_part[labels == lab], return_counts=True)
        label_to_part[int(lab)] = tool.parts[int(ids[np.argmax(counts)])].name
    return WorkshopCloud(
        points_m=pts, labels=labels, rgb=rgb, point_part=point_part, label_to_part=label_to_part, distance_to_mesh_m=dist
    )


# --------------------------------------------------------------------------- plain mesh files


def _sidecar(path: Path) -> Path | None:
    for suffix in (".parts.json", ".parts.yaml", ".parts.yml"):
        p = path.with_name(path.stem + suffix)
        if p.is_file():
            return p
    return None


def _read_labels(source: Path) -> Mapping[str, Any]:
    try:
        text = source.read_text()
        doc = json.loads(text) if source.suffix == ".json" else yaml.safe_load(text)
    except (OSError, json.JSONDecodeError, yaml.YAMLError) as exc:
        raise ValueError(f"part labels {source} are unreadable: {type(exc).__name__}: {exc}") from exc
    if not isinstance(doc, Mapping):
        raise ValueError(f"part labels {source}: expected a mapping of part name -> spec, got {type(doc).__name__}")
    return doc.get("parts", doc)


def load_mesh_tool(
    path: str | Path,
    units: str | None = "m",
    mass_kg: float | None = None,
    density_kg_m3: float = 1000.0,
    labels: Mapping[str, Any] | str | Path | None = None,
    name: str | None = None,
    max_faces: int = MAX_FACES,
) -> ToolModel:
    """A tool from a plain mesh file (``.stl``, ``.obj``, ``.ply``), in the file's frame.

    Args:
        path: the mesh file.
        units: length unit of the file, "m", "cm" or "mm" (converted to metres), or None:
            not stated, taken as metres and refused unless its longest side is a hand
            tool's (:func:`~robot_handover.tools.mesh_checks.check_units_plausible`).
        mass_kg: the tool's mass; default: enclosed volume x ``density_kg_m3``.
        density_kg_m3: density for the default mass and the inertia (uniform);
            1000 kg/m^3 (a plastic-like solid) when nothing better is known.
        labels: part labelling: a mapping ``{part_name: spec}`` or a JSON/YAML
            file holding one (optionally under a ``parts`` key); default: the
            sidecar ``<stem>.parts.json``/``.parts.yaml`` beside the mesh, else
            one part "body" of role "other". A spec is
            ``{"faces": [indices] | "colour": [r, g, b] (0-255), "role": ..., "hazardous": bool}``;
            faces no spec claims go to a part "rest".
        name: tool name (default: the file stem).
        max_faces: parts with more faces are decimated to this many (after labelling,
            so face indices refer to the file's faces).

    Every mesh is checked to be a hand tool (size and proportions,
    :func:`~robot_handover.tools.mesh_checks.check_hand_tool_shape`) and repaired
    before its mass properties are computed (merge vertices, drop degenerate faces, fix
    normals, fill small holes); they come from the repaired mesh when it is closed, else
    from its convex hull (said in ``info["mass_note"]`` and in ``source``). ``info``
    records the repair, the mass's source and any decimation.

    Raises:
        FileNotFoundError: the mesh or label file does not exist (named).
        ValueError: the mesh is unreadable, empty, non-finite, encloses zero volume, is
            no hand tool (too large, too small in unstated units, ball-like), or the
            labels are malformed (file and problem named).
    """
    path = Path(path)
    mesh = _read_mesh(path, units=units or "m")
    as_read = {"watertight_before": is_closed_surface(mesh), "vertices_before": len(mesh.vertices)}
    mesh.merge_vertices()  # keeps the faces' order: labels by face index stay valid
    if units is None:
        check_units_plausible(mesh.extents, f"mesh file {path}")
    check_hand_tool_shape(_obb_extents(mesh), f"mesh file {path}")
    if labels is None:
        side = _sidecar(path)
        spec = _read_labels(side) if side else None
    elif isinstance(labels, (str, Path)):
        lp = Path(labels)
        if not lp.is_file():
            raise FileNotFoundError(f"part label file not found: {lp}")
        spec = _read_labels(lp)
    else:
        spec = labels
    parts = _parts_from_spec(mesh, spec, path)
    info: dict = {"units": units or "m (not stated; size checked)", "labels": "given" if spec else "none"}
    parts, dec = _decimate_parts(parts, max_faces, len(mesh.faces))
    info.update(dec)
    solid, rep = repair_mesh(decimate(mesh, max_faces)[0] if dec else mesh, merged=True)
    info["repair"] = {**rep.as_dict(), **as_read}  # "before": the file as read, not yet merged
    mass, com, inertia, minfo = mass_properties(solid, density_kg_m3, mass_kg, f"mesh file {path}",
                                                closed=rep.watertight_after)
    info.update(minfo)
    src = str(path) if minfo["volume_source"] == "mesh" else f"{path} (mass properties of its convex hull: not closed after repair)"
    return ToolModel(
        name=name or path.stem,
        parts=tuple(parts),
        mass_kg=mass,
        com_tool_m=com,
        inertia_com_kgm2=inertia,
        source=src,
        info=info,
    )


def _obb_extents(mesh: trimesh.Trimesh) -> Array:
    """Edge lengths (3,) [m] of the minimum-volume box of ``mesh``'s hull, descending."""
    try:
        V = np.asarray(mesh.convex_hull.vertices, float)
    except Exception:  # qhull on a degenerate set: the axis-aligned box will do
        return np.sort(mesh.extents)[::-1]
    return np.asarray(min_volume_obb(V).extents_m, float)


def _decimate_parts(parts: list[ToolPart], max_faces: int, n_faces: int) -> tuple[list[ToolPart], dict]:
    """Each part decimated to its share of ``max_faces`` when the mesh has more faces."""
    if n_faces <= max_faces:
        return parts, {}
    out = []
    for p in parts:
        share = max(200, int(max_faces * len(p.mesh.faces) / n_faces))
        m, _ = decimate(p.mesh, share)
        out.append(ToolPart(name=p.name, mesh=m, hazardous=p.hazardous, role=p.role))
    total = sum(len(p.mesh.faces) for p in out)
    return out, {"decimated_from_faces": int(n_faces), "decimated_to_faces": int(total)}


def _parts_from_spec(mesh: trimesh.Trimesh, spec: Mapping[str, Any] | None, path: Path) -> list[ToolPart]:
    if not spec:
        return [ToolPart(name="body", mesh=mesh, role="other")]
    owner = np.full(len(mesh.faces), -1, dtype=np.int64)
    names, roles, hazards = [], [], []
    rgb = None
    for i, (pname, ps) in enumerate(spec.items()):
        if not isinstance(ps, Mapping):
            raise ValueError(f"part labels for {path}: part {pname!r} must map to a spec dict, got {ps!r}")
        role = ps.get("role", HANDLE if pname == HANDLE else FUNCTIONAL if pname == FUNCTIONAL else "other")
        if role not in ROLES:
            raise ValueError(f"part labels for {path}: part {pname!r} has role {role!r}; expected one of {ROLES}")
        if "faces" in ps:
            idx = np.asarray(ps["faces"], dtype=np.int64).ravel()
            bad = idx[(idx < 0) | (idx >= len(mesh.faces))]
            if len(bad):
                raise ValueError(
                    f"part labels for {path}: part {pname!r} face indices {bad[:5].tolist()} out of range [0, {len(mesh.faces)})"
                )
            sel = np.zeros(len(mesh.faces), dtype=bool)
            sel[idx] = True
        elif "colour" in ps or "color" in ps:
            rgb = _face_rgb(mesh) if rgb is None else rgb
            c = np.asarray(ps.get("colour", ps.get("color")), dtype=int).ravel()[:3]
            sel = np.all(rgb == c, axis=1)
        else:
            raise ValueError(f"part labels for {path}: part {pname!r} needs 'faces' or 'colour'")
        sel &= owner < 0
        if not sel.any():
            raise ValueError(f"part labels for {path}: part {pname!r} matches no face")
        owner[sel] = i
        names.append(str(pname))
        roles.append(role)
        hazards.append(bool(ps.get("hazardous", False)))
    parts = [
        ToolPart(name=n, mesh=_submesh(mesh, np.flatnonzero(owner == i)), hazardous=h, role=r)
        for i, (n, r, h) in enumerate(zip(names, roles, hazards))
    ]
    rest = np.flatnonzero(owner < 0)
    if len(rest):
        parts.append(ToolPart(name="rest", mesh=_submesh(mesh, rest), role="other"))
    return parts

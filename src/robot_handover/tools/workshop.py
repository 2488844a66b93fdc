"""Load tools of the Workshop Tools format (layer 2).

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
"""

from __future__ import annotations

import functools
import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import trimesh
import yaml
from numpy.typing import NDArray

from robot_handover.geometry.transforms import check_transform
from robot_handover.tools.mesh_files import _face_rgb, _read_mesh, _submesh
from robot_handover.tools.designated import designated_tasks_from_name
from robot_handover.tools.model import FUNCTIONAL, HANDLE, ToolModel, ToolPart

Array = NDArray[np.float64]

#: Scale of the Workshop Tools meshes: millimetres to metres.
WORKSHOP_MESH_SCALE = 1e-3

#: Environment variable that overrides the Workshop Tools folder.
WORKSHOP_ENV = "HANDOVER_WORKSHOP_TOOLS"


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

#: The designated tasks of each Workshop tool by its kind (its folder name): the hammer
#: knocks, the screwdriver drives screws; the others serve none of the tasks (a folder not
#: listed gets the name rule of :func:`~robot_handover.tools.designated.designated_tasks_from_name`).
WORKSHOP_DESIGNATED_TASKS: dict[str, tuple[str, ...]] = {
    "adjustable-wrench": (), "allen-key": (), "c-clamp": (), "hacksaw": (), "hammer": ("knock",),
    "measuring-tape": (), "pliers": (), "ruler": (), "screwdriver": ("screw",), "vise-grip": (),
}


def workshop_designated_tasks(kind: str) -> tuple[str, ...]:
    """The designated tasks of the Workshop tool of folder name ``kind``: its entry in
    :data:`WORKSHOP_DESIGNATED_TASKS`, else by the name rule."""
    if kind in WORKSHOP_DESIGNATED_TASKS:
        return WORKSHOP_DESIGNATED_TASKS[kind]
    return designated_tasks_from_name(kind)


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
        designated_tasks=workshop_designated_tasks(path.name),
    )


def load_workshop_tool(folder: str | Path) -> ToolModel:
    """A Workshop Tools folder as a :class:`ToolModel` in the file's frame, in metres.

    Parts come from :data:`WORKSHOP_PART_RULES` (generic colour parts for other
    folders), the designated tasks from :func:`workshop_designated_tasks`; mass, COM, inertia and ``T_tool_humangrasp`` from ``Inertia.yaml``.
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

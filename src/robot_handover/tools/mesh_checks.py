"""Make a bare mesh file usable as a tool: units, size and shape rules, repair, decimation,
mass properties (layer 2).

A scan or a CAD export arrives without units, with duplicated vertices (every STL
stores each triangle's corners separately), with flipped or inconsistent normals and
small holes, and sometimes with millions of faces. The rules here, in the order
:func:`robot_handover.tools.loaders.load_mesh_tool` applies them:

1. **Units.** Stated (``"m"``, ``"cm"``, ``"mm"``) and converted, or, when not stated,
   the file is taken to be in metres and its longest side must lie within
   [:data:`MIN_TOOL_SIDE_M`, :data:`MAX_TOOL_SIDE_M`] (2 cm .. 1.5 m: a hand tool);
   otherwise it is refused naming the units that would make it a hand tool.
2. **A hand tool.** Whatever the units, a mesh whose longest side exceeds
   :data:`MAX_TOOL_SIDE_M` (a plate larger than the table) or whose shape has no
   elongated axis (shortest side over :data:`MAX_COMPACTNESS` of the longest: a ball,
   a cube) is refused: nothing tells a handle from a working end.
3. **Decimation.** Over :data:`MAX_FACES` faces, a mesh is decimated (Open3D quadric
   decimation) before any dense step (sampling, hulls, bounding boxes).
4. **Repair** (:func:`repair_mesh`): merge coincident vertices, drop degenerate and
   duplicated faces, make the winding consistent and outward (trimesh's
   ``fix_normals``), fill holes of three or four edges (trimesh's ``fill_holes``).
5. **Mass properties** (:func:`mass_properties`): from the repaired mesh when it is
   closed, else from its convex hull (an upper bound on the volume, stated); a mass the
   user gives scales them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import trimesh
from numpy.typing import NDArray

Array = NDArray[np.float64]

#: Longest side [m] a hand tool may have (a long crowbar or saw; the cell's table is
#: 1.1 x 1.5 m).
MAX_TOOL_SIDE_M = 1.5
#: Shortest longest side [m] of a hand tool (a small key is ~4 cm).
MIN_TOOL_SIDE_M = 0.02
#: A shape whose shortest side exceeds this share of its longest has no primary axis.
MAX_COMPACTNESS = 0.6
#: Faces above which a mesh is decimated to this many before any dense step (200k
#: triangles keep sampling, hulls and boxes well under a second).
MAX_FACES = 200_000

UNIT_SCALES = {"m": 1.0, "cm": 1e-2, "mm": 1e-3}


def unit_scale(units: str) -> float:
    """Metres per file unit for ``units`` ("m", "cm", "mm")."""
    if units not in UNIT_SCALES:
        raise ValueError(f"units must be one of {sorted(UNIT_SCALES)}, got {units!r}")
    return UNIT_SCALES[units]


def check_units_plausible(extents_m: Array, where: str) -> None:
    """Refuse a mesh read as metres (units not stated) whose longest side is no hand tool's.

    Raises:
        ValueError: the longest side [m] outside [MIN_TOOL_SIDE_M, MAX_TOOL_SIDE_M], naming
            the units under which it would be a hand tool.
    """
    longest = float(np.max(extents_m))
    if MIN_TOOL_SIDE_M <= longest <= MAX_TOOL_SIDE_M:
        return
    fits = [u for u, s in (("mm", 1e-3), ("cm", 1e-2)) if MIN_TOOL_SIDE_M <= longest * s <= MAX_TOOL_SIDE_M]
    if longest > MAX_TOOL_SIDE_M:
        hint = f"in {fits[0]} it would be {longest * UNIT_SCALES[fits[0]] * 1000:.0f} mm long; " if fits else ""
    else:
        hint = ""
    raise ValueError(
        f"{where}: read in metres its longest side is {longest:.4g} m, which is no hand tool "
        f"({MIN_TOOL_SIDE_M * 100:.0f} cm to {MAX_TOOL_SIDE_M:.1f} m); {hint}state the file's units with "
        f"--units mm|cm|m (units='mm' in load_mesh_tool)")


def check_hand_tool_shape(extents_m: Array, where: str) -> None:
    """Refuse a mesh that cannot be a hand tool whatever its units: too large, or no
    elongated axis (a ball, a cube). ``extents_m``: box edge lengths (3,) [m].

    Raises:
        ValueError: naming the size or the proportions and the limit.
    """
    e = np.sort(np.asarray(extents_m, float))[::-1]
    if e[0] > MAX_TOOL_SIDE_M:
        raise ValueError(f"{where}: {e[0]:.3g} m x {e[1]:.3g} m x {e[2]:.3g} m is larger than a hand tool "
                         f"(longest side at most {MAX_TOOL_SIDE_M:.1f} m; the cell's table is 1.1 m x 1.5 m)")
    if e[0] < MIN_TOOL_SIDE_M:
        raise ValueError(f"{where}: its longest side is {e[0] * 1000:.1f} mm, smaller than a hand tool "
                         f"(at least {MIN_TOOL_SIDE_M * 1000:.0f} mm)")
    if e[2] > MAX_COMPACTNESS * e[0]:
        raise ValueError(f"{where}: {e[0] * 1000:.0f} x {e[1] * 1000:.0f} x {e[2] * 1000:.0f} mm has no elongated axis "
                         f"(shortest side {e[2] / e[0]:.2f} of the longest, at most {MAX_COMPACTNESS}): a ball- or "
                         f"block-like shape offers no handle to tell from a working end; not a hand tool")


def decimate(mesh: trimesh.Trimesh, max_faces: int = MAX_FACES) -> tuple[trimesh.Trimesh, dict]:
    """``mesh`` with at most ``max_faces`` faces (Open3D quadric decimation), and a note."""
    if len(mesh.faces) <= max_faces:
        return mesh, {}
    import open3d as o3d

    m = o3d.geometry.TriangleMesh(o3d.utility.Vector3dVector(np.asarray(mesh.vertices, float)),
                                  o3d.utility.Vector3iVector(np.asarray(mesh.faces, np.int32)))
    m = m.simplify_quadric_decimation(target_number_of_triangles=int(max_faces))
    out = trimesh.Trimesh(np.asarray(m.vertices), np.asarray(m.triangles), process=False)
    out.merge_vertices()
    return out, {"decimated_from_faces": int(len(mesh.faces)), "decimated_to_faces": int(len(out.faces))}


@dataclass(frozen=True)
class RepairReport:
    """What :func:`repair_mesh` changed.

    Attributes:
        watertight_before / watertight_after: a closed, consistently wound surface
            (:func:`is_closed_surface`), before and after.
        vertices_before / vertices_after, faces_before / faces_after: counts.
        holes_filled: whether ``fill_holes`` changed the mesh.
    """

    watertight_before: bool
    watertight_after: bool
    vertices_before: int
    vertices_after: int
    faces_before: int
    faces_after: int
    holes_filled: bool

    def as_dict(self) -> dict:
        return dict(self.__dict__)


def is_closed_surface(mesh: trimesh.Trimesh) -> bool:
    """True when every directed edge of ``mesh`` is matched by as many opposite ones: the
    surface bounds a solid even where closed shells touch along an edge or a vertex (a
    CAD assembly exported as one STL: trimesh's ``is_watertight`` says False there, yet the
    divergence-theorem volume is exact)."""
    e = np.asarray(mesh.edges, np.int64)
    n = max(1, len(mesh.vertices))
    fwd = np.unique(e[:, 0] * n + e[:, 1], return_counts=True)
    rev = np.unique(e[:, 1] * n + e[:, 0], return_counts=True)
    return bool(np.array_equal(fwd[0], rev[0]) and np.array_equal(fwd[1], rev[1]))


def repair_mesh(mesh: trimesh.Trimesh, merged: bool = False) -> tuple[trimesh.Trimesh, RepairReport]:
    """A repaired copy of ``mesh`` (see the module docstring, step 4).

    Normals are re-oriented (trimesh's ``fix_normals``, per connected shell) only where
    needed: a closed surface with a positive volume is already consistent and outward,
    and re-orienting an assembly whose shells touch could flip a shell.
    """
    m = mesh.copy()
    wt0, nv0, nf0 = bool(is_closed_surface(m)), len(m.vertices), len(m.faces)
    if not merged:  # ``merged``: the caller already merged coincident vertices
        m.merge_vertices()
    closed = wt0 if merged else is_closed_surface(m)
    filled = False
    if not closed:
        # Only an open surface loses its degenerate and duplicated faces: in a closed one
        # they pair with others (two shells face to face), and dropping one would open it.
        m.update_faces(m.nondegenerate_faces())
        m.update_faces(m.unique_faces())
        m.remove_unreferenced_vertices()
        n = len(m.faces)
        trimesh.repair.fill_holes(m)
        filled = len(m.faces) != n
        closed = is_closed_surface(m)
    if not closed or m.volume <= 0:
        trimesh.repair.fix_normals(m)
        closed = is_closed_surface(m)
    return m, RepairReport(wt0, bool(closed), nv0, len(m.vertices), nf0, len(m.faces), filled)


def mass_properties(solid_source: trimesh.Trimesh, density_kg_m3: float, mass_kg: float | None,
                    where: str, closed: bool | None = None) -> tuple[float, Array, Array, dict]:
    """Mass [kg], COM (3,) [m] and inertia about the COM (3, 3) [kg m^2] of a uniform solid.

    The solid is ``solid_source`` when it is closed with a positive volume, else its
    convex hull (``closed``: known already, else tested). ``mass_kg`` (given) scales the
    inertia; else mass = volume x density.

    Returns:
        (mass, com, inertia, info) with ``info`` naming ``mass_source`` ("given" or
        "mesh volume x density" or "convex hull volume x density"), ``volume_source``
        ("mesh" or "convex hull") and ``volume_m3``.
    """
    if not (density_kg_m3 > 0 and math.isfinite(density_kg_m3)):
        raise ValueError(f"density_kg_m3 must be positive and finite, got {density_kg_m3!r}")
    closed = (is_closed_surface(solid_source) if closed is None else closed) and solid_source.volume > 0
    solid = solid_source if closed else solid_source.convex_hull
    vol = float(solid.volume)
    if not vol > 0:
        raise ValueError(f"{where}: encloses no volume (flat or degenerate), so it has no mass properties")
    com = np.asarray(solid.center_mass, float)
    inertia = np.asarray(solid.moment_inertia, float) * density_kg_m3  # trimesh: unit density, about the COM
    m_vol = vol * density_kg_m3
    info = {"volume_source": "mesh" if closed else "convex hull", "volume_m3": vol}
    if mass_kg is None:
        mass = m_vol
        info["mass_source"] = f"{info['volume_source']} volume x density {density_kg_m3:g} kg/m^3"
    else:
        if not (isinstance(mass_kg, (int, float)) and math.isfinite(mass_kg) and mass_kg > 0):
            raise ValueError(f"mass must be a positive number of kg, got {mass_kg!r}")
        mass = float(mass_kg)
        inertia = inertia * (mass / m_vol)
        info["mass_source"] = "given"
    if not closed:
        info["mass_note"] = (f"the mesh is not closed after repair: the {'inertia' if mass_kg else 'mass and inertia'} "
                             f"come from its convex hull ({vol * 1e6:.1f} cm^3, an upper bound on the volume)")
    return mass, com, 0.5 * (inertia + inertia.T), info

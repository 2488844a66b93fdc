"""Reading plain triangle-mesh files for the tool loaders (layer 2): one mesh in metres with
errors that name the file, its face colours, and sub-meshes by face."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import trimesh
from numpy.typing import NDArray

from robot_handover.tools.mesh_checks import unit_scale

Array = NDArray[np.float64]

MESH_SUFFIXES = (".stl", ".obj", ".ply")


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

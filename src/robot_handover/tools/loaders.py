"""Load tools from files: the Workshop Tools format and plain mesh files (layer 2).

Workshop Tools folders (``mesh.ply`` in millimetres with faces coloured by CAD part,
``point-cloud.ply``, ``Inertia.yaml``) are read by :mod:`robot_handover.tools.workshop`,
which names the parts by a documented rule table (:data:`WORKSHOP_PART_RULES`); its
names are importable from here as well.

Plain meshes (``.stl``, ``.obj``, ``.ply``, read by :mod:`robot_handover.tools.mesh_files`):
:func:`load_mesh_tool` with an optional part labelling (argument or sidecar
``<mesh>.parts.json`` / ``<mesh>.parts.yaml``) mapping face indices or face colours to
part names.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any, Mapping

import numpy as np
import trimesh
import yaml
from numpy.typing import NDArray

from robot_handover.geometry.bbox import min_volume_obb
from robot_handover.tools.designated import designated_tasks_from_name
from robot_handover.tools.mesh_checks import (
    MAX_FACES,
    check_hand_tool_shape,
    check_units_plausible,
    decimate,
    is_closed_surface,
    mass_properties,
    repair_mesh,
)
# Importable from here as before the Workshop Tools loader and the mesh reading got their modules.
from robot_handover.tools.mesh_files import (  # noqa: F401
    MESH_SUFFIXES, _face_rgb, _hull_volume, _read_mesh, _submesh,
)
from robot_handover.tools.model import FUNCTIONAL, HANDLE, ROLES, ToolModel, ToolPart
from robot_handover.tools.workshop import (  # noqa: F401
    _STEEL_WRENCH, WORKSHOP_DESIGNATED_TASKS, WORKSHOP_ENV, WORKSHOP_MESH_SCALE, WORKSHOP_PART_RULES, PartRule,
    WorkshopCloud, _concat, workshop_designated_tasks,
    _generic_rules, _keep_side, _load_workshop_cached, _read_inertia_yaml, _read_workshop_cloud_raw, _split_by_rules,
    default_workshop_root, is_workshop_folder, load_workshop_cloud, load_workshop_tool, workshop_tool_names,
)

Array = NDArray[np.float64]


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
    records the repair, the mass's source and any decimation. The designated tasks come
    from the tool's name by the name rule
    (:func:`~robot_handover.tools.designated.designated_tasks_from_name`).

    Raises:
        FileNotFoundError: the mesh or label file does not exist (named).
        ValueError: the mesh is unreadable, empty, non-finite, encloses zero volume, is
            no hand tool (too large, too small in unstated units, ball-like), or the
            labels are malformed (file and problem named).
    """
    path = Path(path)
    mesh, as_read = _read_hand_tool_mesh(path, units)
    spec = _label_spec(labels, path)
    parts = _parts_from_spec(mesh, spec, path)
    info: dict = {"units": units or "m (not stated; size checked)", "labels": "given" if spec else "none"}
    parts, dec = _decimate_parts(parts, max_faces, len(mesh.faces))
    info.update(dec)
    mass, com, inertia, src = _repaired_mass_properties(mesh, as_read, bool(dec), max_faces, density_kg_m3, mass_kg,
                                                        path, info)
    tool_name = name or path.stem
    return ToolModel(name=tool_name, parts=tuple(parts), mass_kg=mass, com_tool_m=com,
                     inertia_com_kgm2=inertia, source=src, info=info,
                     designated_tasks=designated_tasks_from_name(tool_name))


def _read_hand_tool_mesh(path: Path, units: str | None) -> tuple[trimesh.Trimesh, dict]:
    """The mesh of ``path`` in metres with its vertices merged (the faces keep their order:
    labels by face index stay valid), checked to be a hand tool; and what it was as read
    (closed or not, vertex count)."""
    mesh = _read_mesh(path, units=units or "m")
    as_read = {"watertight_before": is_closed_surface(mesh), "vertices_before": len(mesh.vertices)}
    mesh.merge_vertices()
    if units is None:
        check_units_plausible(mesh.extents, f"mesh file {path}")
    check_hand_tool_shape(_obb_extents(mesh), f"mesh file {path}")
    return mesh, as_read


def _label_spec(labels: Mapping[str, Any] | str | Path | None, path: Path) -> Mapping[str, Any] | None:
    """The part labelling of :func:`load_mesh_tool`'s ``labels``: the mapping itself, the one
    in the named file, or the sidecar's beside ``path`` (None without one)."""
    if labels is None:
        side = _sidecar(path)
        return _read_labels(side) if side else None
    if isinstance(labels, (str, Path)):
        lp = Path(labels)
        if not lp.is_file():
            raise FileNotFoundError(f"part label file not found: {lp}")
        return _read_labels(lp)
    return labels


def _repaired_mass_properties(
    mesh: trimesh.Trimesh, as_read: dict, decimated: bool, max_faces: int, density_kg_m3: float,
    mass_kg: float | None, path: Path, info: dict,
) -> tuple[float, Array, Array, str]:
    """Mass [kg], COM (3,) [m] and inertia about it (3, 3) [kg m^2] of the repaired mesh
    (decimated to ``max_faces`` first when its parts were), and the tool's ``source``;
    the repair and the mass's source are recorded in ``info``."""
    solid, rep = repair_mesh(decimate(mesh, max_faces)[0] if decimated else mesh, merged=True)
    info["repair"] = {**rep.as_dict(), **as_read}  # "before": the file as read, not yet merged
    mass, com, inertia, minfo = mass_properties(solid, density_kg_m3, mass_kg, f"mesh file {path}",
                                                closed=rep.watertight_after)
    info.update(minfo)
    src = str(path) if minfo["volume_source"] == "mesh" else f"{path} (mass properties of its convex hull: not closed after repair)"
    return mass, com, inertia, src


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

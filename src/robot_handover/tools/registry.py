"""One entry point to every tool: library names, Workshop Tools folders, mesh files (layer 2).

``get_tool`` resolves, in order:

1. a procedural library name (``"screwdriver"``, see :func:`list_tools`);
2. ``"workshop:<tool>"``: a folder of the Workshop Tools data set under
   :func:`~robot_handover.tools.loaders.default_workshop_root`;
3. an existing path: a Workshop Tools folder, or a mesh file (``.stl``, ``.obj``,
   ``.ply``; ``units`` stated, or metres checked for a hand tool's size; see
   :func:`~robot_handover.tools.loaders.load_mesh_tool` for part labels).

``mass_kg`` replaces any tool's mass (its inertia scaled with it).
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np

from robot_handover.errors import MeshError, ToolNotFoundError
from robot_handover.tools.library import build, library_names
from robot_handover.tools.loaders import (
    MESH_SUFFIXES,
    default_workshop_root,
    is_workshop_folder,
    load_mesh_tool,
    load_workshop_tool,
    workshop_tool_names,
)
from robot_handover.tools.model import ToolModel

WORKSHOP_PREFIX = "workshop:"


def list_tools(include_workshop: bool = False) -> list[str]:
    """Names ``get_tool`` accepts: the procedural tools (sorted), and with
    ``include_workshop`` also ``"workshop:<tool>"`` for each folder of the data set
    when it is present."""
    names = library_names()
    if include_workshop:
        names += [WORKSHOP_PREFIX + n for n in workshop_tool_names()]
    return names


def _looks_like_path(s: str) -> bool:
    return "/" in s or "\\" in s or Path(s).suffix.lower() in MESH_SUFFIXES or s.startswith(".")


def _loaded(load, path: Path) -> ToolModel:
    """``load(path)`` for a path the user gave: a file it cannot make a tool of is bad
    input (MeshError, a ValueError), not a bug."""
    try:
        return load(path)
    except MeshError:
        raise
    except ValueError as exc:
        raise MeshError(str(exc) if str(path) in str(exc) else f"{path}: {exc}") from exc


def with_mass(tool: ToolModel, mass_kg: float) -> ToolModel:
    """``tool`` with the mass ``mass_kg`` [kg] (a known weight), its inertia scaled with it."""
    if not (isinstance(mass_kg, (int, float)) and np.isfinite(mass_kg) and mass_kg > 0):
        raise MeshError(f"mass must be a positive number of kg, got {mass_kg!r}")
    k = float(mass_kg) / tool.mass_kg
    return replace(tool, mass_kg=float(mass_kg), inertia_com_kgm2=np.asarray(tool.inertia_com_kgm2) * k,
                   info={**tool.info, "mass_source": "given", "mass_before_kg": tool.mass_kg})


def get_tool(name_or_path: str | Path, units: str | None = None, mass_kg: float | None = None) -> ToolModel:
    """The tool called ``name_or_path`` (library name, ``workshop:<tool>``, folder or mesh path).

    Args:
        units: a mesh file's length unit ("m", "cm", "mm"); None: metres, refused when
            the size is no hand tool's. Ignored for library tools and Workshop folders.
        mass_kg: the tool's known mass [kg], replacing the model's (None: keep it).

    Raises:
        ToolNotFoundError (a KeyError): an unknown name; the message lists the known names.
        FileNotFoundError: a path (or Workshop tool) that does not exist, named.
        MeshError (a ValueError): a malformed file, or a mesh that is no hand tool, named with the problem.
    """
    tool = _resolve(name_or_path, units)
    return tool if mass_kg is None else with_mass(tool, mass_kg)


def _resolve(name_or_path: str | Path, units: str | None) -> ToolModel:
    s = str(name_or_path)
    if s in library_names():
        return build(s)
    if s.startswith(WORKSHOP_PREFIX):
        tool = s[len(WORKSHOP_PREFIX):]
        root = default_workshop_root()
        folder = root / tool
        if not is_workshop_folder(folder):
            known = workshop_tool_names(root)
            where = f"known: {', '.join(known)}" if known else f"the data set folder {root} is absent (set $HANDOVER_WORKSHOP_TOOLS)"
            raise FileNotFoundError(f"no Workshop tool {tool!r} under {root}; {where}")
        return _loaded(load_workshop_tool, folder)
    path = Path(s).expanduser()
    if path.exists():
        if path.is_dir():
            if is_workshop_folder(path):
                return _loaded(load_workshop_tool, path)
            raise MeshError(f"folder {path} is not a Workshop Tools folder (needs mesh.ply and Inertia.yaml)")
        return _loaded(lambda q: load_mesh_tool(q, units=units), path)
    if _looks_like_path(s):
        raise FileNotFoundError(f"tool file not found: {path}")
    raise ToolNotFoundError(
        f"unknown tool {s!r}; known: {', '.join(list_tools(include_workshop=True))} "
        "(or a Workshop Tools folder or a .stl/.obj/.ply path)"
    )

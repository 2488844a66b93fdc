"""Per-tool preparation cached on disk by the content of the tool's files (layer 5).

Loading a new mesh costs its repair, its size checks and its part inference (seconds
for a 100k-face scan); the result depends only on the file's bytes, the options and this
code. It is kept in the user's cache folder (``$HANDOVER_CACHE_DIR``, else
``$XDG_CACHE_HOME/robot-handover``, else ``~/.cache/robot-handover``; never inside the
package) as a pickle named by the SHA-256 of those, written atomically, and in memory
for the process (one object per tool, so the planners' per-object caches hit across
the episodes of a batch). ``HANDOVER_NO_CACHE=1`` turns the disk cache off. Library
tools (procedural, built in milliseconds) are cached in memory only.
"""

from __future__ import annotations

import hashlib
import os
import pickle
import tempfile
from pathlib import Path
from typing import Callable

from robot_handover.tools.model import ToolModel

#: Bump when the preparation's result changes for the same input (the sources below are
#: hashed into the key as well, so an edit of the loaders or the inference is seen).
CACHE_VERSION = "tool-prep-1"

_PKG = Path(__file__).resolve().parents[1]
#: The code the preparation runs; its text is part of the key.
_SOURCES = ("tools", "planning/handle_inference.py", "planning/tool_prep.py", "geometry/bbox.py")


def _code_digest() -> bytes:
    h = hashlib.sha256()
    for rel in _SOURCES:
        p = _PKG / rel
        for f in sorted(p.glob("*.py")) if p.is_dir() else [p]:
            h.update(f.read_bytes())
    return h.digest()

_MEMORY: dict[str, ToolModel] = {}


def cache_dir() -> Path:
    """The folder of the disk cache (see the module docstring)."""
    env = os.environ.get("HANDOVER_CACHE_DIR")
    if env:
        return Path(env)
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "robot-handover"


def _files_of(spec: str) -> list[Path]:
    """The files whose bytes define the tool ``spec`` ([] for a library name)."""
    from robot_handover.tools.loaders import default_workshop_root
    from robot_handover.tools.registry import WORKSHOP_PREFIX

    if spec.startswith(WORKSHOP_PREFIX):
        p = default_workshop_root() / spec[len(WORKSHOP_PREFIX):]
    else:
        p = Path(spec).expanduser()
    if p.is_dir():
        return sorted(f for f in p.iterdir() if f.name in ("mesh.ply", "Inertia.yaml"))
    if p.is_file():
        side = [p.with_name(p.stem + s) for s in (".parts.json", ".parts.yaml", ".parts.yml")]
        return [p] + [s for s in side if s.is_file()]
    return []


def content_key(spec: str, *options) -> str | None:
    """SHA-256 over the tool's files and ``options``; None for a tool without files."""
    files = _files_of(spec)
    if not files:
        return None
    h = hashlib.sha256(CACHE_VERSION.encode())
    h.update(_code_digest())
    for f in files:
        h.update(f.name.encode())
        with open(f, "rb") as fh:
            for block in iter(lambda: fh.read(1 << 20), b""):
                h.update(block)
    h.update(repr(options).encode())
    return h.hexdigest()


def cached_prepare(spec: str, units, mass_kg, infer_parts: bool, min_confidence: float,
                   prepare: Callable[..., ToolModel]) -> ToolModel:
    """``prepare(spec, units, mass_kg, infer_parts, min_confidence)``, cached (see above).
    A refusal (an exception) is not cached."""
    args = (units, mass_kg, infer_parts, min_confidence)
    key = content_key(spec, *args)
    mem_key = key or f"{spec}|{args!r}"
    if mem_key in _MEMORY:
        return _MEMORY[mem_key]
    path = None if key is None or os.environ.get("HANDOVER_NO_CACHE") == "1" else cache_dir() / f"{key}.pkl"
    tool = _read(path)
    if tool is None:
        tool = prepare(spec, units, mass_kg, infer_parts, min_confidence)
        if path is not None:
            _write(path, tool)
    _MEMORY[mem_key] = tool
    return tool


def _read(path: Path | None) -> ToolModel | None:
    if path is None or not path.is_file():
        return None
    try:
        with open(path, "rb") as fh:
            obj = pickle.load(fh)
    except Exception:  # a truncated or stale entry is rebuilt, never trusted
        return None
    return obj if isinstance(obj, ToolModel) else None


def _write(path: Path, tool: ToolModel) -> None:
    """Atomic write (temporary file, then rename); a cache that cannot be written is skipped."""
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".tmp")
        with os.fdopen(fd, "wb") as fh:
            pickle.dump(tool, fh, protocol=pickle.HIGHEST_PROTOCOL)
        os.replace(tmp, path)
    except OSError:
        return

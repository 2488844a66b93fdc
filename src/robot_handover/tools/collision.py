"""Convex pieces for collision: one hull per part, or an approximate convex decomposition (layer 2).

A physics engine collides convex shapes; a part that is far from convex (the
hacksaw's frame, the C-clamp's C) filled by its hull would be a solid block.
How far a part is from convex is measured on its surface, as CoACD does: the
largest distance from its hull's surface to its own surface
(:func:`concavity_m`). That works for open meshes too (a part cut from a CAD
body by colour), and it keeps a sleeve (a rubber grip around a shaft: low
volume ratio, but its hull's surface is its outer surface) as one hull.
:func:`convex_pieces` returns the part itself when it is convex, its hull when
its concavity is below ``max_concavity_ratio`` of its size, and otherwise an
approximate convex decomposition by CoACD (Wei et al.,
"Approximate Convex Decomposition for 3D Meshes with Collision-Aware Concavity
and Tree Search", SIGGRAPH 2022; PyPI ``coacd``). Without ``coacd`` installed it
falls back to one hull per part. Decompositions take seconds, so they are
cached in memory and on disk (``$XDG_CACHE_HOME/robot-handover/convex/``, else
``~/.cache/...``), keyed by the mesh bytes and the parameters.
"""

from __future__ import annotations

import functools
import hashlib
import os
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import trimesh

from robot_handover.tools.model import ToolModel, ToolPart


@dataclass(frozen=True)
class DecompositionConfig:
    """Parameters of the convex decomposition.

    Attributes:
        max_concavity_ratio: a part whose concavity (:func:`concavity_m`) is at
            most this fraction of its hull's bounding-box diagonal is kept as one
            hull (0.05: e.g. 10 mm on a 200 mm part).
        min_concavity_m: and a concavity below this [m] always keeps one hull
            (5 mm: the size of a fingertip pad's rubber, below which a
            filled recess does not change a grasp).
        threshold: CoACD concavity threshold (its default 0.05; 0.1 gives about
            half the pieces, enough for grasp and table contact).
        max_pieces: cap on pieces per connected piece of a part (CoACD ``max_convex_hull``).
        resolution: CoACD sampling resolution (its default 2000; 500 is about
            4x faster, measured 14-30 s instead of 30-90 s for a hacksaw, C-clamp
            or pliers on this machine).
        mcts_iterations: CoACD tree-search iterations (its default 150).
        seed: CoACD random seed (results are reproducible for a given seed).
    """

    max_concavity_ratio: float = 0.05
    min_concavity_m: float = 0.005
    threshold: float = 0.1
    max_pieces: int = 6
    resolution: int = 500
    mcts_iterations: int = 30
    seed: int = 0


def coacd_available() -> bool:
    """True when the ``coacd`` package imports."""
    try:
        import coacd  # noqa: F401
    except ImportError:
        return False
    return True


def _scene(mesh: trimesh.Trimesh):
    import open3d as o3d

    scene = o3d.t.geometry.RaycastingScene()
    scene.add_triangles(
        o3d.core.Tensor(np.asarray(mesh.vertices, dtype=np.float32)),
        o3d.core.Tensor(np.asarray(mesh.faces, dtype=np.uint32)),
    )
    return scene


def concavity_m(
    mesh: trimesh.Trimesh, within: trimesh.Trimesh | None = None, n_samples: int = 2000, seed: int = 0
) -> float:
    """How much a convex hull of ``mesh`` overstates it: the largest distance [m] from
    points sampled on the hull's surface to the mesh's surface (0 for a convex mesh).

    With ``within`` (the watertight surface of the whole tool), hull points inside
    the tool (e.g. a grip's hull over the shaft it sleeves) do not count, and the
    distance is to the tool's surface: only volume the hull adds outside the tool
    matters for collision. Exact point-to-triangle distances (Open3D), so an open
    ``mesh`` works too.
    """
    import open3d as o3d

    hull = mesh.convex_hull
    pts, _ = trimesh.sample.sample_surface(hull, n_samples, seed=seed)
    q = o3d.core.Tensor(np.vstack([pts, hull.vertices]).astype(np.float32))
    if within is None:
        d = _scene(mesh).compute_distance(q).numpy()
    else:
        scene = _scene(within)
        d = scene.compute_distance(q).numpy()
        d = d[scene.compute_occupancy(q).numpy() < 0.5]
    return float(d.max()) if len(d) else 0.0


def _cache_dir() -> Path:
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "robot-handover" / "convex"


def _key(mesh: trimesh.Trimesh, cfg: DecompositionConfig) -> str:
    h = hashlib.sha256()
    h.update(np.ascontiguousarray(mesh.vertices, dtype=np.float64).tobytes())
    h.update(np.ascontiguousarray(mesh.faces, dtype=np.int64).tobytes())
    h.update(repr(sorted(asdict(cfg).items())).encode())
    return h.hexdigest()[:32]


@functools.lru_cache(maxsize=256)
def _decompose_cached(key: str, vertices: bytes, faces: bytes, cfg: DecompositionConfig) -> tuple[trimesh.Trimesh, ...]:
    path = _cache_dir() / f"{key}.npz"
    if path.is_file():
        try:
            data = np.load(path)
            n = int(data["n"])
            return tuple(trimesh.Trimesh(data[f"v{i}"], data[f"f{i}"], process=False) for i in range(n))
        except (OSError, KeyError, ValueError):
            pass  # a corrupt cache entry is recomputed
    import coacd

    coacd.set_log_level("error")
    v = np.frombuffer(vertices, dtype=np.float64).reshape(-1, 3)
    f = np.frombuffer(faces, dtype=np.int64).reshape(-1, 3)
    result = coacd.run_coacd(
        coacd.Mesh(v, f),
        threshold=cfg.threshold,
        max_convex_hull=cfg.max_pieces,
        resolution=cfg.resolution,
        mcts_iterations=cfg.mcts_iterations,
        seed=cfg.seed,
    )
    pieces = tuple(trimesh.Trimesh(np.asarray(pv), np.asarray(pf), process=True).convex_hull for pv, pf in result)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        arrays = {"n": np.array(len(pieces))}
        for i, p in enumerate(pieces):
            arrays[f"v{i}"] = p.vertices
            arrays[f"f{i}"] = p.faces
        tmp = path.with_suffix(".tmp.npz")
        np.savez(tmp, **arrays)
        tmp.replace(path)
    except OSError:
        pass  # a read-only cache only costs time
    return pieces


def convex_pieces(
    part: ToolPart | trimesh.Trimesh,
    cfg: DecompositionConfig = DecompositionConfig(),
    within: trimesh.Trimesh | None = None,
) -> tuple[trimesh.Trimesh, ...]:
    """Convex meshes (in the part's frame [m]) that together cover the part.

    The part is first split into its connected pieces (e.g. the hacksaw's two
    blade holders); each piece is returned as is when convex, as its hull when
    nearly convex (:func:`concavity_m` against ``within``, the whole tool, when
    given; see :class:`DecompositionConfig`) or when ``coacd`` is not installed,
    else as CoACD's pieces. Treat the returned meshes as read-only.
    """
    mesh = part.mesh if isinstance(part, ToolPart) else part
    if mesh.is_convex:
        return (mesh,)
    m = mesh.copy()
    m.merge_vertices()
    components = [c for c in m.split(only_watertight=False) if len(c.faces) >= 4] or [m]
    out: list[trimesh.Trimesh] = []
    for comp in components:
        try:
            hull = comp.convex_hull
        except Exception:  # a flat sliver: no volume to collide with
            continue
        if hull.volume <= 0:
            continue
        limit = max(cfg.min_concavity_m, cfg.max_concavity_ratio * float(np.linalg.norm(hull.extents)))
        if comp.is_convex or not coacd_available() or concavity_m(comp, within=within) <= limit:
            out.append(hull)
            continue
        v = np.ascontiguousarray(comp.vertices, dtype=np.float64)
        f = np.ascontiguousarray(comp.faces, dtype=np.int64)
        out.extend(_decompose_cached(_key(comp, cfg), v.tobytes(), f.tobytes(), cfg))
    return tuple(out) if out else (mesh.convex_hull,)


_TOOL_CACHE: dict[tuple[int, DecompositionConfig], tuple[ToolModel, dict[str, tuple[trimesh.Trimesh, ...]]]] = {}


def tool_convex_pieces(
    tool: ToolModel, cfg: DecompositionConfig = DecompositionConfig()
) -> dict[str, tuple[trimesh.Trimesh, ...]]:
    """Convex pieces of every part of ``tool``, by part name (cached per tool object).

    Concavity is judged against the whole tool when its concatenated surface is
    watertight (a hull over a region another part fills costs nothing).
    """
    key = (id(tool), cfg)
    hit = _TOOL_CACHE.get(key)
    if hit is not None and hit[0] is tool:
        return hit[1]
    whole = tool.mesh()
    whole.merge_vertices()
    within = whole if whole.is_watertight else None
    pieces = {p.name: convex_pieces(p, cfg, within=within) for p in tool.parts}
    _TOOL_CACHE[key] = (tool, pieces)
    return pieces

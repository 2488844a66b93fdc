"""The registration's view of a tool model: surface samples with normals and part colour
groups, principal axes and (near) symmetries, cached per model (000 §II-B; see
:mod:`robot_handover.perception.registration`)."""

from __future__ import annotations

import weakref
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import open3d as o3d
import trimesh
from numpy.typing import NDArray
from scipy.spatial import cKDTree

from robot_handover.perception.segmentation import principal_axes
from robot_handover.perception.symmetry import near_symmetries, tool_symmetries
from robot_handover.tools.model import ToolModel

if TYPE_CHECKING:  # only the type: the settings are read by attribute
    from robot_handover.perception.registration import RegistrationConfig

Array = NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class _ModelCache:
    points: Array  # (N, 3) tool frame
    normals: Array  # (N, 3)
    target: o3d.geometry.PointCloud
    tree: cKDTree
    centroid: Array
    axes: Array
    extent: Array
    colour_group: NDArray[np.int64]  # (N,) colour group of each sample's part, -1 when the part has no colour
    n_colour_groups: int
    group_chroma: Array  # (n_colour_groups, 3) chromaticity r, g, b / (r + g + b) of each group's colour
    near: tuple[Array, ...]  # (4, 4) near symmetries T_tool_tool'
    exact: tuple[Array, ...]  # (4, 4) exact symmetries


_CACHE: "weakref.WeakKeyDictionary[ToolModel, dict[tuple, _ModelCache]]" = weakref.WeakKeyDictionary()


def _colour_groups(model: ToolModel, part_index: NDArray[np.int64]) -> tuple[NDArray[np.int64], Array]:
    """Colour group per sample (parts of the same rgba share one; -1 without rgba) and each
    group's chromaticity (n_groups, 3)."""
    keys: dict[tuple, int] = {}
    per_part = []
    for p in model.parts:
        c = model.rgba.get(p.name)
        if c is None:
            per_part.append(-1)
            continue
        k = tuple(np.round(np.asarray(c[:3], float), 2))
        per_part.append(keys.setdefault(k, len(keys)))
    rgb = np.array(list(keys), float).reshape(-1, 3)
    chroma = rgb / np.maximum(rgb.sum(axis=1, keepdims=True), 1e-6)
    return np.asarray(per_part, np.int64)[part_index], chroma


def model_surface(
    model: ToolModel, n: int = 3000, seed: int = 0, near_symmetry_max_m: float = 0.015, exact_symmetry_m: float = 0.0025
) -> _ModelCache:
    """Surface samples with face normals, part colour groups, principal axes and (near)
    symmetries of the model; cached per model."""
    per = _CACHE.setdefault(model, {})
    key = (n, seed, near_symmetry_max_m, exact_symmetry_m)
    if key in per:
        return per[key]
    mesh = model.mesh()
    rng = np.random.default_rng(seed)
    p, fi = trimesh.sample.sample_surface(mesh, n, seed=int(rng.integers(2**31)))
    pts = np.asarray(p, float)
    normals = np.asarray(mesh.face_normals[fi], float)
    # model.mesh() concatenates the parts in order: a face index names its part.
    face_ends = np.cumsum([len(part.mesh.faces) for part in model.parts])
    part_index = np.searchsorted(face_ends, np.asarray(fi), side="right")
    groups, group_chroma = _colour_groups(model, part_index)
    target = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(pts))
    target.normals = o3d.utility.Vector3dVector(normals)
    c, A, ext = principal_axes(pts)
    compact = ext[1] > ext[0] / 1.6
    near = near_symmetries(model, A, near_symmetry_max_m, exact_symmetry_m, quarter_turns=compact)
    cache = _ModelCache(pts, normals, target, cKDTree(pts), c, A, ext, groups, len(group_chroma), group_chroma, near,
                        tool_symmetries(model))
    per[key] = cache
    return cache


def _model(model: ToolModel, config: "RegistrationConfig") -> _ModelCache:
    return model_surface(model, config.model_points, config.seed, config.near_symmetry_max_m, config.exact_symmetry_m)


_SUBSETS: "weakref.WeakKeyDictionary[_ModelCache, dict[int, _ModelCache]]" = weakref.WeakKeyDictionary()


def _subset_model(model: _ModelCache, n: int) -> _ModelCache:
    """The first ``n`` samples of the model (the samples are in random order), cached."""
    per = _SUBSETS.setdefault(model, {})
    if n not in per:
        per[n] = _ModelCache(
            model.points[:n], model.normals[:n], model.target, model.tree, model.centroid, model.axes, model.extent,
            model.colour_group[:n], model.n_colour_groups, model.group_chroma, model.near, model.exact,
        )
    return per[n]

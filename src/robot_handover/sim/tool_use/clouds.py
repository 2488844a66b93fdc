"""Candidate objects' clouds sampled from their meshes (stands in for perception's clusters)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import trimesh
from numpy.typing import NDArray

from robot_handover.geometry.transforms import transform_points
from robot_handover.planning.tool_use.clouds import ObjectCloud
from robot_handover.sim.tool_use.tools import ProceduralTool

Array = NDArray[np.float64]


@dataclass(frozen=True)
class MeshCloudConfig:
    """Cloud sampling.

    Attributes:
        n_points: points per object before removing faces hidden from above.
        noise_m: standard deviation of isotropic Gaussian noise on every point [m]
            (an RGB-D sensor at ~1 m has a few mm of depth noise).
    """

    n_points: int = 4000
    noise_m: float = 0.002


def sample_cloud(
    tool: ProceduralTool, T_world_tool: Array, rng: np.random.Generator, config: MeshCloudConfig = MeshCloudConfig(), name: str | None = None
) -> ObjectCloud:
    """A noisy cloud of the object's surfaces visible from above (normals with z >= -0.1)."""
    mesh = tool.mesh()
    pts, face = trimesh.sample.sample_surface(mesh, config.n_points, seed=int(rng.integers(2**31)))
    keep = mesh.face_normals[face][:, 2] >= -0.1
    p = transform_points(T_world_tool, pts[keep]) + rng.normal(0.0, config.noise_m, size=(int(keep.sum()), 3))
    return ObjectCloud(name or tool.name, p, 0.0)


class PresentedClouds:
    """A :class:`~robot_handover.planning.tool_use.clouds.CloudSource` over presented objects."""

    def __init__(self, tools: list[ProceduralTool], poses: list[Array], seed: int, config: MeshCloudConfig = MeshCloudConfig()):
        if len(tools) != len(poses):
            raise ValueError(f"{len(tools)} tools but {len(poses)} poses")
        self._tools, self._poses, self._seed, self._config = tools, poses, seed, config

    def clouds(self) -> list[ObjectCloud]:
        rng = np.random.default_rng(self._seed)
        return [sample_cloud(t, T, rng, self._config) for t, T in zip(self._tools, self._poses)]

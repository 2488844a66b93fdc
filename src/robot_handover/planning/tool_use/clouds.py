"""Where candidate objects' point clouds come from: a small seam.

Perception (table RANSAC + clustering) will provide segmented clusters; until then
the simulated cell samples the objects' meshes. Planning only sees
:class:`ObjectCloud` values through :class:`CloudSource`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]


@dataclass(frozen=True)
class ObjectCloud:
    """One segmented object on the table.

    Attributes:
        name: an identifier of the cluster (for reports only; never used for the choice).
        points_world: (N, 3) points in the world frame [m], z up, table top at ``z_table``.
        z_table: height of the table plane in the world [m].
    """

    name: str
    points_world: Array
    z_table: float = 0.0

    def __post_init__(self) -> None:
        p = np.asarray(self.points_world, dtype=float)
        if p.ndim != 2 or p.shape[1] != 3 or len(p) < 20:
            raise ValueError(f"cloud {self.name!r}: expected (N>=20, 3) points, got shape {p.shape}")
        object.__setattr__(self, "points_world", p)


class CloudSource(Protocol):
    """Anything that returns the segmented candidate objects currently presented."""

    def clouds(self) -> list[ObjectCloud]:
        """The candidate objects' clouds (possibly empty)."""
        ...

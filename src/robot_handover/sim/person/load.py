"""What the person's hand carries: the forces of the contacts between the hand's geoms and
the tool's geoms (``mujoco.mj_contactForce``), in the world frame."""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]


@dataclass(frozen=True)
class HandLoad:
    """The hand's hold on the tool at one instant.

    Attributes:
        force_world_n: total force (3,) the hand's contacts exert on the tool, world [N].
        n_contacts: hand-tool contacts. normals_world: each contact's normal (K, 3), pointing
            from the hand into the tool. forces_n: each contact's normal force (K,) [N].
    """

    force_world_n: Array
    n_contacts: int
    normals_world: Array
    forces_n: Array

    def opposing(self, min_force_n: float = 0.05, cos_max: float = -0.3) -> bool:
        """Two contacts, each pressing at least ``min_force_n`` [N], whose normals point
        against each other (cosine below ``cos_max``): the tool is pinched, not just touched."""
        N = self.normals_world[self.forces_n >= min_force_n]
        if len(N) < 2:
            return False
        return bool(np.min(N @ N.T) < cos_max)

    def holds(self, weight_n: float, share: float = 0.5) -> bool:
        """The hand holds the tool: opposing contacts carrying at least ``share`` of the
        tool's weight ``weight_n`` [N] upward."""
        return self.opposing() and float(self.force_world_n[2]) >= share * weight_n


def hand_load(model: mujoco.MjModel, data: mujoco.MjData, hand_geoms: frozenset[int],
              tool_geoms: frozenset[int]) -> HandLoad:
    """Sum the contact forces between ``hand_geoms`` and ``tool_geoms`` (geom ids) acting on
    the tool. MuJoCo's contact frame has its first axis along the normal from geom1 to
    geom2, and ``mj_contactForce`` gives the force on geom2 in that frame."""
    total = np.zeros(3)
    normals, forces = [], []
    f6 = np.zeros(6)
    contacts = data.contact  # read once: one array per field, not one wrapper per contact
    for i, (g1, g2) in enumerate(contacts.geom[: data.ncon].tolist()):
        if g1 in hand_geoms and g2 in tool_geoms:
            sign = 1.0
        elif g2 in hand_geoms and g1 in tool_geoms:
            sign = -1.0
        else:
            continue
        mujoco.mj_contactForce(model, data, i, f6)
        frame = contacts.frame[i].reshape(3, 3)
        total += sign * (frame.T @ f6[:3])
        normals.append(sign * frame[0])
        forces.append(f6[0])
    N = np.asarray(normals, float).reshape(-1, 3)
    return HandLoad(total, len(forces), N, np.asarray(forces, float))

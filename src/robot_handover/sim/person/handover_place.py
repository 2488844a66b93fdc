"""Where the receiver expects to take the tool, by its own rule (not the robot's planner's).

People hand objects over between themselves, near the middle of the distance between
them: Hansen et al. 2017 (*Percept. Mot. Skills*, doi:10.1177/0031512516682668) tested the
hypothesis that the handover occurs at half the interpersonal distance and found its
location to depend strongly on that distance; Kato et al. 2019 (*PLOS ONE*,
doi:10.1371/journal.pone.0217129) found that people adapt the handover location to their
partner. A rough prior, then, and the receiver treats it as one: it expects the handover
at the midpoint between the giver's body (the robot arm's shoulder, where its reach starts)
and its own upper body, and reaches for the tool where it is actually offered once it sees
it (``sim.receiver``, ``sim.behaviours_perturbed``).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]


def expected_handover_place(p_world_giver_body: Array, p_world_receiver_body: Array) -> Array:
    """The midpoint (3,) [m] between the giver's body ``p_world_giver_body`` (3,) [m] and the
    receiver's upper body ``p_world_receiver_body`` (3,) [m]."""
    g = np.asarray(p_world_giver_body, float)
    r = np.asarray(p_world_receiver_body, float)
    if g.shape != (3,) or r.shape != (3,) or not (np.all(np.isfinite(g)) and np.all(np.isfinite(r))):
        raise ValueError(f"the giver's and the receiver's bodies must be finite (3,) points [m], got {g!r} and {r!r}")
    return 0.5 * (g + r)

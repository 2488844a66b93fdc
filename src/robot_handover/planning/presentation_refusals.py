"""The refusals the presentation planners share: the handover location beyond the arm's
reach and no grasp to present from (:class:`~robot_handover.refusal.Refusal`, their
``reason`` text as the plans have always given it).

The search of :mod:`robot_handover.planning.presentation` and the handle-first rule of
:mod:`robot_handover.planning.handle_first` both refuse a handover location out of reach,
and every strategy refuses to present a tool it could not grasp; each builds its refusal
here, so that the code and the text are the same wherever it is refused.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from robot_handover.refusal import Refusal, RefusalCode

Array = NDArray[np.float64]


def out_of_reach_refusal(p_world_handover: Array, p_world_shoulder: Array | None,
                         max_reach_m: float) -> Refusal | None:
    """:data:`RefusalCode.OUT_OF_REACH` when the handover location (3,) [m] is farther than
    ``max_reach_m`` [m] from the shoulder (3,) [m]; None when within reach or without a
    shoulder. Its values: ``reach_m`` and ``max_reach_m`` [m]."""
    if p_world_shoulder is None:
        return None
    p_h = np.asarray(p_world_handover, float)
    reach = float(np.linalg.norm(p_h - p_world_shoulder))
    if reach <= max_reach_m:
        return None
    return Refusal(RefusalCode.OUT_OF_REACH,
                   f"handover location {p_h.round(3).tolist()} is {reach:.2f} m from the shoulder, beyond the arm's "
                   f"reach of {max_reach_m:.2f} m", {"reach_m": reach, "max_reach_m": float(max_reach_m)})


def no_grasp_refusal(detail: str, grasp_refusal: Refusal | None = None) -> Refusal:
    """:data:`RefusalCode.NO_GRASP` for a presentation with no grasp to present from:
    ``detail`` is its reason; the grasp's own code, when typed, is in ``values["grasp_code"]``."""
    values: dict[str, float | str] = {} if grasp_refusal is None else {"grasp_code": grasp_refusal.code.value}
    return Refusal(RefusalCode.NO_GRASP, detail, values)

"""What an episode (:mod:`robot_handover.episode.runner`) produces: its phases in order,
the per-tick trace it samples, and its result with the resolved configuration (written to
disk by :mod:`robot_handover.eval.record`)."""

from __future__ import annotations

from dataclasses import asdict, dataclass, is_dataclass

import numpy as np
from numpy.typing import NDArray

from robot_handover.episode.failures import Failure

Array = NDArray[np.float64]
#: The episode's phases in order ("retract": the retreat from the receiver's hand; "home":
#: the joint move back to the home configuration, away from the person).
PHASES: tuple[str, ...] = ("perceive", "plan", "approach", "descend", "close", "lift", "gesture", "transport", "transfer",
                           "retract", "home")


@dataclass
class EpisodeResult:
    """Everything an episode produced (written to disk by :mod:`robot_handover.eval.record`)."""

    success: bool
    failure: Failure | None
    failure_detail: str
    metrics: dict[str, float]
    phases: list[dict]
    events: list[dict]
    trace: dict[str, Array]
    plans: dict
    config: dict


class _Trace:
    """Per-tick samples, appended to Python lists (cheap) and stacked at the end."""

    def __init__(self) -> None:
        self.cols: dict[str, list] = {}

    def add(self, **values) -> None:
        for k, v in values.items():
            self.cols.setdefault(k, []).append(v)

    def arrays(self) -> dict[str, Array]:
        return {k: np.asarray(v) for k, v in self.cols.items()}


def _config_dict(obj) -> dict:
    if is_dataclass(obj):
        return {k: _config_dict(v) for k, v in asdict(obj).items()}
    if isinstance(obj, dict):
        return {k: _config_dict(v) for k, v in obj.items()}
    if isinstance(obj, (tuple, list)):
        return [_config_dict(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, (np.floating, np.integer)):
        return obj.item()
    return obj

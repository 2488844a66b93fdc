"""The simulated cell's configuration (:mod:`robot_handover.sim.cell`): the static layout
and the seeded ranges of what varies between episodes (the tool's place on the table, the
receiver's resting palm, the receiver's take), the receiver's hand and an injected knock."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from robot_handover.sim.knock import KnockConfig
from robot_handover.sim.scene import SceneConfig


@dataclass(frozen=True)
class CellConfig:
    """The cell and the seeded ranges of what varies between episodes.

    Attributes:
        scene: the static layout.
        tool_xy_m: nominal tool position on the table (x, y) [m].
        tool_xy_range_m: half-width of the uniform tool position range (x, y) [m].
        tool_yaw_rad: nominal yaw of the tool's x axis about world z [rad].
        tool_yaw_range_rad: half-width of the uniform yaw range [rad].
        hand_rest_m: nominal resting palm position of the receiver [m].
        hand_rest_range_m: half-width of the uniform palm rest range per axis [m].
        settle_s: time to let the tool settle on the table at reset [s].
        distance_every: compute the robot-receiver distance every this many ticks.
        reach_radius_m: the receiver starts reaching once the offered handle is this close
            to the resting palm [m].
        receiver_handover_m: where the receiver expects the handover [m]; None: its own
            rule (``sim.person.handover_place``: the midpoint between the robot's shoulder
            and the receiver's upper body).
        depth_noise: apply the RGB-D sensor model (noise growing with distance, missing
            pixels at grazing angles and edges; ``sim.depth_model``) to rendered depth.
        take_rise_s: (min, max) time for the receiver's load to rise to the tool's weight
            [s] (003 §II-B: ~0.5 s), drawn per episode.
        take_pull_rate_weights_per_s: growth of the receiver's pull after that, in tool
            weights per second (up and toward the body) [1/s].
        take_max_weights: the receiver pulls at most this many tool weights [-].
        pad_force_per_actuator_n: squeeze force at the pads per unit of the 2F-85's
            tendon actuator force [N/N]: 8.7-8.9 measured in this model on a fixed box 6-70 mm
            wide at 2-30 units, where the servo does not cap it (``planning.grasp_hold``;
            ``tests/test_grasp_hold.py``). 5.0 until this was measured: every commanded
            squeeze was then 1.75-1.9 times larger in the cell than asked.
        knock: an injected bump on the tool while the robot presents it
            (:mod:`robot_handover.sim.knock`); off by default.
    """

    scene: SceneConfig = SceneConfig()
    tool_xy_m: tuple[float, float] = (0.48, -0.22)
    tool_xy_range_m: tuple[float, float] = (0.05, 0.05)
    tool_yaw_rad: float = np.pi / 2
    tool_yaw_range_rad: float = 0.35
    hand_rest_m: tuple[float, float, float] = (0.50, 0.72, 0.92)
    hand_rest_range_m: tuple[float, float, float] = (0.05, 0.04, 0.04)
    settle_s: float = 0.4
    distance_every: int = 10
    reach_radius_m: float = 0.45
    receiver_handover_m: tuple[float, float, float] | None = None
    depth_noise: bool = True
    take_rise_s: tuple[float, float] = (0.4, 0.6)
    take_pull_rate_weights_per_s: float = 0.5
    take_max_weights: float = 2.5
    pad_force_per_actuator_n: float = 8.8
    extra: dict = field(default_factory=dict)
    #: The receiver's hand: "proxy" (the mocap palm, :class:`SimCell`) or "physical" (the
    #: person's articulated hand holding by contact, ``sim.person_cell`` and
    #: ``sim.person.physical_hand``); see :func:`make_cell`.
    hand: str = "proxy"
    knock: KnockConfig = KnockConfig()
    #: The physical person asks for the tool with 001's open palm and holds the hand out
    #: (``sim.person.behaviour``); off, it rests open and waits for the tool to come.
    person_asks: bool = False

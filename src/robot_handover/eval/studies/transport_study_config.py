"""The set-up of the perturbed-handover transport study (paper 002 §5.2, §5.3;
:mod:`robot_handover.eval.studies.transport_study`): where things are, and the protocol
(settings, receiver scenarios, participants, trials, follower, timing)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from robot_handover.control.coupling import SETTINGS, paper_setting
from robot_handover.control.dmp_transport import DMPTransportConfig
from robot_handover.errors import ConfigError
from robot_handover.sim.behaviours_perturbed import SCENARIOS


@dataclass(frozen=True)
class StudyGeometry:
    """Where things are (world frame, z up, robot base at the origin facing +x).

    Attributes:
        q_start: arm joint positions at the start of the transport [rad] (the UR5e home,
            gripper pointing down at about (0.49, 0.13, 0.34)).
        p_world_tcp_goal: TCP position at the handover pose [m].
        goal_yaw_rad: rotation of the handover pose about world z relative to the start [rad].
        p_tcp_handle: the handle centre in the TCP frame [m] (the TCP z axis is the approach
            direction, down at the start: the handle hangs 10 cm below the TCP).
        p_world_palm_start: the receiver's palm at rest, beside the table (+y) [m].
    """

    q_start: tuple[float, ...] = (-1.5708, -1.5708, 1.5708, -1.5708, -1.5708, 0.0)
    p_world_tcp_goal: tuple[float, float, float] = (0.45, 0.50, 0.40)
    goal_yaw_rad: float = math.pi / 4
    p_tcp_handle: tuple[float, float, float] = (0.0, 0.0, 0.10)
    p_world_palm_start: tuple[float, float, float] = (0.50, 0.80, 0.10)


@dataclass(frozen=True)
class TransportStudyConfig:
    """The study's protocol.

    Attributes:
        settings: controller settings (002 Table 1).
        scenarios: receiver scenarios (keys of ``behaviours_perturbed.SCENARIOS``).
        participants: simulated participants (paper: 21).
        trials_per_setting: trials per setting and scenario for each participant (paper: 5,
            in randomised order over the 15 trials).
        seed: master seed; every participant and trial derives its own generator from it.
        follower: "ik" (damped least-squares IK on the UR5e model) or "ideal".
        dt_s: control period [s] (500 Hz).
        timeout_s: longest episode [s].
        contact_m: palm-centre to handle-centre distance counted as the hands colliding [m]
            (half a palm's thickness plus a handle's radius).
        idle_speed_mps: robot TCP speed below which it counts as idle [m/s].
        transport: settings of the transport (z rotation only, as the safe strategy).
        geometry: the layout.
    """

    settings: tuple[str, ...] = tuple(SETTINGS)
    scenarios: tuple[str, ...] = tuple(SCENARIOS)
    participants: int = 21
    trials_per_setting: int = 5
    seed: int = 0
    follower: str = "ik"
    dt_s: float = 0.002
    timeout_s: float = 15.0
    contact_m: float = 0.03
    idle_speed_mps: float = 0.01
    transport: DMPTransportConfig = field(default_factory=lambda: DMPTransportConfig(z_rotation_only=True))
    geometry: StudyGeometry = field(default_factory=StudyGeometry)

    def __post_init__(self) -> None:
        for s in self.settings:
            paper_setting(s)
        for s in self.scenarios:
            if s not in SCENARIOS:
                raise ConfigError(f"unknown scenario {s!r}, expected some of {sorted(SCENARIOS)}")
        if self.participants < 1 or self.trials_per_setting < 1:
            raise ConfigError(f"participants ({self.participants}) and trials_per_setting ({self.trials_per_setting}) must be >= 1")
        if self.follower not in ("ik", "ideal"):
            raise ConfigError(f"follower = {self.follower!r}, expected 'ik' or 'ideal'")

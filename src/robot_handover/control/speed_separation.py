"""The robot's speed near a person: ISO/TS 15066's power-and-force limiting (PFL) and
speed-and-separation monitoring (SSM) as one speed cap.

Two regimes meet in a handover. Far from the person the robot may move only as fast as
it can still stop before it reaches them (SSM, ISO/TS 15066 §5.5.4, eq 1):

    S_p = v_h (T_r + T_s) + v_r T_r + B + C,    B = v_r^2 / (2 a_s),  T_s = v_r / a_s

with ``v_h`` the person's speed toward the robot [m/s], ``v_r`` the robot's [m/s], ``T_r``
the reaction time (tracker latency, one frame, the control period) [s], ``T_s`` the
stopping time and ``B`` the stopping distance at the braking deceleration ``a_s`` [m/s^2],
and ``C`` the intrusion distance [m] (here the hand's reach beyond the tracked palm
centre). Solving ``S_p <= d`` for ``v_r`` gives :func:`ssm_max_speed_m_s`.

Close to the hand, where contact is the point of a handover, SSM would stop the robot;
there contact is allowed at the speed whose transferred energy keeps the contact force
within the body region's limit (PFL, ISO/TS 15066 Annex A, eqs A.6 and A.7):

    v_rel,max = F_max / sqrt(mu k),     mu = (1/m_H + 1/m_R)^-1,    m_R = M/2 + m_L

with ``F_max`` the body region's permissible force [N], ``k`` its effective spring
constant [N/m], ``m_H`` its effective mass [kg], ``M`` the robot's moving mass and ``m_L``
its payload (gripper and tool) [kg]. The limit is on the *relative* speed, so the hand's
own approach speed is taken off the robot's share (:func:`pfl_max_relative_speed_m_s`).

By default the quasi-static (clamping) force is used for the transient contact the
handover makes, a margin of 2 on the standard's transient value. The cap is
``min(v_max, max(v_pfl - v_h, v_ssm(d)))``, never below 0.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from robot_handover.errors import ConfigError


@dataclass(frozen=True)
class BodyRegion:
    """One body region of ISO/TS 15066 Annex A.

    Attributes:
        name: the region's name.
        max_force_n: permissible quasi-static contact force (Table A.2) [N].
        spring_n_per_m: effective spring constant (Table A.3) [N/m].
        mass_kg: effective mass (Table A.3) [kg].
        transient_allowed: whether transient contact is permitted at all (not for the face).
    """

    name: str
    max_force_n: float
    spring_n_per_m: float
    mass_kg: float
    transient_allowed: bool = True


#: The body regions a handover comes near (ISO/TS 15066:2016 Tables A.2 and A.3).
BODY_REGIONS: dict[str, BodyRegion] = {
    "hand": BodyRegion("hand and fingers", 140.0, 75_000.0, 0.6),
    "lower_arm": BodyRegion("lower arm and wrist", 160.0, 40_000.0, 2.0),
    "upper_arm": BodyRegion("upper arm and elbow", 150.0, 30_000.0, 3.0),
    "chest": BodyRegion("chest", 140.0, 25_000.0, 40.0),
    "face": BodyRegion("face", 65.0, 75_000.0, 4.4, transient_allowed=False),
}

#: The UR5e's mass [kg] (Universal Robots' data sheet), all of it counted as moving (conservative).
UR5E_MASS_KG = 20.6


def body_region(name: str) -> BodyRegion:
    """The body region ``name``; the error lists the known ones."""
    if name not in BODY_REGIONS:
        raise ConfigError(f"unknown body region {name!r}; known regions: {sorted(BODY_REGIONS)}")
    return BODY_REGIONS[name]


def robot_effective_mass_kg(robot_moving_mass_kg: float, payload_kg: float) -> float:
    """``m_R = M/2 + m_L`` (ISO/TS 15066 eq A.4) [kg]."""
    if robot_moving_mass_kg <= 0 or payload_kg < 0:
        raise ConfigError(f"robot mass {robot_moving_mass_kg!r} kg must be > 0 and payload {payload_kg!r} kg >= 0")
    return 0.5 * robot_moving_mass_kg + payload_kg


def pfl_max_relative_speed_m_s(region: BodyRegion, robot_mass_kg: float, transient: bool = False) -> float:
    """Largest relative speed [m/s] of a contact with ``region`` whose energy keeps the
    force within the limit: ``F / sqrt(mu k)`` (eqs A.6, A.7); ``F`` is the quasi-static
    limit, twice it with ``transient`` (the standard's transient contact). 0 where
    transient contact is not permitted (the face). ``robot_mass_kg`` is ``m_R``."""
    if robot_mass_kg <= 0:
        raise ConfigError(f"robot effective mass {robot_mass_kg!r} kg must be > 0")
    if not region.transient_allowed:
        return 0.0
    mu = 1.0 / (1.0 / region.mass_kg + 1.0 / robot_mass_kg)
    force = region.max_force_n * (2.0 if transient else 1.0)
    return force / math.sqrt(mu * region.spring_n_per_m)


def ssm_max_speed_m_s(separation_m: float, human_speed_m_s: float, reaction_s: float, stop_decel_m_s2: float,
                      intrusion_m: float) -> float:
    """Largest robot speed [m/s] at which the protective separation distance of eq (1),
    ``v_h (T_r + v_r/a) + v_r T_r + v_r^2 / (2a) + C``, stays within ``separation_m`` [m];
    0 where even a robot at rest is too close. ``human_speed_m_s`` is the person's speed
    toward the robot (>= 0) [m/s]."""
    if reaction_s < 0 or stop_decel_m_s2 <= 0 or intrusion_m < 0:
        raise ConfigError(f"need reaction_s >= 0 ({reaction_s!r}), stop_decel_m_s2 > 0 ({stop_decel_m_s2!r}), "
                          f"intrusion_m >= 0 ({intrusion_m!r})")
    v_h = max(0.0, float(human_speed_m_s))
    a = float(stop_decel_m_s2)
    # (1 / 2a) v^2 + (T_r + v_h / a) v + (v_h T_r + C - d) <= 0
    b = reaction_s + v_h / a
    c = v_h * reaction_s + intrusion_m - float(separation_m)
    if c >= 0.0:
        return 0.0
    return a * (-b + math.sqrt(b * b - 2.0 * c / a))


@dataclass(frozen=True)
class SpeedSeparationConfig:
    """The speed cap near the receiver (see the module docstring).

    Attributes:
        region: the body region the robot approaches (a key of :data:`BODY_REGIONS`).
        transient: use the standard's transient-contact force (twice the quasi-static);
            off by default, a margin of 2.
        robot_moving_mass_kg: ``M`` [kg] (the UR5e's whole mass, conservative).
        payload_kg: ``m_L`` [kg]: the gripper (the 2F-85's 0.925 kg) and a tool of up to 0.6 kg.
        reaction_s: ``T_r`` [s]: the tracker's 50 ms latency, a 33 ms frame and the control period.
        stop_decel_m_s2: ``a_s`` [m/s^2]: the braking the follower commands (below the
            UR5e's stop category 2 ramps).
        intrusion_m: ``C`` [m]: the fingers' reach beyond the tracked palm centre.
        max_speed_m_s: the cap away from the person [m/s].
        min_speed_m_s: the robot may always creep at this speed [m/s] (0: it may be stopped).
    """

    region: str = "hand"
    transient: bool = False
    robot_moving_mass_kg: float = UR5E_MASS_KG
    payload_kg: float = 1.5
    reaction_s: float = 0.1
    stop_decel_m_s2: float = 2.5
    intrusion_m: float = 0.1
    max_speed_m_s: float = 1.0
    min_speed_m_s: float = 0.05

    def __post_init__(self) -> None:
        body_region(self.region)
        robot_effective_mass_kg(self.robot_moving_mass_kg, self.payload_kg)
        if not 0.0 <= self.min_speed_m_s <= self.max_speed_m_s:
            raise ConfigError(f"SpeedSeparationConfig: need 0 <= min_speed_m_s ({self.min_speed_m_s!r}) <= "
                              f"max_speed_m_s ({self.max_speed_m_s!r})")
        ssm_max_speed_m_s(1.0, 0.0, self.reaction_s, self.stop_decel_m_s2, self.intrusion_m)

    @property
    def contact_speed_m_s(self) -> float:
        """The PFL relative speed [m/s] for this region, robot and payload."""
        m_R = robot_effective_mass_kg(self.robot_moving_mass_kg, self.payload_kg)
        return pfl_max_relative_speed_m_s(body_region(self.region), m_R, self.transient)

    def gap_limit_m_s(self, gap_m: float, human_speed_m_s: float = 0.0) -> float:
        """The speed cap [m/s] for a robot part that is not meant to touch the person (the
        gripper, the arm), ``gap_m`` [m] from the hand's surface: the protective separation
        distance with no intrusion term (the gap is measured to the fingers' own spheres)
        and neither the power-and-force allowance nor the creep speed - at no gap it stops.
        The handle is brought to the palm under :meth:`limit_m_s`; the gripper is not."""
        v_h = max(0.0, float(human_speed_m_s))
        v = ssm_max_speed_m_s(max(float(gap_m), 0.0), v_h, self.reaction_s, self.stop_decel_m_s2, 0.0)
        return float(min(self.max_speed_m_s, v))

    def limit_m_s(self, separation_m: float, human_speed_m_s: float = 0.0) -> float:
        """The robot's speed cap [m/s] at ``separation_m`` [m] from the body region, the
        person moving toward the robot at ``human_speed_m_s`` [m/s]."""
        v_h = max(0.0, float(human_speed_m_s))
        v_pfl = self.contact_speed_m_s - v_h
        v_ssm = ssm_max_speed_m_s(separation_m, v_h, self.reaction_s, self.stop_decel_m_s2, self.intrusion_m)
        return float(min(self.max_speed_m_s, max(self.min_speed_m_s, v_pfl, v_ssm)))

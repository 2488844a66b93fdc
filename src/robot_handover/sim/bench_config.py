"""The transfer bench's configuration (:mod:`robot_handover.sim.transfer_bench`): its
arm's servos and friction, its sensors' noise, the simulated receiver's seeded ranges,
and one trial's set-up (tool mass, gripper mode, scenario, faults). Units SI.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field


@dataclass(frozen=True)
class ArmConfig:
    """The bench arm's joint servos and friction.

    Attributes:
        kp_nm_per_rad: PD stiffness per joint (shoulder, elbow, wrist) [N m/rad].
        kv_nms_per_rad: PD damping per joint [N m s/rad].
        frictionloss_nm: Coulomb friction per joint [N m] (gear friction; 003 §V-B found
            the HRP4R wrist's friction so high that its error missed the load).
        armature: rotor inertia per joint [kg m^2].
    """

    kp_nm_per_rad: tuple[float, float, float] = (1000.0, 500.0, 200.0)
    kv_nms_per_rad: tuple[float, float, float] = (40.0, 20.0, 3.0)
    frictionloss_nm: tuple[float, float, float] = (0.3, 0.2, 0.05)
    armature: tuple[float, float, float] = (0.05, 0.05, 0.01)


@dataclass(frozen=True)
class SensorNoise:
    """Noise of the bench's signals (one standard deviation unless said otherwise).

    Attributes:
        wrist_force_n: white noise per axis [N] (ATI Mini45-class resolution ~0.06 N).
        wrist_bias_n: a constant bias per axis, drawn once per trial [N] (taring removes it).
        joint_quantum_rad: encoder step [rad] (17-bit).
        joint_noise_rad: encoder noise [rad].
        joint_torque_nm: motor-current torque noise [N m] (current-based estimates are
            noisy, 003 §V-B).
        accel_mps2: accelerometer noise per axis [m/s^2].
        finger_quantum_m: finger position step [m].
        receiver_force_n: noise of the instrumented object's sensor [N].
        receiver_filter_hz: zero-phase low-pass applied when the receiver's load is analysed [Hz].
    """

    wrist_force_n: float = 0.08
    wrist_bias_n: float = 1.0
    joint_quantum_rad: float = 2 * math.pi / 2**17
    joint_noise_rad: float = 2e-5
    joint_torque_nm: float = 0.03
    accel_mps2: float = 0.05
    finger_quantum_m: float = 1e-5
    receiver_force_n: float = 0.05
    receiver_filter_hz: float = 30.0


@dataclass(frozen=True)
class ReceiverConfig:
    """The simulated receiver (003 §II-B: the load moves to the receiver in about 0.5 s).

    Ranges are drawn uniformly per trial from the seed.

    Attributes:
        grasp_delay_s: time from the end of the reach to the receiver's grasp [s].
        rise_time_s: 10–90 % rise time of the anticipatory lift force [s] (about 0.5 s in
            human handovers, 003 §II-B); the minimum-jerk ramp lasts rise/0.506.
        weight_estimate: the receiver's anticipated weight as a fraction of the true one.
        pull_start: when the hand's set point starts to move, as a fraction of the ramp's
            duration after the grasp (the receiver pulls once the object should be free).
        pull_speed_mps: set-point speed, up and away from the robot [m/s].
        pull_max_m: the set point stops after this travel [m].
        stiffness_n_per_m: hand stiffness [N/m] (human arm endpoint stiffness, a few
            hundred N/m in a relaxed grasp).
        damping_ns_per_m: hand damping [N s/m].
        rot_natural_freq_rad_s: how stiffly the receiver's wrist keeps the object's
            orientation from the grasp (it holds the tool upright), as a natural frequency
            with damping ratio 0.8 [rad/s].
        late_delay_s: grasp delay of a late receiver [s] (past the 1 s timer).
    """

    grasp_delay_s: tuple[float, float] = (0.2, 0.5)
    rise_time_s: tuple[float, float] = (0.4, 0.6)
    weight_estimate: tuple[float, float] = (0.85, 1.0)
    pull_start: tuple[float, float] = (0.6, 0.85)
    pull_speed_mps: tuple[float, float] = (0.03, 0.06)
    pull_max_m: float = 0.15
    stiffness_n_per_m: tuple[float, float] = (250.0, 400.0)
    damping_ns_per_m: float = 18.0
    rot_natural_freq_rad_s: float = 40.0
    late_delay_s: float = 1.5


@dataclass(frozen=True)
class BenchConfig:
    """One bench trial.

    Attributes:
        tool_mass_kg: mass of the held object [kg].
        gripper: ``"force"`` or ``"compliant"``.
        scenario: ``"transfer"``, ``"late"`` (late receiver) or ``"bump"`` (transport
            across a bar, then the transfer).
        friction_mu: true pad–object friction coefficient in the simulation.
        f_g0_n: the grip the grasp is made with [N] (the controller's ``f_G0``).
        compliant_stiffness_n_per_m: true stiffness of the compliant finger servo [N/m]
            (the actuator's nominal value differs, as a real finger's would).
        force_lag_s: time constant of the force gripper's force response [s].
        transport_s: transport duration in the bump scenario [s] (002: ~1.3 s).
        bump_overlap_m: how far the obstacle reaches above the tool's lower end at the
            height of the bump [m].
        bump_at_phase: when the bump happens, as a phase of the transport in [0, 1].
        bump_duration_s: how long the obstacle is in the tool's way [s].
        run_after_reach_s: simulated time after the reach [s].
        timestep_s: physics step [s]; two per control period.
        fault_at_s: inject a wrist-force fault this long after the reach [s], or None.
        fault_kind: ``"nan"`` or ``"saturate"``.
    """

    tool_mass_kg: float = 0.408
    gripper: str = "force"
    scenario: str = "transfer"
    friction_mu: float = 0.9
    f_g0_n: float = 5.0
    compliant_stiffness_n_per_m: float = 1800.0
    force_lag_s: float = 0.02
    transport_s: float = 1.0
    bump_overlap_m: float = 0.006
    bump_at_phase: float = 0.5
    bump_duration_s: float = 0.08
    run_after_reach_s: float = 3.0
    timestep_s: float = 0.001
    fault_at_s: float | None = None
    fault_kind: str = "nan"
    arm: ArmConfig = field(default_factory=ArmConfig)
    noise: SensorNoise = field(default_factory=SensorNoise)
    receiver: ReceiverConfig = field(default_factory=ReceiverConfig)

    def __post_init__(self) -> None:
        if not (math.isfinite(self.tool_mass_kg) and 0.05 <= self.tool_mass_kg <= 3.0):
            raise ValueError(f"tool_mass_kg={self.tool_mass_kg!r} must lie in [0.05, 3] kg for this bench")
        if self.gripper not in ("force", "compliant"):
            raise ValueError(f"gripper={self.gripper!r} must be 'force' or 'compliant'")
        if self.scenario not in ("transfer", "late", "bump"):
            raise ValueError(f"scenario={self.scenario!r} must be 'transfer', 'late' or 'bump'")
        if self.fault_kind not in ("nan", "saturate"):
            raise ValueError(f"fault_kind={self.fault_kind!r} must be 'nan' or 'saturate'")
        if not (math.isfinite(self.f_g0_n) and self.f_g0_n > 0):
            raise ValueError(f"f_g0_n={self.f_g0_n!r} must be > 0 N")

"""A small MuJoCo bench for the object-transfer phase alone (paper 003 §V–VI).

The scene: a planar three-joint arm (shoulder, elbow, wrist; hinges about world
y, PD position control with gravity compensation of the arm's own links and
Coulomb friction in the joints, like the HRP4R's) carries a parallel gripper
held parallel to the ground (003 §V-B); a wrist force/torque sensor and an
accelerometer sit on the gripper. Between the two finger pads hangs the object,
a free box with the tool's mass, held only by contact friction: lowering the
grip really lets it slip. A simulated receiver grasps the object's lower part
and takes its weight with a human-like profile (about 0.5 s, 003 §II-B): an
anticipatory lift force rising with a minimum-jerk profile toward its estimate
of the weight, plus a hand impedance whose set point starts moving up and away
after a short delay (the slight pull). The force the receiver's hand applies is
what the instrumented object of 003 §VI-A measures.

Signals reach the release policy through the release seam with realistic noise:
wrist force with bias and white noise, joint encoders with 17-bit quantisation,
motor-current joint torques with noise, an accelerometer with noise, finger
positions with quantisation. The receiver's measured load gets sensor noise and
is analysed with a zero-phase low-pass, as a recorded signal would be.

Scenarios: a normal transfer at the handover pose; a late receiver (grasps
1.5 s after the reach ended); a bump: halfway through a 1 s transport the tool's
lower end knocks against an obstacle (a padded bar that comes into its way
from below for 80 ms, as when the tool catches an edge or a passer-by's arm;
kinematic, so the knock is the same for every policy); then the receiver comes
as usual.

Gripper modes: ``"force"`` (pads pushed by force actuators with a 20 ms lag,
the force-controlled gripper) or ``"compliant"`` (pads on stiff-ish position
servos, the position-commanded compliant gripper, grasped with the procedure of
003 §V-C).

Units SI; world z up; the arm moves in the x–z plane, the pads close along y.
The arm has three joints, so the seam's joint arrays have length 3 here
(shoulder 0, elbow 1, wrist 2).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import Any, Callable, Protocol

import mujoco
import numpy as np
from numpy.typing import NDArray
from scipy.signal import butter, sosfiltfilt

from robot_handover.control.grip_actuation import CompliantGraspProcedure, CompliantGripConfig, CompliantGripModel
from robot_handover.control.load_estimation import G, calibrate_joint_error_gain
from robot_handover.control.release import ReleaseCommand, ReleaseInputs
from robot_handover.geometry.transforms import min_jerk, so3_log
from robot_handover.signals import GripperState, JointState, Wrench

Array = NDArray[np.float64]

#: Arm joint indices in the seam's joint arrays.
SHOULDER, ELBOW, WRIST = 0, 1, 2
UPPER_ARM_M = 0.30
FOREARM_M = 0.30
WRIST_TO_TCP_M = 0.12
SHOULDER_POS = np.array([0.0, 0.0, 1.25])
OBJECT_HALF = (0.015, 0.0125, 0.10)
#: How far the object's top reaches above the tool centre point [m] (pads are 30 mm tall).
OBJECT_TOP_ABOVE_TCP_M = 0.015
#: Receiver grasp point on the object, object frame [m].
RECEIVER_GRASP_OBJ = np.array([0.0, 0.0, -0.06])
PAD_HALF = (0.012, 0.004, 0.015)
#: 10–90 % rise time of a minimum-jerk ramp as a fraction of its duration.
MINJERK_10_90 = 0.5062


class ReleasePolicyLike(Protocol):
    def reset(self, tool_mass_kg: float, t0: float) -> None: ...

    def step(self, inp: ReleaseInputs) -> ReleaseCommand: ...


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


# ----------------------------------------------------------------------------- kinematics


def fk_tcp(q: Array) -> Array:
    """Tool centre point (3,) [m] for arm joints ``q`` (3,) [rad] (hinges about +y)."""
    q1, q12, q123 = q[0], q[0] + q[1], q[0] + q[1] + q[2]
    p = SHOULDER_POS + UPPER_ARM_M * np.array([-math.sin(q1), 0.0, -math.cos(q1)])
    p = p + FOREARM_M * np.array([math.cos(q12), 0.0, -math.sin(q12)])
    return p + WRIST_TO_TCP_M * np.array([math.cos(q123), 0.0, -math.sin(q123)])


def ik_tcp_level(p_tcp: Array, q_guess: Array) -> Array:
    """Joints placing the TCP at ``p_tcp`` (3,) with the gripper level (Newton, 2 unknowns)."""
    q = np.array(q_guess, dtype=float)
    w = np.asarray(p_tcp, dtype=float) - np.array([WRIST_TO_TCP_M, 0.0, 0.0]) - SHOULDER_POS
    for _ in range(20):
        q1, q12 = q[0], q[0] + q[1]
        f = np.array([
            -UPPER_ARM_M * math.sin(q1) + FOREARM_M * math.cos(q12) - w[0],
            -UPPER_ARM_M * math.cos(q1) - FOREARM_M * math.sin(q12) - w[2],
        ])
        if float(np.abs(f).max()) < 1e-10:
            break
        J = np.array([
            [-UPPER_ARM_M * math.cos(q1) - FOREARM_M * math.sin(q12), -FOREARM_M * math.sin(q12)],
            [UPPER_ARM_M * math.sin(q1) - FOREARM_M * math.cos(q12), -FOREARM_M * math.cos(q12)],
        ])
        q[:2] -= np.linalg.solve(J, f)
    q[2] = -(q[0] + q[1])
    return q


#: The handover pose: upper arm down, forearm and gripper level, TCP at (0.42, 0, 0.95).
Q_HANDOVER = np.zeros(3)
P_TCP_TRANSPORT_START = np.array([0.27, 0.0, 0.95])


# ----------------------------------------------------------------------------- scene


def _bump_geometry(cfg: BenchConfig) -> tuple[float, float, float, float]:
    """The obstacle's ``(x, z_park, z_hit, radius)`` [m]: under the tool's lower end mid-transport."""
    radius = 0.012
    p_goal = fk_tcp(Q_HANDOVER)
    x = P_TCP_TRANSPORT_START[0] + float(min_jerk(cfg.bump_at_phase)) * (p_goal[0] - P_TCP_TRANSPORT_START[0])
    z_bottom = p_goal[2] + OBJECT_TOP_ABOVE_TCP_M - 2 * OBJECT_HALF[2]
    return x, z_bottom - 0.015 - radius, z_bottom + cfg.bump_overlap_m - radius, radius


def build_bench_xml(cfg: BenchConfig, with_object: bool = True) -> str:
    """MJCF of the bench for ``cfg``."""
    a = cfg.arm
    mu = cfg.friction_mu
    ox, oy, oz = OBJECT_HALF
    px, py, pz = PAD_HALF
    open_face = 0.0425  # pad inner face from the centre line, fully open [m]
    pad_y = open_face + py
    if cfg.gripper == "force":
        pad_act = (
            f'<general name="pad_l_act" joint="pad_l" dyntype="filter" dynprm="{cfg.force_lag_s}" '
            f'gainprm="1" ctrlrange="-20 100" ctrllimited="true"/>'
            f'<general name="pad_r_act" joint="pad_r" dyntype="filter" dynprm="{cfg.force_lag_s}" '
            f'gainprm="1" ctrlrange="-20 100" ctrllimited="true"/>'
        )
    else:
        k = cfg.compliant_stiffness_n_per_m
        kv = 2 * 0.7 * math.sqrt(k * 0.03)
        pad_act = (
            f'<position name="pad_l_act" joint="pad_l" kp="{k}" kv="{kv:.4f}" ctrlrange="0 0.035" ctrllimited="true"/>'
            f'<position name="pad_r_act" joint="pad_r" kp="{k}" kv="{kv:.4f}" ctrlrange="0 0.035" ctrllimited="true"/>'
        )
    tcp_z_local = 0.0
    obj_z = fk_tcp(Q_HANDOVER)[2] + OBJECT_TOP_ABOVE_TCP_M - oz
    obj = ""
    if with_object:
        obj = f"""
    <body name="object" pos="{fk_tcp(Q_HANDOVER)[0]} 0 {obj_z}">
      <freejoint name="object_free"/>
      <geom name="object_geom" type="box" size="{ox} {oy} {oz}" mass="{cfg.tool_mass_kg}"
            friction="{mu} 0.005 0.0001" condim="4" rgba="0.9 0.5 0.1 1"/>
      <site name="receiver_grasp" pos="{RECEIVER_GRASP_OBJ[0]} {RECEIVER_GRASP_OBJ[1]} {RECEIVER_GRASP_OBJ[2]}" size="0.005"/>
    </body>"""
    bar = ""
    if cfg.scenario == "bump":
        x, z_park, _, r = _bump_geometry(cfg)
        bar = (
            f'<body name="obstacle" mocap="true" pos="{x} 0 {z_park}">'
            f'<geom name="bump_bar" type="capsule" fromto="0 -0.1 0 0 0.1 0" size="{r}" '
            f'solref="0.01 1" friction="0.4 0.005 0.0001" rgba="0.3 0.3 0.8 1"/></body>'
        )
    return f"""
<mujoco model="transfer_bench">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="{cfg.timestep_s}" integrator="implicitfast" cone="elliptic" impratio="10" gravity="0 0 {-G}"/>
  <default>
    <geom contype="1" conaffinity="1" solref="0.004 1" solimp="0.95 0.99 0.001"/>
  </default>
  <worldbody>
    <geom name="floor" type="plane" size="2 2 0.1" rgba="0.8 0.8 0.8 1"/>
    {bar}
    <body name="upper_arm" pos="{SHOULDER_POS[0]} {SHOULDER_POS[1]} {SHOULDER_POS[2]}" gravcomp="1">
      <joint name="shoulder" type="hinge" axis="0 1 0" damping="0" frictionloss="{a.frictionloss_nm[0]}" armature="{a.armature[0]}"/>
      <geom type="capsule" fromto="0 0 0 0 0 {-UPPER_ARM_M}" size="0.03" mass="2.0" contype="0" conaffinity="0"/>
      <body name="forearm" pos="0 0 {-UPPER_ARM_M}" gravcomp="1">
        <joint name="elbow" type="hinge" axis="0 1 0" frictionloss="{a.frictionloss_nm[1]}" armature="{a.armature[1]}"/>
        <geom type="capsule" fromto="0 0 0 {FOREARM_M} 0 0" size="0.025" mass="1.2" contype="0" conaffinity="0"/>
        <body name="wrist" pos="{FOREARM_M} 0 0" gravcomp="1">
          <joint name="wrist" type="hinge" axis="0 1 0" frictionloss="{a.frictionloss_nm[2]}" armature="{a.armature[2]}"/>
          <geom type="cylinder" fromto="0 0 0 0.04 0 0" size="0.02" mass="0.2" contype="0" conaffinity="0"/>
          <body name="gripper" pos="0.04 0 0" gravcomp="1">
            <site name="wrist_ft" pos="0 0 0" size="0.005"/>
            <site name="imu" pos="0.03 0 0" size="0.005"/>
            <site name="tcp" pos="{WRIST_TO_TCP_M - 0.04} 0 {tcp_z_local}" size="0.004"/>
            <geom name="palm" type="box" pos="0.03 0 0" size="0.03 0.05 0.02" mass="0.4" contype="0" conaffinity="0"/>
            <body name="pad_l" pos="{WRIST_TO_TCP_M - 0.04} {pad_y} 0" gravcomp="1">
              <joint name="pad_l" type="slide" axis="0 -1 0" range="0 0.035" damping="2"/>
              <geom name="pad_l_geom" type="box" size="{px} {py} {pz}" mass="0.03" friction="{mu} 0.005 0.0001" condim="4" rgba="0.2 0.2 0.2 1"/>
            </body>
            <body name="pad_r" pos="{WRIST_TO_TCP_M - 0.04} {-pad_y} 0" gravcomp="1">
              <joint name="pad_r" type="slide" axis="0 1 0" range="0 0.035" damping="2"/>
              <geom name="pad_r_geom" type="box" size="{px} {py} {pz}" mass="0.03" friction="{mu} 0.005 0.0001" condim="4" rgba="0.2 0.2 0.2 1"/>
            </body>
          </body>
        </body>
      </body>
    </body>
    {obj}
  </worldbody>
  <equality>
    {'<weld name="hold" body1="gripper" body2="object"/>' if with_object else ''}
  </equality>
  <actuator>
    <position name="shoulder_act" joint="shoulder" kp="{a.kp_nm_per_rad[0]}" kv="{a.kv_nms_per_rad[0]}"/>
    <position name="elbow_act" joint="elbow" kp="{a.kp_nm_per_rad[1]}" kv="{a.kv_nms_per_rad[1]}"/>
    <position name="wrist_act" joint="wrist" kp="{a.kp_nm_per_rad[2]}" kv="{a.kv_nms_per_rad[2]}"/>
    {pad_act}
  </actuator>
  <sensor>
    <force name="wrist_force" site="wrist_ft"/>
    <accelerometer name="imu_acc" site="imu"/>
  </sensor>
</mujoco>
"""


# ----------------------------------------------------------------------------- results


@dataclass(frozen=True)
class BenchHardware:
    """What the bench offers a release policy to be built on (no simulator types).

    Attributes:
        joint_error_gain_rad_per_n: ``K`` of eq 5 for the elbow, from the known-weight
            calibration (§V-B) on this bench.
        elbow_index, wrist_index: joint indices in the seam's arrays.
        wrist_lever_m: ``L_T`` of eq 2 (wrist axis to tool centre) [m].
        wrist_torque_sign: sign of the wrist torque reading under a downward load (the
            hinges turn about +y, so a load at +x drives the joint positive and the servo
            answers with a negative torque).
        grasp_model: the compliant gripper's grasp model (§V-C), or None.
        fk: forward kinematics joints (3,) -> TCP (3,) [m].
    """

    joint_error_gain_rad_per_n: float
    elbow_index: int
    wrist_index: int
    wrist_lever_m: float
    wrist_torque_sign: float
    grasp_model: CompliantGripModel | None
    fk: Callable[[Array], Array]


@dataclass(frozen=True)
class TransferTrace:
    """Time series of one trial at control rate (N samples).

    Attributes:
        t: time (N,) [s], 0 at the end of the reach.
        receiver_load_n: the receiver's measured load (noise + zero-phase filter) (N,) [N].
        receiver_load_true_n: the force the receiver's hand applies, vertical (N,) [N].
        robot_load_est_n: the policy's load estimate where it has one, else NaN (N,) [N].
        grip_cmd_n: the grip force the policy commanded (N,) [N] (NaN for position mode).
        grip_true_n: mean normal force of the two pads on the object (N,) [N].
        tool_z_m: height of the object's centre (N,) [m].
        bump: True while the object touches the bar (N,).
        guarded: True while the policy's acceleration guard holds (N,).
    """

    t: Array
    receiver_load_n: Array
    receiver_load_true_n: Array
    robot_load_est_n: Array
    grip_cmd_n: Array
    grip_true_n: Array
    tool_z_m: Array
    bump: NDArray[np.bool_]
    guarded: NDArray[np.bool_]


@dataclass(frozen=True)
class TransferResult:
    """One trial: the trace, when the policy let go (s after the reach, or None), faults seen."""

    trace: TransferTrace
    release_time_s: float | None
    weight_n: float
    faults: tuple[str, ...]
    config: dict[str, Any]


# ----------------------------------------------------------------------------- the bench


class TransferBench:
    """One seeded trial of the transfer phase.

    Use: ``bench = TransferBench(cfg, seed)``, ``hw = bench.prepare()`` (grasp,
    calibration), build a policy with ``hw``, then ``result = bench.run(policy)``.
    """

    control_dt = 0.002

    def __init__(self, config: BenchConfig, seed: int = 0) -> None:
        self.cfg = config
        self.seed = seed
        self.rng = np.random.default_rng(seed)
        r = config.receiver
        u = lambda lohi: float(self.rng.uniform(*lohi))  # noqa: E731
        self.rx = {
            "grasp_delay_s": r.late_delay_s if config.scenario == "late" else u(r.grasp_delay_s),
            "take_time_s": u(r.rise_time_s) / MINJERK_10_90,
            "weight_estimate": u(r.weight_estimate),
            "pull_speed_mps": u(r.pull_speed_mps),
            "stiffness_n_per_m": u(r.stiffness_n_per_m),
        }
        self.rx["pull_delay_s"] = u(r.pull_start) * self.rx["take_time_s"]
        self.wrist_bias = self.rng.normal(0.0, config.noise.wrist_bias_n, 3)
        self.model = mujoco.MjModel.from_xml_string(build_bench_xml(config))
        self.data = mujoco.MjData(self.model)
        m = self.model
        self._n_sub = int(round(self.control_dt / config.timestep_s))
        self._obj = m.body("object").id
        self._grip_body = m.body("gripper").id
        self._site_ft = m.site("wrist_ft").id
        self._site_imu = m.site("imu").id
        self._site_rx = m.site("receiver_grasp").id
        self._geom_obj = m.geom("object_geom").id
        self._geom_pads = (m.geom("pad_l_geom").id, m.geom("pad_r_geom").id)
        self._geom_bar = m.geom("bump_bar").id if config.scenario == "bump" else -1
        self._adr_ft = m.sensor_adr[m.sensor("wrist_force").id]
        self._adr_imu = m.sensor_adr[m.sensor("imu_acc").id]
        self._arm_qadr = [m.jnt_qposadr[m.joint(n).id] for n in ("shoulder", "elbow", "wrist")]
        self._arm_dadr = [m.jnt_dofadr[m.joint(n).id] for n in ("shoulder", "elbow", "wrist")]
        self._pad_qadr = [m.jnt_qposadr[m.joint(n).id] for n in ("pad_l", "pad_r")]
        self._eq_hold = m.equality("hold").id
        self._q_cmd = Q_HANDOVER.copy()
        self._gripper_cmd = (1.0, config.f_g0_n)
        self._receiver_on = False
        self._t_grasp = math.inf
        self._p_rx0 = np.zeros(3)
        self._R_rx0 = np.eye(3)
        self._rx_dir = np.array([0.3, 0.0, 0.95]) / np.linalg.norm([0.3, 0.0, 0.95])
        self._hw: BenchHardware | None = None
        self._grip_cmd_n = float("nan")
        self._compliant = CompliantGripConfig()

    # --- low-level helpers
    def _apply_gripper(self, close: float, force_limit_n: float | None) -> None:
        d = self.data
        if self.cfg.gripper == "force":
            # close >= 0.5 squeezes with the force limit; below opens (pads pushed apart).
            f = (force_limit_n if force_limit_n is not None else 20.0) if close >= 0.5 else -10.0
            d.ctrl[3] = d.ctrl[4] = f
            self._grip_cmd_n = f if close >= 0.5 else 0.0
        else:
            d.ctrl[3] = d.ctrl[4] = float(np.clip(close, 0.0, 1.0)) * self._compliant.max_travel_m
            self._grip_cmd_n = float("nan")

    def _receiver_force(self, t: float) -> Array:
        """The receiver hand's force on the object (3,) [N] at time ``t`` (0 before the grasp)."""
        if t < self._t_grasp:
            return np.zeros(3)
        rx, d = self.rx, self.data
        weight = self.cfg.tool_mass_kg * G
        w = float(min_jerk((t - self._t_grasp) / rx["take_time_s"])) * rx["weight_estimate"]
        s_t = t - self._t_grasp - rx["pull_delay_s"]
        v = rx["pull_speed_mps"]
        # Set point: smooth start (0.1 s ramp of speed), then constant speed, capped.
        s = 0.0 if s_t <= 0 else (v * s_t * s_t / 0.2 if s_t < 0.1 else v * (s_t - 0.05))
        s = min(s, self.cfg.receiver.pull_max_m)
        v_tgt = 0.0 if (s_t <= 0 or s >= self.cfg.receiver.pull_max_m) else (v * s_t / 0.1 if s_t < 0.1 else v)
        p_tgt = self._p_rx0 + self._rx_dir * s
        p = d.site_xpos[self._site_rx]
        vel = np.zeros(6)
        mujoco.mj_objectVelocity(self.model, d, mujoco.mjtObj.mjOBJ_SITE, self._site_rx, vel, 0)
        k = rx["stiffness_n_per_m"]
        f = np.array([0.0, 0.0, w * weight]) + k * (p_tgt - p) + self.cfg.receiver.damping_ns_per_m * (
            self._rx_dir * v_tgt - vel[3:]
        )
        return f

    def _receiver_torque(self) -> Array:
        """The receiver's wrist holds the object's orientation from the grasp (3,) [N m]."""
        d, r = self.data, self.cfg.receiver
        R = d.xmat[self._obj].reshape(3, 3)
        err = so3_log(self._R_rx0 @ R.T)
        omega = d.cvel[self._obj, :3]
        # Applied explicitly each step, so the gains are set as a natural frequency on the
        # object's own inertia (a fixed N m/rad would be unstable for slender tools).
        R_i = d.ximat[self._obj].reshape(3, 3)
        inertia_world = R_i @ np.diag(self.model.body_inertia[self._obj]) @ R_i.T
        wn, zeta = r.rot_natural_freq_rad_s, 0.8
        return inertia_world @ (wn * wn * err - 2 * zeta * wn * omega)

    def _physics_step(self, t: float) -> Array:
        d = self.data
        f = self._receiver_force(t) if self._receiver_on else np.zeros(3)
        d.xfrc_applied[self._obj, :3] = f
        tau = self._receiver_torque() if self._receiver_on else np.zeros(3)
        d.xfrc_applied[self._obj, 3:] = np.cross(d.site_xpos[self._site_rx] - d.xipos[self._obj], f) + tau
        mujoco.mj_step(self.model, d)
        return f

    def _settle(self, seconds: float, gripper_fn: Callable[[], tuple[float, float | None]] | None = None) -> None:
        for _ in range(int(round(seconds / self.control_dt))):
            if gripper_fn is not None:
                self._apply_gripper(*gripper_fn())
            for _ in range(self._n_sub):
                self._physics_step(0.0)

    # --- signals through the seam
    def _wrench(self, t: float, fault: bool) -> Wrench:
        d, n = self.data, self.cfg.noise
        R = d.site_xmat[self._site_ft].reshape(3, 3)
        # MuJoCo's force sensor reports the parent's force on the site's body; the seam
        # wants the gripper's force on the flange: the opposite.
        f = -R @ d.sensordata[self._adr_ft : self._adr_ft + 3]
        f = f + self.wrist_bias + self.rng.normal(0.0, n.wrist_force_n, 3)
        if fault:
            f = np.full(3, np.nan) if self.cfg.fault_kind == "nan" else np.array([0.0, 0.0, 300.0])
        return Wrench(t=t, force=f, torque=np.zeros(3))

    def _joint_state(self, t: float) -> JointState:
        d, n = self.data, self.cfg.noise
        q_true = d.qpos[self._arm_qadr]
        q = np.round((q_true + self.rng.normal(0.0, n.joint_noise_rad, 3)) / n.joint_quantum_rad) * n.joint_quantum_rad
        tau = d.actuator_force[:3] + self.rng.normal(0.0, n.joint_torque_nm, 3)
        return JointState(t=t, q=q, dq=d.qvel[self._arm_dadr].copy(), tau=tau, q_cmd=self._q_cmd.copy())

    def _gripper_state(self, t: float) -> GripperState:
        d, n = self.data, self.cfg.noise
        travel = float(np.mean(d.qpos[self._pad_qadr]))
        travel = round(travel / n.finger_quantum_m) * n.finger_quantum_m
        opening = self._compliant.opening_max_m - 2 * travel
        cmd = float(d.ctrl[3]) / self._compliant.max_travel_m if self.cfg.gripper == "compliant" else (
            1.0 if d.ctrl[3] > 0 else 0.0
        )
        return GripperState(t=t, opening_m=opening, command=cmd,
                            force_limit_n=float(max(d.ctrl[3], 0.0)) if self.cfg.gripper == "force" else float("nan"),
                            grip_force_n=self._pad_force())

    def _accel(self) -> Array:
        d = self.data
        R = d.site_xmat[self._site_imu].reshape(3, 3)
        a = R @ d.sensordata[self._adr_imu : self._adr_imu + 3] + np.array([0.0, 0.0, -G])
        return a + self.rng.normal(0.0, self.cfg.noise.accel_mps2, 3)

    def _pad_force(self) -> float:
        d, m = self.data, self.model
        total = 0.0
        f6 = np.zeros(6)
        for i in range(d.ncon):
            c = d.contact[i]
            g = (c.geom1, c.geom2)
            if self._geom_obj in g and (g[0] in self._geom_pads or g[1] in self._geom_pads):
                mujoco.mj_contactForce(m, d, i, f6)
                total += f6[0]
        return 0.5 * total

    def _bumping(self) -> bool:
        if self._geom_bar < 0:
            return False
        d = self.data
        for i in range(d.ncon):
            g = (d.contact[i].geom1, d.contact[i].geom2)
            if self._geom_obj in g and self._geom_bar in g:
                return True
        return False

    def _object_at_handover(self) -> bool:
        """The receiver only grasps an object that is still held out (not one on the floor)."""
        p_expected = fk_tcp(Q_HANDOVER)[2] + OBJECT_TOP_ABOVE_TCP_M - OBJECT_HALF[2]
        return abs(float(self.data.xipos[self._obj, 2]) - p_expected) < 0.05

    def _move_obstacle(self, t_since_start: float) -> None:
        cfg = self.cfg
        x, z_park, z_hit, _ = _bump_geometry(cfg)
        t_mid = cfg.bump_at_phase * cfg.transport_s
        u = (t_since_start - (t_mid - 0.5 * cfg.bump_duration_s)) / cfg.bump_duration_s
        lift = math.sin(math.pi * u) ** 2 if 0.0 <= u <= 1.0 else 0.0
        self.data.mocap_pos[0] = [x, 0.0, z_park + lift * (z_hit - z_park)]

    # --- public
    def prepare(self) -> BenchHardware:
        """Calibrate the elbow error gain (§V-B), grasp the object (§V-C or force), settle."""
        gain = self._calibrate_elbow()
        m, d = self.model, self.data
        mujoco.mj_resetData(m, d)
        q0 = Q_HANDOVER if self.cfg.scenario != "bump" else ik_tcp_level(P_TCP_TRANSPORT_START, Q_HANDOVER)
        self._q_cmd = q0.copy()
        d.qpos[self._arm_qadr] = q0
        d.ctrl[:3] = q0
        mujoco.mj_forward(m, d)
        # Put the object between the open pads (held by the weld while grasping).
        p_tcp = d.site_xpos[m.site("tcp").id].copy()
        d.qpos[m.jnt_qposadr[m.joint("object_free").id] : m.jnt_qposadr[m.joint("object_free").id] + 7] = [
            p_tcp[0], 0.0, p_tcp[2] + OBJECT_TOP_ABOVE_TCP_M - OBJECT_HALF[2], 1, 0, 0, 0]
        contact_travel = 0.0425 - OBJECT_HALF[1]
        d.qpos[self._pad_qadr] = contact_travel - 0.003
        d.eq_active[self._eq_hold] = 1
        mujoco.mj_forward(m, d)
        grasp_model: CompliantGripModel | None = None
        if self.cfg.gripper == "force":
            self._settle(0.3, lambda: (1.0, self.cfg.f_g0_n))
        else:
            proc = CompliantGraspProcedure(self._compliant, self.cfg.f_g0_n, self.control_dt)
            proc._theta_cmd = contact_travel - 0.003  # start the closing sweep just short of the object
            for _ in range(2000):
                close = proc.step(self._gripper_state(0.0))
                self._apply_gripper(close, None)
                for _ in range(self._n_sub):
                    self._physics_step(0.0)
                if proc.model is not None:
                    break
            if proc.model is None:
                raise RuntimeError("the compliant grasp procedure did not reach its grasp threshold")
            grasp_model = proc.model
            self._settle(0.1, lambda: (grasp_model.theta_o_m / self._compliant.max_travel_m, None))
        d.eq_active[self._eq_hold] = 0
        cmd = (1.0, self.cfg.f_g0_n) if grasp_model is None else (grasp_model.theta_o_m / self._compliant.max_travel_m, None)
        self._settle(0.4, lambda: cmd)
        self._gripper_cmd = cmd
        self._hw = BenchHardware(
            joint_error_gain_rad_per_n=gain, elbow_index=ELBOW, wrist_index=WRIST,
            wrist_lever_m=WRIST_TO_TCP_M, wrist_torque_sign=-1.0, grasp_model=grasp_model, fk=fk_tcp,
        )
        return self._hw

    def _calibrate_elbow(self, known_weight_n: float = 5.0) -> float:
        """003 §V-B: elbow error with nothing held and with a known 5 N weight at the TCP."""
        m = mujoco.MjModel.from_xml_string(build_bench_xml(self.cfg, with_object=False))
        d = mujoco.MjData(m)
        d.ctrl[:3] = Q_HANDOVER
        gid = m.body("gripper").id
        tcp = m.site("tcp").id
        elbow = m.jnt_qposadr[m.joint("elbow").id]
        n_ctrl = int(round(self.control_dt / self.cfg.timestep_s))

        def settle_read(load_n: float) -> float:
            errs = []
            for k in range(400):
                f = np.array([0.0, 0.0, -load_n])
                d.xfrc_applied[gid, :3] = f
                d.xfrc_applied[gid, 3:] = np.cross(d.site_xpos[tcp] - d.xipos[gid], f)
                for _ in range(n_ctrl):
                    mujoco.mj_step(m, d)
                if k >= 300:
                    q = d.qpos[elbow] + self.rng.normal(0.0, self.cfg.noise.joint_noise_rad)
                    errs.append(d.ctrl[1] - q)
            return float(np.mean(errs))

        e0 = settle_read(0.0)
        e1 = settle_read(known_weight_n)
        return calibrate_joint_error_gain(e0, e1, known_weight_n)

    def run(self, policy: ReleasePolicyLike) -> TransferResult:
        """Run the scenario with ``policy`` deciding the grip from the reach's end (bump: from the transport's start)."""
        if self._hw is None:
            self.prepare()
        cfg, d = self.cfg, self.data
        dt = self.control_dt
        t_transport = cfg.transport_s if cfg.scenario == "bump" else 0.0
        n_steps = int(round((t_transport + cfg.run_after_reach_s) / dt))
        q_start = self._q_cmd.copy()
        p_goal = fk_tcp(Q_HANDOVER)
        p_start = fk_tcp(q_start)
        t0 = -t_transport  # time 0 = end of the reach
        policy.reset(cfg.tool_mass_kg, t0)
        # Tare: the wrench averaged over 0.1 s of holding at rest before the transfer.
        samples = []
        for _ in range(50):
            self._apply_gripper(*self._gripper_cmd)
            for _ in range(self._n_sub):
                self._physics_step(t0)
            samples.append(self._wrench(t0, False).force)
        tare = Wrench(t=t0, force=np.mean(samples, axis=0), torque=np.zeros(3))
        self._t_grasp = self.rx["grasp_delay_s"]
        cols = {k: np.empty(n_steps) for k in ("t", "rx", "est", "gcmd", "gtrue", "z")}
        bump = np.zeros(n_steps, dtype=bool)
        guarded = np.zeros(n_steps, dtype=bool)
        faults: list[str] = []
        release_t: float | None = None
        t_fault = cfg.fault_at_s
        for k in range(n_steps):
            t = t0 + k * dt
            if t < 0.0:
                s = float(min_jerk((t - t0) / t_transport))
                self._q_cmd = ik_tcp_level(p_start + s * (p_goal - p_start), self._q_cmd)
            else:
                self._q_cmd = Q_HANDOVER.copy()
            if cfg.scenario == "bump":
                self._move_obstacle(t - t0)
            if not self._receiver_on and t >= self._t_grasp and self._object_at_handover():
                self._receiver_on = True
                self._p_rx0 = d.site_xpos[self._site_rx].copy()
                self._R_rx0 = d.xmat[self._obj].reshape(3, 3).copy()
            fault = t_fault is not None and t >= t_fault
            inp = ReleaseInputs(
                t=t, wrench=self._wrench(t, fault), wrench_tare=tare, joint=self._joint_state(t),
                gripper=self._gripper_state(t), near_goal=t >= 0.0, tcp_accel_world=self._accel(),
            )
            cmd = policy.step(inp)
            if cmd.fault is not None and (not faults or faults[-1] != cmd.fault):
                faults.append(cmd.fault)
            if cmd.released and release_t is None:
                release_t = t
            self._apply_gripper(cmd.close, cmd.force_limit_n)
            d.ctrl[:3] = self._q_cmd
            f_rx = np.zeros(3)
            for _ in range(self._n_sub):
                f_rx = self._physics_step(t)
            cols["t"][k] = t
            cols["rx"][k] = f_rx[2]
            load = getattr(policy, "load_n", float("nan"))
            cols["est"][k] = load
            cols["gcmd"][k] = getattr(policy, "grip_n", self._grip_cmd_n)
            cols["gtrue"][k] = self._pad_force()
            cols["z"][k] = d.xipos[self._obj, 2]
            bump[k] = self._bumping()
            guarded[k] = bool(getattr(policy, "guarded", False))
        n = cfg.noise
        meas = cols["rx"] + self.rng.normal(0.0, n.receiver_force_n, n_steps)
        sos = butter(2, n.receiver_filter_hz, btype="low", fs=1.0 / dt, output="sos")
        meas = sosfiltfilt(sos, meas)
        trace = TransferTrace(
            t=cols["t"], receiver_load_n=meas, receiver_load_true_n=cols["rx"], robot_load_est_n=cols["est"],
            grip_cmd_n=cols["gcmd"], grip_true_n=cols["gtrue"], tool_z_m=cols["z"], bump=bump, guarded=guarded,
        )
        conf = asdict(cfg)
        conf["receiver_drawn"] = dict(self.rx)
        conf["seed"] = self.seed
        return TransferResult(trace=trace, release_time_s=release_t, weight_n=cfg.tool_mass_kg * G,
                              faults=tuple(faults), config=conf)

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

The bench's parts: its configuration (:mod:`~robot_handover.sim.bench_config`), its
geometry and kinematics (:mod:`~robot_handover.sim.bench_geometry`), its MJCF scene
(:mod:`~robot_handover.sim.bench_scene`) and what a trial gives
(:mod:`~robot_handover.sim.bench_results`); their names are importable from here too.
"""

from __future__ import annotations

import math
from dataclasses import asdict
from typing import Callable, Protocol

import mujoco
import numpy as np
from numpy.typing import NDArray
from scipy.signal import butter, sosfiltfilt

from robot_handover.control.grip_actuation import CompliantGraspProcedure, CompliantGripConfig, CompliantGripModel
from robot_handover.control.load_estimation import G, calibrate_joint_error_gain
from robot_handover.control.release import ReleaseCommand, ReleaseInputs
from robot_handover.geometry.transforms import min_jerk, so3_log
from robot_handover.signals import GripperState, JointState, Wrench
# The bench's parts (their names importable from here too).
from robot_handover.sim.bench_config import ArmConfig, BenchConfig, ReceiverConfig, SensorNoise
from robot_handover.sim.bench_geometry import (ELBOW, FOREARM_M, OBJECT_HALF, OBJECT_TOP_ABOVE_TCP_M,
                                              P_TCP_TRANSPORT_START, PAD_HALF, Q_HANDOVER, RECEIVER_GRASP_OBJ,
                                              SHOULDER, SHOULDER_POS, UPPER_ARM_M, WRIST, WRIST_TO_TCP_M, fk_tcp,
                                              ik_tcp_level)
from robot_handover.sim.bench_results import BenchHardware, TransferResult, TransferTrace
from robot_handover.sim.bench_scene import build_bench_xml, bump_geometry

Array = NDArray[np.float64]
#: 10–90 % rise time of a minimum-jerk ramp as a fraction of its duration.
MINJERK_10_90 = 0.5062


class ReleasePolicyLike(Protocol):
    def reset(self, tool_mass_kg: float, t0: float) -> None: ...

    def step(self, inp: ReleaseInputs) -> ReleaseCommand: ...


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
        x, z_park, z_hit, _ = bump_geometry(cfg)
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
        cfg = self.cfg
        dt = self.control_dt
        t_transport = cfg.transport_s if cfg.scenario == "bump" else 0.0
        n_steps = int(round((t_transport + cfg.run_after_reach_s) / dt))
        q_start = self._q_cmd.copy()
        p_goal = fk_tcp(Q_HANDOVER)
        p_start = fk_tcp(q_start)
        t0 = -t_transport  # time 0 = end of the reach
        policy.reset(cfg.tool_mass_kg, t0)
        tare = self._tare(t0)
        self._t_grasp = self.rx["grasp_delay_s"]
        log = _TrialLog(n_steps)
        for k in range(n_steps):
            t = t0 + k * dt
            self._advance_scene(t, t0, t_transport, p_start, p_goal)
            cmd = policy.step(self._release_inputs(t, tare))
            log.note_command(t, cmd)
            f_rx = self._actuate(t, cmd)
            self._sample(log, k, t, f_rx, policy)
        return self._result(log)

    def _tare(self, t0: float) -> Wrench:
        """Tare: the wrench averaged over 0.1 s of holding at rest before the transfer."""
        samples = []
        for _ in range(50):
            self._apply_gripper(*self._gripper_cmd)
            for _ in range(self._n_sub):
                self._physics_step(t0)
            samples.append(self._wrench(t0, False).force)
        return Wrench(t=t0, force=np.mean(samples, axis=0), torque=np.zeros(3))

    def _advance_scene(self, t: float, t0: float, t_transport: float, p_start: Array, p_goal: Array) -> None:
        """The arm's target at ``t`` [s] (the transport's level line from ``p_start`` to
        ``p_goal`` (3,) [m] before the reach's end, the handover pose after), the bump's
        obstacle, and the receiver's grasp once it is due and the object still held out."""
        cfg, d = self.cfg, self.data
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

    def _release_inputs(self, t: float, tare: Wrench) -> ReleaseInputs:
        """What the release policy reads at ``t`` [s] through the seam (the wrist force
        faulty from ``fault_at_s`` on)."""
        t_fault = self.cfg.fault_at_s
        fault = t_fault is not None and t >= t_fault
        return ReleaseInputs(
            t=t, wrench=self._wrench(t, fault), wrench_tare=tare, joint=self._joint_state(t),
            gripper=self._gripper_state(t), near_goal=t >= 0.0, tcp_accel_world=self._accel(),
        )

    def _actuate(self, t: float, cmd: ReleaseCommand) -> Array:
        """Apply the policy's grip and the arm's target, step the physics one control
        period at ``t`` [s]; returns the receiver's force (3,) [N] of the last physics step."""
        self._apply_gripper(cmd.close, cmd.force_limit_n)
        self.data.ctrl[:3] = self._q_cmd
        f_rx = np.zeros(3)
        for _ in range(self._n_sub):
            f_rx = self._physics_step(t)
        return f_rx

    def _sample(self, log: _TrialLog, k: int, t: float, f_rx: Array, policy: ReleasePolicyLike) -> None:
        """Tick ``k``'s sample at ``t`` [s]: the receiver's vertical force from ``f_rx`` (3,)
        [N], the policy's load estimate and grip command, the pads' grip, the object's
        height, the bump contact and the policy's guard."""
        d, cols = self.data, log.cols
        cols["t"][k] = t
        cols["rx"][k] = f_rx[2]
        load = getattr(policy, "load_n", float("nan"))
        cols["est"][k] = load
        cols["gcmd"][k] = getattr(policy, "grip_n", self._grip_cmd_n)
        cols["gtrue"][k] = self._pad_force()
        cols["z"][k] = d.xipos[self._obj, 2]
        log.bump[k] = self._bumping()
        log.guarded[k] = bool(getattr(policy, "guarded", False))

    def _result(self, log: _TrialLog) -> TransferResult:
        """The trial's result: the receiver's load as its sensor measures it (noise, then a
        zero-phase low-pass), the trace, and the resolved configuration with the draws."""
        cfg, cols = self.cfg, log.cols
        n_steps = len(cols["t"])
        n = cfg.noise
        meas = cols["rx"] + self.rng.normal(0.0, n.receiver_force_n, n_steps)
        sos = butter(2, n.receiver_filter_hz, btype="low", fs=1.0 / self.control_dt, output="sos")
        meas = sosfiltfilt(sos, meas)
        trace = TransferTrace(
            t=cols["t"], receiver_load_n=meas, receiver_load_true_n=cols["rx"], robot_load_est_n=cols["est"],
            grip_cmd_n=cols["gcmd"], grip_true_n=cols["gtrue"], tool_z_m=cols["z"], bump=log.bump, guarded=log.guarded,
        )
        conf = asdict(cfg)
        conf["receiver_drawn"] = dict(self.rx)
        conf["seed"] = self.seed
        return TransferResult(trace=trace, release_time_s=log.release_t, weight_n=cfg.tool_mass_kg * G,
                              faults=tuple(log.faults), config=conf)


class _TrialLog:
    """One trial's samples at control rate (N of them), the faults the policy reported (each
    change once) and when it let go (None: it did not)."""

    def __init__(self, n_steps: int) -> None:
        self.cols = {k: np.empty(n_steps) for k in ("t", "rx", "est", "gcmd", "gtrue", "z")}
        self.bump = np.zeros(n_steps, dtype=bool)
        self.guarded = np.zeros(n_steps, dtype=bool)
        self.faults: list[str] = []
        self.release_t: float | None = None

    def note_command(self, t: float, cmd: ReleaseCommand) -> None:
        """Keep a newly reported fault and the first release, at ``t`` [s]."""
        if cmd.fault is not None and (not self.faults or self.faults[-1] != cmd.fault):
            self.faults.append(cmd.fault)
        if cmd.released and self.release_t is None:
            self.release_t = t

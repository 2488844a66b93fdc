"""The running tool-use cell: physics, joint position control of the arm, the gripper,
the tool weld, and what the cell can observe (paper 004 §III-A, §III-D).

It implements :class:`~robot_handover.robot.tool_use.ToolUseWorld` (the
:class:`~robot_handover.robot.interface.RobotCell` interface and the tool-use extension);
paper 004's executor (:mod:`robot_handover.episode.tool_use`) drives it through that.
The arm is position-controlled in joint space (§III-D: "The robot motion was by
position control in joint space"): every 2 ms (one :meth:`ToolUseCell.step`) the
Menagerie servos get the commanded joint positions plus a velocity feed-forward
``ctrl = q + (kv/kp) dq_des`` (without it the PD servos lag a moving target by
kv/kp = 0.2 s), as the handover cell does.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import mujoco
import numpy as np
from numpy.typing import NDArray

from robot_handover.geometry.transforms import R_to_quat, make_T
from robot_handover.robot.description import (
    ARM_ACTUATORS,
    ARM_JOINTS,
    DQ_MAX,
    FORCE_SENSOR,
    FT_SITE,
    GRIPPER_ACTUATOR,
    GRIPPER_PREFIX,
    PAD_GEOMS,
    Q_HOME,
    RobotMount,
    TORQUE_SENSOR,
    kinematic_model,
    tcp_site_name,
)
from robot_handover.signals import CameraIntrinsics, GripperState, HandObservation, JointState, KinematicModel, RGBDFrame, Wrench
from robot_handover.sim.cell import PAD_GAP_CLOSED_M
from robot_handover.sim.depth_model import DepthNoiseConfig, apply_depth_model
from robot_handover.sim.servo import feedforward_ctrl, servo_lag_s
from robot_handover.sim.tool_use.scene import (
    CANDIDATE_PREFIX,
    CAMERA,
    OBJECT_BODY,
    RGBD_CAMERA,
    Channel,
    ObjectSpec,
    ToolUseSceneConfig,
    build_tool_use_spec,
)
from robot_handover.sim.tool_use.tools import ProceduralTool

Array = NDArray[np.float64]


@dataclass(frozen=True)
class CellRunConfig:
    """Run-time settings of the cell.

    Attributes:
        settle_s: time the scene settles before anything moves [s].
        record_every_s: period of the object-path record [s].
        video_fps: frame rate of a recorded video [Hz].
        video_size: (width, height) of a video frame [px].
        depth_noise: the RGB-D camera's depth model (:mod:`robot_handover.sim.depth_model`).
        camera_seed: seed of the depth noise; the k-th frame of a cell uses ``camera_seed + k``.
    """

    settle_s: float = 0.3
    record_every_s: float = 0.02
    video_fps: float = 25.0
    video_size: tuple[int, int] = (640, 480)
    depth_noise: DepthNoiseConfig = field(default_factory=DepthNoiseConfig)
    camera_seed: int = 0


class ToolUseCell:
    """The simulated cell of one trial (a :class:`~robot_handover.robot.tool_use.ToolUseWorld`).
    One :meth:`step` = one control period (the physics step, 2 ms).

    Args:
        candidates: the presented objects and their poses (4, 4) in the world.
        p_obj_xy, p_goal_xy: the object's start and the goal on the table (2,) [m].
        channel: Task B's boxes, or None.
        obj: the object.
        scene: scene settings; run: run-time settings.
        record_video: keep rendered frames in ``frames``.
    """

    def __init__(
        self,
        candidates: list[tuple[ProceduralTool, Array]],
        p_obj_xy: Array,
        p_goal_xy: Array,
        channel: Channel | None = None,
        obj: ObjectSpec = ObjectSpec(),
        scene: ToolUseSceneConfig = ToolUseSceneConfig(),
        run: CellRunConfig = CellRunConfig(),
        record_video: bool = False,
    ) -> None:
        spec = build_tool_use_spec(candidates, obj, channel, (float(p_goal_xy[0]), float(p_goal_xy[1])), scene)
        for i in range(len(candidates)):
            w = spec.add_equality(name=f"grip{i}", type=mujoco.mjtEq.mjEQ_WELD, objtype=mujoco.mjtObj.mjOBJ_BODY,
                                  name1=GRIPPER_PREFIX + "base", name2=f"{CANDIDATE_PREFIX}{i}")
            w.active = False
            # A stiff weld (time constant 2 control periods, the least MuJoCo keeps stable):
            # the default 20 ms lets a pushed tool give by a centimetre in the hand.
            w.solref = [2 * scene.timestep_s, 1.0]
            w.solimp = [0.99, 0.999, 0.001, 0.5, 2.0]
        self.model = spec.compile()
        self.data = mujoco.MjData(self.model)
        self.obj, self.channel, self.run_config, self.scene_config = obj, channel, run, scene
        self._n_camera_frames = 0
        self.candidates = candidates
        self.p_goal_xy = np.asarray(p_goal_xy, float)
        m, d = self.model, self.data
        self._arm_q = np.array([m.jnt_qposadr[m.joint(j).id] for j in ARM_JOINTS])
        self._arm_v = np.array([m.jnt_dofadr[m.joint(j).id] for j in ARM_JOINTS])
        self._arm_act = np.array([m.actuator(a).id for a in ARM_ACTUATORS])
        self._grip_act = m.actuator(GRIPPER_ACTUATOR).id
        self._kv_over_kp = servo_lag_s(m, self._arm_act)
        self._obj_body = m.body(OBJECT_BODY).id
        self._obj_q = m.jnt_qposadr[m.body(OBJECT_BODY).jntadr[0]]
        self._tcp = m.site(tcp_site_name()).id
        self._grip_base = m.body(GRIPPER_PREFIX + "base").id
        self._cand = [m.body(f"{CANDIDATE_PREFIX}{i}").id for i in range(len(candidates))]
        self._welds = [m.equality(f"grip{i}").id for i in range(len(candidates))]
        d.qpos[self._arm_q] = Q_HOME
        d.ctrl[self._arm_act] = Q_HOME
        self._q_cmd = Q_HOME.copy()
        self._grip_cmd = 0.0
        self._pads = np.array([m.geom(g).id for g in PAD_GEOMS])
        self._ft_site = m.site(GRIPPER_PREFIX + FT_SITE).id
        self._force_adr = m.sensor_adr[m.sensor(FORCE_SENSOR).id]
        self._torque_adr = m.sensor_adr[m.sensor(TORQUE_SENSOR).id]
        self.control_dt = float(m.opt.timestep)
        self._kin: KinematicModel | None = None
        self._camera: mujoco.Renderer | None = None
        d.qpos[self._obj_q : self._obj_q + 3] = [p_obj_xy[0], p_obj_xy[1], obj.height_m / 2]
        mujoco.mj_forward(m, d)
        self.object_path: list[Array] = [self.p_world_object()[:2].copy()]
        self.frames: list[NDArray[np.uint8]] = []
        self._record_video = record_video
        self._renderer: mujoco.Renderer | None = None
        self._next_record = 0.0
        self._next_frame = 0.0
        self._settle(run.settle_s)
        self.p_obj_start = self.p_world_object().copy()

    # -- observation (the task's world, ToolUseScene; the measured TCP) -----------------
    def time(self) -> float:
        return float(self.data.time)

    def q(self) -> Array:
        """Measured arm joint positions (6,) [rad]."""
        return self.data.qpos[self._arm_q].copy()

    def p_world_object(self) -> Array:
        """The object's centre (3,) [m] (ground truth; the paper's camera localises it)."""
        return self.data.xpos[self._obj_body].copy()

    def T_world_tcp(self) -> Array:
        """The gripper's tool centre point site (4, 4) in the world."""
        return make_T(self.data.site_xmat[self._tcp].reshape(3, 3), self.data.site_xpos[self._tcp])

    def T_world_candidate(self, i: int) -> Array:
        """Pose (4, 4) of candidate ``i``'s frame in the world (ground truth)."""
        return make_T(self.data.xmat[self._cand[i]].reshape(3, 3), self.data.xpos[self._cand[i]])

    def candidate_at(self, p_world: Array, tol_m: float = 0.03) -> int | None:
        """The presented candidate whose body passes nearest ``p_world`` (3,) [m], when within
        ``tol_m`` of it (the tracker's identity of what the camera saw there), else None."""
        p = np.asarray(p_world, float)
        best, best_d = None, tol_m
        for i, (tool, _) in enumerate(self.candidates):
            T = self.T_world_candidate(i)
            q = T[:3, :3].T @ (p - T[:3, 3])
            d = min(float(np.linalg.norm(np.maximum(np.abs(q - np.asarray(b.center)) - np.asarray(b.half), 0.0)))
                    for b in tool.boxes)
            if d <= best_d:
                best, best_d = i, d
        return best

    def object_moved_m(self) -> float:
        """Horizontal distance the object moved since the scene settled [m]."""
        return float(np.linalg.norm(self.p_world_object()[:2] - self.p_obj_start[:2]))

    def object_goal_distance_m(self) -> float:
        """Horizontal distance of the object's centre from the goal [m]."""
        return float(np.linalg.norm(self.p_world_object()[:2] - self.p_goal_xy))

    def robot_contacts(self, geom_prefix: str) -> int:
        """Active contacts between robot geoms and world geoms named ``geom_prefix*``."""
        m, d, n = self.model, self.data, 0
        robot_root = m.body(GRIPPER_PREFIX + "base").rootid
        for c in d.contact[: d.ncon]:
            for a, b in ((c.geom1, c.geom2), (c.geom2, c.geom1)):
                nm = m.geom(b).name
                if nm.startswith(geom_prefix) and m.body_rootid[m.geom_bodyid[a]] == robot_root and m.geom_bodyid[a] != 0:
                    n += 1
        return n

    def hand_face_offset_m(self, push_dir: Array, lateral_m: float, z_rel_range_m: tuple[float, float], band_half_m: float) -> float:
        """The robot's pusher face along ``push_dir`` (3,) from the TCP, on its collision geoms [m].

        Rays run back along ``-push_dir`` toward the hand from a grid of points across the
        band where the object will be (``band_half_m`` either side of the object's line,
        which lies ``-lateral_m`` to the left of the TCP) and over the object's height
        (``z_rel_range_m`` relative to the TCP); the face is the most protruding hit.
        """
        n = np.asarray(push_dir, float)
        left = np.array([-n[1], n[0], 0.0])
        p_tcp = self.T_world_tcp()[:3, 3]
        group = np.zeros(6, dtype=np.uint8)
        group[3] = 1  # the robot's collision geoms
        gid = np.zeros(1, dtype=np.int32)
        reach = 0.3
        best = -np.inf
        for s in np.linspace(-0.8, 0.8, 9) * band_half_m:
            for dz in np.linspace(z_rel_range_m[0], z_rel_range_m[1], 15):
                o = p_tcp - left * lateral_m + left * s + np.array([0.0, 0.0, dz]) + n * reach
                dist = mujoco.mj_ray(self.model, self.data, o, -n, group, 0, -1, gid)
                if dist >= 0:
                    best = max(best, reach - dist)
        if not np.isfinite(best):
            raise ValueError(f"no robot geometry behind push direction {n} within {reach} m of the TCP")
        return float(best)

    # -- the robot interface (RobotCell) ------------------------------------------------
    def joint_state(self) -> JointState:
        """Measured arm joints (positions [rad], velocities [rad/s], actuator torques [N m])
        and the last position command (6,) [rad]."""
        d = self.data
        return JointState(self.time(), d.qpos[self._arm_q], d.qvel[self._arm_v], d.actuator_force[self._arm_act],
                          self._q_cmd.copy())

    def command_joint_setpoint(self, q_target: Array, dq_target: Array) -> None:
        """Joint positions (6,) [rad] and the trajectory's velocity (6,) [rad/s] at them for
        the next control period (servo target ``q + (kv/kp) dq``, :mod:`robot_handover.sim.servo`)."""
        self._q_cmd = np.asarray(q_target, float)
        self.data.ctrl[self._arm_act] = feedforward_ctrl(q_target, dq_target, self._kv_over_kp)

    def command_joints(self, q_target: Array) -> None:
        """Joint position targets (6,) [rad]; the velocity fed forward is that of consecutive
        commands (as in the handover cell)."""
        q = np.asarray(q_target, dtype=float)
        if q.shape != (6,) or not np.all(np.isfinite(q)):
            raise ValueError(f"joint targets must be 6 finite values [rad], got {q!r}")
        self.command_joint_setpoint(q, np.clip((q - self._q_cmd) / self.control_dt, -DQ_MAX, DQ_MAX))

    def command_gripper(self, close: float, force_limit_n: float | None = None) -> None:
        """Command the 2F-85 (0 open, 1 closed). It squeezes with its full force (paper 004
        assumes force closure): a force limit is refused."""
        if force_limit_n is not None:
            raise ValueError(f"the tool-use cell's gripper has no force limit, got {force_limit_n} N")
        self._grip_cmd = float(np.clip(close, 0.0, 1.0))
        self.data.ctrl[self._grip_act] = 255.0 * self._grip_cmd

    def gripper_state(self) -> GripperState:
        """Pad gap [m] (as the handover cell measures it) and the last command; this cell
        models neither a pad force limit nor a squeeze-force estimate (both NaN)."""
        d = self.data
        y_tcp = d.site_xmat[self._tcp].reshape(3, 3)[:, 1]
        gap = abs(float(np.dot(d.geom_xpos[self._pads[0]] - d.geom_xpos[self._pads[2]], y_tcp)))
        return GripperState(self.time(), max(0.0, gap - PAD_GAP_CLOSED_M), self._grip_cmd, float("nan"), float("nan"))

    def wrist_wrench(self) -> Wrench:
        """What the gripper side exerts on the flange (MuJoCo's wrist sensor), world frame."""
        d = self.data
        R = d.site_xmat[self._ft_site].reshape(3, 3)
        f = -R @ d.sensordata[self._force_adr:self._force_adr + 3]
        tq = -R @ d.sensordata[self._torque_adr:self._torque_adr + 3]
        return Wrench(self.time(), f, tq)

    def camera_frame(self) -> RGBDFrame:
        """One frame of the robot's RGB-D camera over the table (``ToolUseSceneConfig.rgbd_*``)
        with the depth model of ``CellRunConfig.depth_noise`` (seeded per frame); 0 where
        the depth is missing."""
        w, h = self.scene_config.rgbd_size_px
        if self._camera is None:
            self._camera = mujoco.Renderer(self.model, height=h, width=w)
        r = self._camera
        r.update_scene(self.data, camera=RGBD_CAMERA)
        rgb = r.render().copy()
        r.enable_depth_rendering()
        r.update_scene(self.data, camera=RGBD_CAMERA)
        depth = r.render().astype(float).copy()
        r.disable_depth_rendering()
        cam = self.model.camera(RGBD_CAMERA)
        fy = 0.5 * h / np.tan(np.deg2rad(float(self.model.cam_fovy[cam.id])) / 2)
        K = CameraIntrinsics(fy, fy, (w - 1) / 2, (h - 1) / 2, w, h)
        T = make_T(self.data.cam_xmat[cam.id].reshape(3, 3) @ np.diag([1.0, -1.0, -1.0]), self.data.cam_xpos[cam.id])
        depth[depth >= 0.99 * self.model.stat.extent * self.model.vis.map.zfar] = 0.0
        seed = self.run_config.camera_seed + self._n_camera_frames
        self._n_camera_frames += 1
        return RGBDFrame(self.time(), rgb, apply_depth_model(depth, K, self.run_config.depth_noise, seed=seed), K, T)

    def receiver_hand(self) -> HandObservation:
        """No receiver in the tool-use cell: never tracked."""
        return HandObservation(self.time(), np.full((21, 3), np.nan), False)

    def kinematics(self) -> KinematicModel:
        """The robot alone at this cell's mount (base at the world origin on the table top)."""
        if self._kin is None:
            self._kin = kinematic_model(RobotMount((0.0, 0.0, 0.0), -np.pi / 2))
        return self._kin

    def step(self) -> None:
        """One control period (one physics step of 2 ms) under the last commands; records
        the object's path and, when asked, a video frame."""
        d = self.data
        mujoco.mj_step(self.model, d)
        if d.time >= self._next_record:
            self.object_path.append(self.p_world_object()[:2].copy())
            self._next_record = d.time + self.run_config.record_every_s
        if self._record_video and d.time >= self._next_frame:
            self._frame()
            self._next_frame = d.time + 1.0 / self.run_config.video_fps

    # -- the tool-use extension (ToolUseRobot) -------------------------------------------
    def weld_candidate(self, i: int) -> None:
        """Hold candidate ``i`` rigidly at its current pose in the gripper (force closure, §III-H)."""
        m, d = self.model, self.data
        T_g = make_T(d.xmat[self._grip_base].reshape(3, 3), d.xpos[self._grip_base])
        T_rel = np.linalg.inv(T_g) @ self.T_world_candidate(i)
        w = self._welds[i]
        m.eq_data[w, 0:3] = 0.0
        m.eq_data[w, 3:6] = T_rel[:3, 3]
        m.eq_data[w, 6:10] = R_to_quat(T_rel[:3, :3])
        m.eq_data[w, 10] = 1.0
        d.eq_active[w] = 1

    # -- internals ------------------------------------------------------------------
    def _settle(self, duration_s: float) -> None:
        """Keep the arm at its command for ``duration_s`` [s] (the scene settling)."""
        q_cmd = self._q_cmd.copy()
        for _ in range(max(int(round(duration_s / self.control_dt)), 1)):
            self.command_joint_setpoint(q_cmd, np.zeros(6))
            self.step()

    def _frame(self) -> None:
        w, h = self.run_config.video_size
        if self._renderer is None:
            self._renderer = mujoco.Renderer(self.model, height=h, width=w)
        self._renderer.update_scene(self.data, camera=CAMERA)
        self.frames.append(self._renderer.render().copy())

    def close(self) -> None:
        for r in (self._renderer, self._camera):
            if r is not None:
                r.close()
        self._renderer = self._camera = None

"""The simulated robot cell: a MuJoCo world implementing :class:`RobotCell`.

Besides the robot interface, the cell exposes ground truth for evaluation
(``truth_*`` methods: tool pose, receiver load, contacts) that a real robot does
not have; episodes only use it through the ground-truth tool locator.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import mujoco
import numpy as np
from numpy.typing import NDArray

from robot_handover.geometry import R_from_axis_angle, R_to_quat, make_T, min_jerk, quat_to_R
from robot_handover.robot import description as rd
from robot_handover.signals import (
    CameraIntrinsics,
    GripperState,
    HandObservation,
    JointState,
    KinematicModel,
    RGBDFrame,
    Wrench,
)
from robot_handover.sim import receiver as rx
from robot_handover.sim.knock import Knock, KnockConfig
from robot_handover.sim.person import proxy_grasp as pg
from robot_handover.sim.person.giver_view import giver_geom_ids, giver_points
from robot_handover.sim.person.handover_place import expected_handover_place
from robot_handover.sim.scene import (
    HAND_BODY,
    HAND_WELD,
    RECEIVER_CHEST_ABOVE_TABLE_M,
    SCENE_CAMERA,
    TOOL_BODY,
    VIDEO_CAMERA,
    SceneConfig,
    build_scene_spec,
)
from robot_handover.sim.wrist_sensor import integrated_wrench
from robot_handover.tools.model import ToolModel
from robot_handover.tools.view import adjusted_tool_view

Array = NDArray[np.float64]
G = 9.81
#: Distance between the two distal pad box centres along the closing axis when the pads
#: touch (measured in this model by closing on nothing) [m].
PAD_GAP_CLOSED_M = 0.0084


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
            tendon actuator force [N/N] (measured in this model, see tests).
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
    pad_force_per_actuator_n: float = 5.0
    extra: dict = field(default_factory=dict)
    #: The receiver's hand: "proxy" (the mocap palm, :class:`SimCell`) or "physical" (the
    #: person's articulated hand holding by contact, ``sim.person_cell``); see :func:`make_cell`.
    hand: str = "proxy"
    knock: KnockConfig = KnockConfig()
    #: The physical person asks for the tool with 001's open palm and holds the hand out
    #: (``sim.person.behaviour``); off, it rests open and waits for the tool to come.
    person_asks: bool = False


#: The receiver hands :func:`make_cell` builds.
HANDS = ("proxy", "physical")
#: The robot's body the receiver measures the handover place from: its arm's shoulder.
GIVER_BODY = "shoulder_link"


@dataclass(frozen=True)
class ReceiverGraspMoment:
    """The scene when the receiver's hand closes on the handle: time ``t_s`` [s], the tool's
    pose (4, 4), the receiver's palm pose (4, 4) (its palm centre and frame, x toward the
    finger tips, z the palm normal) and every geom's pose, ``geom_xpos`` (ngeom, 3) [m] and
    ``geom_xmat`` (ngeom, 9), world frame."""

    t_s: float
    T_world_tool: Array
    T_world_palm: Array
    geom_xpos: Array
    geom_xmat: Array


def make_cell(tool: ToolModel, config: CellConfig = CellConfig(), behaviour=None, seed: int = 0) -> "SimCell":
    """The cell for ``config.hand``: :class:`SimCell` with the proxy hand, or
    ``sim.person_cell.PhysicalHandCell`` (``behaviour`` then names the person's profile)."""
    if config.hand == "physical":
        from robot_handover.sim.person_cell import PhysicalHandCell

        return PhysicalHandCell(tool, config, behaviour, seed)
    if config.hand != "proxy":
        raise ValueError(f"unknown receiver hand {config.hand!r}; valid: {HANDS}")
    return SimCell(tool, config, behaviour, seed)


class SimCell:
    """The MuJoCo handover cell. One :meth:`step` = one control period (2 ms)."""

    def __init__(self, tool: ToolModel, config: CellConfig = CellConfig(),
                 behaviour: rx.ReceiverBehaviour | None = None, seed: int = 0) -> None:
        self.tool = tool
        self.config = config
        self.behaviour = behaviour if behaviour is not None else rx.ReachGraspPull()
        self.spec = self._scene_spec(tool, config)
        self.model = self.spec.compile()
        self.data = mujoco.MjData(self.model)
        self.control_dt = config.scene.timestep_s
        self.handle = pg.ProxyHandle.of(tool)
        self._R_view_tool = adjusted_tool_view(tool)[1][:3, :3].T
        m = self.model
        self._arm_q = np.array([m.jnt_qposadr[m.joint(j).id] for j in rd.ARM_JOINTS])
        self._arm_v = np.array([m.jnt_dofadr[m.joint(j).id] for j in rd.ARM_JOINTS])
        self._arm_act = np.array([m.actuator(a).id for a in rd.ARM_ACTUATORS])
        self._grip_act = m.actuator(rd.GRIPPER_ACTUATOR).id
        self._kv_over_kp = m.actuator_biasprm[self._arm_act, 2] / m.actuator_biasprm[self._arm_act, 1]
        self._tool_body = m.body(TOOL_BODY).id
        self._tool_q = m.jnt_qposadr[m.joint("tool_free").id]
        self._hand_mocap = m.body_mocapid[m.body(HAND_BODY).id]
        self._seg_mocap = {n: m.body_mocapid[m.body(f"receiver/{n}").id] for n in rx.segment_lengths()}
        self._weld = m.equality(HAND_WELD).id
        self._force_adr = m.sensor_adr[m.sensor(rd.FORCE_SENSOR).id]
        self._torque_adr = m.sensor_adr[m.sensor(rd.TORQUE_SENSOR).id]
        self._ft_site = m.site(rd.GRIPPER_PREFIX + rd.FT_SITE).id
        self._ft_body = int(m.site_bodyid[self._ft_site])
        self._wrench_integrated: tuple[Array, Array] | None = None
        self._tcp_site = m.site(rd.tcp_site_name()).id
        self._wrist_body = m.body("wrist_3_link").id
        self._pad_geoms = np.array([m.geom(g).id for g in rd.PAD_GEOMS])
        robot_root = m.body("base").id
        self._robot_bodies = {b for b in range(m.nbody) if self._is_descendant(b, robot_root)}
        self._hand_bodies = {m.body(HAND_BODY).id} | {m.body(f"receiver/{n}").id for n in rx.segment_lengths()}
        self._hand_bodies |= {m.body("receiver/torso").id}
        self._robot_geoms = np.array([g for g in range(m.ngeom)
                                      if m.geom_bodyid[g] in self._robot_bodies and m.geom_contype[g] & 1])
        self._hand_geoms = np.array([g for g in range(m.ngeom) if m.geom_bodyid[g] in self._hand_bodies])
        self._giver_geoms = giver_geom_ids(m)
        self._tool_geoms = {g for g in range(m.ngeom) if m.geom_bodyid[g] == self._tool_body}
        # Pad geom ids as sets, built once (truth_robot_holding and truth_grip_force_n run several times a tick).
        self._left_pads, self._right_pads = set(self._pad_geoms[:2].tolist()), set(self._pad_geoms[2:].tolist())
        self._pads = self._left_pads | self._right_pads
        self._grip_force_limit = float(m.actuator_forcerange[self._grip_act, 1]) * config.pad_force_per_actuator_n
        self._grip_cmd = 0.0
        self._q_cmd = rd.Q_HOME.copy()
        self._renderers: dict[tuple[int, int], mujoco.Renderer] = {}
        self._kin: KinematicModel | None = None
        self.reset(seed)

    # ------------------------------------------------------------------ set-up
    def _scene_spec(self, tool: ToolModel, config: CellConfig) -> mujoco.MjSpec:
        """The cell's MuJoCo spec (a cell with another receiver hand adds it here)."""
        return build_scene_spec(tool, config.scene)

    def _is_descendant(self, b: int, root: int) -> bool:
        while b != 0:
            if b == root:
                return True
            b = int(self.model.body_parentid[b])
        return False

    def reset(self, seed: int) -> None:
        """Place the tool and the receiver for ``seed``, robot at home, gripper open."""
        c = self.config
        rng = np.random.default_rng(seed)
        self.rng = rng
        self._seed = int(seed)
        self._frames = 0
        m, d = self.model, self.data
        mujoco.mj_resetData(m, d)
        d.qpos[self._arm_q] = rd.Q_HOME
        d.ctrl[self._arm_act] = rd.Q_HOME
        self._q_cmd = rd.Q_HOME.copy()
        self._grip_cmd = 0.0
        d.ctrl[self._grip_act] = 0.0
        # Tool: lying in its resting pose — its adjusted frame (longest box edge horizontal,
        # as the planners see it; for a procedural tool the tool frame itself, for a
        # Workshop mesh not its file frame) — at a seeded position and yaw, dropped 3 mm
        # above the table, then settled.
        xy = np.asarray(c.tool_xy_m) + rng.uniform(-1, 1, 2) * np.asarray(c.tool_xy_range_m)
        yaw = c.tool_yaw_rad + rng.uniform(-1, 1) * c.tool_yaw_range_rad
        R_world_tool = R_from_axis_angle([0, 0, 1], yaw) @ self._R_view_tool
        zmin = float(np.min(np.asarray(self.tool.mesh().vertices) @ R_world_tool[2]))
        d.qpos[self._tool_q:self._tool_q + 3] = [xy[0], xy[1], c.scene.table_height_m - zmin + 0.003]
        d.qpos[self._tool_q + 3:self._tool_q + 7] = R_to_quat(R_world_tool)
        self.tool_yaw_rad = float(yaw)
        # Receiver.
        self.p_hand_rest = np.asarray(c.hand_rest_m) + rng.uniform(-1, 1, 3) * np.asarray(c.hand_rest_range_m)
        self.p_world_palm = self.p_hand_rest.copy()
        # How this receiver takes a handle: its own generator, so the draws above and below stay.
        self.grasp_style = pg.style_for_seed(seed)
        self.R_world_palm = self._palm_orientation(None)
        self.curl = 0.0
        self._close_hand = False
        self._gesture = ""
        self._push = np.zeros(3)
        self._pull = np.zeros(3)
        d.eq_active[self._weld] = 0
        self._take_t0: float | None = None
        self._take_force = np.zeros(3)
        self._T_tool_palm = np.eye(4)
        self._take_rise_s = 0.5
        self._mocap_key = None
        self._set_hand_mocap()
        mujoco.mj_forward(m, d)
        self.p_world_handover_expected = self._expected_handover()
        self.behaviour.reset(np.random.default_rng(rng.integers(2**31)), self.p_hand_rest,
                             self.p_world_handover_expected, 0.0)
        self._wrench_integrated = None
        for _ in range(int(c.settle_s / m.opt.timestep)):
            self._mj_step()
        d.time = 0.0
        self.tick = 0
        self._free_end: tuple[int, float] | None = None
        self.receiver_grasp_moment: ReceiverGraspMoment | None = None
        self.events: list[tuple[float, str]] = []
        self.first_robot_receiver_contact: float | None = None
        self.min_robot_receiver_distance_m = np.inf
        self._last_distance_m = np.inf
        self._tcp_v_prev = np.zeros(3)
        self.tcp_accel_world = np.zeros(3)
        self.knock = Knock(c.knock, seed) if c.knock.enabled else None
        self._knock_force = np.zeros(3)

    # ------------------------------------------------------------------ robot interface
    def time(self) -> float:
        return float(self.data.time)

    def kinematics(self) -> KinematicModel:
        if self._kin is None:
            from robot_handover.robot.description import kinematic_model

            self._kin = kinematic_model(rd.RobotMount((0.0, 0.0, self.config.scene.table_height_m), -np.pi / 2))
        return self._kin

    def joint_state(self) -> JointState:
        d = self.data
        return JointState(self.time(), d.qpos[self._arm_q].copy(), d.qvel[self._arm_v].copy(),
                          d.actuator_force[self._arm_act].copy(), self._q_cmd.copy())

    def command_joints(self, q_target: Array) -> None:
        q = np.asarray(q_target, dtype=float)
        if q.shape != (6,) or not np.all(np.isfinite(q)):
            raise ValueError(f"joint targets must be 6 finite values [rad], got {q!r}")
        # The Menagerie servos are PD toward a fixed target (force = kp (ctrl - q) - kv dq),
        # which lags a moving target by kv/kp = 0.2 s. A UR controller tracks its
        # trajectory; model that with velocity feed-forward: ctrl = q + (kv/kp) dq_des,
        # with dq_des from consecutive commands.
        dq_des = np.clip((q - self._q_cmd) / self.control_dt, -rd.DQ_MAX, rd.DQ_MAX)
        self._q_cmd = q.copy()
        self.data.ctrl[self._arm_act] = q + self._kv_over_kp * dq_des

    def command_gripper(self, close: float, force_limit_n: float | None = None) -> None:
        self._grip_cmd = float(np.clip(close, 0.0, 1.0))
        self.data.ctrl[self._grip_act] = 255.0 * self._grip_cmd
        if force_limit_n is not None:
            if not np.isfinite(force_limit_n) or force_limit_n < 0:
                raise ValueError(f"force limit must be a finite value >= 0 [N], got {force_limit_n}")
            self._grip_force_limit = float(force_limit_n)
            f_act = self._grip_force_limit / self.config.pad_force_per_actuator_n
            self.model.actuator_forcerange[self._grip_act] = [-max(f_act, 0.5), f_act]

    def gripper_state(self) -> GripperState:
        d = self.data
        y = d.site_xmat[self._tcp_site].reshape(3, 3)[:, 1]
        gap = abs(float(np.dot(d.geom_xpos[self._pad_geoms[0]] - d.geom_xpos[self._pad_geoms[2]], y)))
        opening = max(0.0, gap - PAD_GAP_CLOSED_M)
        return GripperState(self.time(), opening, self._grip_cmd, self._grip_force_limit, self.truth_grip_force_n())

    def wrist_wrench(self) -> Wrench:
        """Force and torque that the gripper side exerts on the flange, world frame, as the
        motion integrated by the last step needs them (``sim.wrist_sensor``); before the
        first step, MuJoCo's sensor."""
        if self._wrench_integrated is not None:
            f, tq = self._wrench_integrated
            return Wrench(self.time(), f.copy(), tq.copy())
        d = self.data
        R = d.site_xmat[self._ft_site].reshape(3, 3)
        # MuJoCo's force sensor reports the force the parent exerts on the site's body,
        # in the site frame; the flange feels the opposite.
        f = -R @ d.sensordata[self._force_adr:self._force_adr + 3]
        tq = -R @ d.sensordata[self._torque_adr:self._torque_adr + 3]
        return Wrench(self.time(), f, tq)

    def _mj_step(self) -> None:
        """One physics step, and the wrist sensor's reading from the motion it integrated."""
        m, d = self.model, self.data
        qvel_before = d.qvel.copy()
        mujoco.mj_step(m, d)
        self._wrench_integrated = integrated_wrench(m, d, self._ft_body, self._ft_site, qvel_before)

    def camera_frame(self, camera: str = SCENE_CAMERA) -> RGBDFrame:
        w, h = self.config.scene.camera_resolution
        r = self._renderer(w, h)
        r.disable_depth_rendering()
        r.update_scene(self.data, camera=camera)
        self._fast_flags(r)
        rgb = r.render().copy()
        r.enable_depth_rendering()
        r.update_scene(self.data, camera=camera)
        self._fast_flags(r)
        depth = r.render().astype(float).copy()
        r.disable_depth_rendering()
        cam = self.model.camera(camera)
        fovy = float(self.model.cam_fovy[cam.id])
        fy = 0.5 * h / np.tan(np.deg2rad(fovy) / 2)
        K = CameraIntrinsics(fy, fy, (w - 1) / 2, (h - 1) / 2, w, h)
        T = make_T(self.data.cam_xmat[cam.id].reshape(3, 3) @ np.diag([1.0, -1.0, -1.0]), self.data.cam_xpos[cam.id])
        depth[depth >= 0.99 * self.model.stat.extent * self.model.vis.map.zfar] = 0.0
        if self.config.depth_noise:
            from robot_handover.sim.depth_model import apply_depth_model

            self._frames += 1
            depth = apply_depth_model(depth, K, seed=int(self._seed * 100003 + self._frames))
        return RGBDFrame(self.time(), rgb, depth, K, T)

    def render(self, camera: str = VIDEO_CAMERA, size: tuple[int, int] = (640, 480)) -> NDArray[np.uint8]:
        """An RGB image (H, W, 3) of the scene for videos and snapshots."""
        r = self._renderer(*size)
        r.update_scene(self.data, camera=camera)
        self._fast_flags(r)
        return r.render().copy()

    def _renderer(self, w: int, h: int) -> mujoco.Renderer:
        if (w, h) not in self._renderers:
            self._renderers[(w, h)] = mujoco.Renderer(self.model, height=h, width=w)
        return self._renderers[(w, h)]

    @staticmethod
    def _fast_flags(r: mujoco.Renderer) -> None:
        # Shadows and reflections cost ~10x on a software (Mesa llvmpipe) renderer and add
        # nothing to depth or to a status video.
        r.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = 0
        r.scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = 0

    def receiver_hand(self) -> HandObservation:
        """The receiver's 21 hand keypoints as they are (the truth a hand tracker sees);
        the open-palm gesture spreads the thumb (:func:`receiver.open_palm_keypoints_local`)."""
        if self._gesture == "open_palm" and self.curl == 0.0:
            kp = rx.open_palm_keypoints_local()
        else:
            kp, _ = rx.hand_chain_local(self.curl)
        return HandObservation(self.time(), kp @ self.R_world_palm.T + self.p_world_palm, True)

    # ------------------------------------------------------------------ stepping
    def step(self) -> None:
        m, d = self.model, self.data
        self._receiver_tick()
        d.xfrc_applied[self._wrist_body, :3] = self._push
        f_knock = self._knock_tick()
        if f_knock.any():
            # The knock acts for this step only; what the receiver applies is left as it was.
            before = d.xfrc_applied[self._tool_body, :3].copy()
            d.xfrc_applied[self._tool_body, :3] = before + f_knock
            self._mj_step()
            d.xfrc_applied[self._tool_body, :3] = before
        else:
            self._mj_step()
        self.tick += 1
        v = self._tcp_velocity()
        self.tcp_accel_world = (v - self._tcp_v_prev) / self.control_dt
        self._tcp_v_prev = v
        self._check_contacts()
        if self.tick % self.config.distance_every == 0:
            self._last_distance_m = self._robot_receiver_distance()
            self.min_robot_receiver_distance_m = min(self.min_robot_receiver_distance_m, self._last_distance_m)

    def _knock_tick(self) -> Array:
        """The injected knock's force on the tool this step (3,) [N], world (zero without
        one): the knock is armed the first time the robot holds the tool presented and at
        rest, and starts when due if the robot still holds it (``sim.knock``)."""
        k = self.knock
        if k is None:
            return self._knock_force
        t = self.time()
        if k.state == "waiting" and self.truth_tool_speed() < k.config.rest_speed_m_s and self.truth_presenting():
            k.at_rest(t)
            self.events.append((t, "knock_armed"))
        if k.due(t):
            k.start(self.truth_robot_holding())
            self.events.append((t, "knock_start" if k.state == "knocking" else "knock_skipped"))
        self._knock_force = k.force_world_n(t)
        return self._knock_force

    def _tcp_velocity(self) -> Array:
        v = np.zeros(6)
        mujoco.mj_objectVelocity(self.model, self.data, mujoco.mjtObj.mjOBJ_SITE, self._tcp_site, v, 0)
        return v[3:].copy()

    def _receiver_tick(self) -> None:
        """One tick of the receiver: behaviour → palm motion, finger curl, and the take.

        The take follows the human load profile of paper 003 §II-B: once the hand has
        closed on the handle, the receiver's hand exerts a force on the tool at the
        handle that rises to the tool's weight over ``take_rise_s`` (minimum-jerk) and
        then keeps growing as a slight pull, up and toward the body; the hand moves
        with the tool meanwhile. When the robot lets go, the hand holds the tool through
        a weld constraint and carries it away. The applied force is real, so the robot's
        wrist sensor sees the load leave.
        """
        d = self.data
        welded = bool(d.eq_active[self._weld])
        taking = self._take_t0 is not None and not welded
        holding = self.truth_robot_holding()
        lifted = self._tool_lifted(holding)
        presenting = self.truth_presenting()
        watches = lifted and bool(getattr(getattr(self.behaviour, "config", None), "gesture", False))
        target = self.truth_palm_grasp_target() if (presenting or watches) else None
        sense = rx.ReceiverSense(self.time(), self.p_world_palm.copy(), target if presenting else None,
                                 holding, welded or taking, lifted, target if watches else None,
                                 np.array([0.0, 0.0, self.config.scene.table_height_m]))
        cmd = self.behaviour.command(self.time(), sense)
        if cmd.gesture and not self._gesture:
            self.events.append((self.time(), f"receiver_gesture_{cmd.gesture}"))
        self._gesture = cmd.gesture
        rate = rx.CURL_CLOSED / 0.3 * self.control_dt
        self.curl = float(np.clip(self.curl + (rate if cmd.close_hand else -rate), 0.0, rx.CURL_CLOSED))
        self._close_hand = bool(cmd.close_hand)
        self._push = np.asarray(cmd.push_force_world_n, float)
        d.xfrc_applied[self._tool_body] = 0.0
        self._take_force = np.zeros(3)
        if taking:
            if not cmd.close_hand:
                self._take_t0 = None
                self.events.append((self.time(), "receiver_let_go"))
            else:
                T_palm = self.truth_T_world_tool() @ self._T_tool_palm
                self.R_world_palm, self.p_world_palm = T_palm[:3, :3].copy(), T_palm[:3, 3].copy()
                if holding:
                    self._apply_take_force(self.time() - self._take_t0)
                else:
                    self._activate_weld()
                self._set_hand_mocap()
                return
        # The take is force-based (above): ``cmd.pull_world`` is the kinematic stand-in for it
        # and is not applied here.
        target = np.asarray(cmd.p_world_palm_target, float)
        # The hand moves at most 1.5 m/s (human reach peak speeds ~1-1.5 m/s).
        step = target - self.p_world_palm
        n = float(np.linalg.norm(step))
        vmax = 1.5 * self.control_dt
        self.p_world_palm = self.p_world_palm + (step if n <= vmax else step * vmax / n)
        if not welded and self._take_t0 is None:
            self.R_world_palm = self._palm_orientation(self.truth_T_world_tool() if self.truth_presenting() else None)
            if cmd.close_hand and self.curl >= 0.9 * rx.CURL_CLOSED and self.truth_presenting():
                if np.linalg.norm(self.p_world_palm - self.truth_palm_grasp_target()) < 0.004:
                    self._take_t0 = self.time()
                    self._T_tool_palm = np.linalg.inv(self.truth_T_world_tool()) @ make_T(self.R_world_palm, self.p_world_palm)
                    self._take_rise_s = float(self.rng.uniform(*self.config.take_rise_s))
                    self.events.append((self.time(), "receiver_grasped"))
                    self._record_grasp_moment(self.truth_T_world_palm())
        if welded and not cmd.close_hand:
            d.eq_active[self._weld] = 0
            self._take_t0 = None
            self.events.append((self.time(), "receiver_let_go"))
        self._set_hand_mocap()

    def _apply_take_force(self, t_take: float) -> None:
        """The receiver's force on the tool (3,) [N] ``t_take`` seconds into the take,
        applied at the handle centre (force and the matching torque about the COM)."""
        c = self.config
        W = self.tool.mass_kg * G
        s = float(np.clip(t_take / self._take_rise_s, 0.0, None))
        lift = W * float(min_jerk(min(s, 1.0))) + c.take_pull_rate_weights_per_s * W * max(0.0, t_take - self._take_rise_s)
        lift = min(lift, c.take_max_weights * W)
        toward = np.array([*c.scene.receiver_body_xy_m, 0.0]) - np.array([*self.p_world_palm[:2], 0.0])
        toward /= max(np.linalg.norm(toward), 1e-9)
        pull = c.take_pull_rate_weights_per_s * W * max(0.0, t_take - 0.5 * self._take_rise_s)
        pull = min(pull, c.take_max_weights * W)
        f = np.array([0.0, 0.0, lift]) + pull * toward
        T = self.truth_T_world_tool()
        p_handle = T[:3, :3] @ self.handle.center + T[:3, 3]
        r = p_handle - self.data.xipos[self._tool_body]
        self.data.xfrc_applied[self._tool_body, :3] = f
        self.data.xfrc_applied[self._tool_body, 3:] = np.cross(r, f)
        self._take_force = f

    def _expected_handover(self) -> Array:
        """Where the receiver expects to take the tool: the configured location, or its own
        rule (``sim.person.handover_place``: midway between the robot arm's shoulder, as it
        stands in the scene, and the receiver's upper body). Needs the model's kinematics."""
        if self.config.receiver_handover_m is not None:
            return np.asarray(self.config.receiver_handover_m, float)
        p_shoulder = self.data.xpos[self.model.body(GIVER_BODY).id].copy()
        return expected_handover_place(p_shoulder, self.p_world_receiver_body)

    def _activate_weld(self) -> None:
        d, m = self.data, self.model
        T_world_palm = make_T(self.R_world_palm, self.p_world_palm)
        T_palm_tool = np.linalg.inv(T_world_palm) @ self.truth_T_world_tool()
        # Weld data: anchor (3), relative pose of body2 in body1 (pos 3, quat 4), torque scale.
        m.eq_data[self._weld, 0:3] = 0.0
        m.eq_data[self._weld, 3:6] = T_palm_tool[:3, 3]
        m.eq_data[self._weld, 6:10] = R_to_quat(T_palm_tool[:3, :3])
        m.eq_data[self._weld, 10] = 1.0
        d.eq_active[self._weld] = 1
        self.events.append((self.time(), "receiver_grasped"))

    @property
    def p_world_receiver_body(self) -> Array:
        """The receiver's upper body (3,) [m], the point the palm faces a handle from
        (``sim.person.proxy_grasp.palm_orientation``)."""
        return np.array([*self.config.scene.receiver_body_xy_m,
                         self.config.scene.table_height_m + RECEIVER_CHEST_ABOVE_TABLE_M])

    def _palm_orientation(self, T_world_tool: Array | None) -> Array:
        """The receiver's palm on the presented handle, by its own rule and style
        (``sim.person.proxy_grasp.palm_orientation``); palm down and fingers toward -x
        while nothing is presented."""
        if T_world_tool is None:
            return np.array([[-1.0, 0, 0], [0, 1.0, 0], [0, 0, -1.0]]) @ np.eye(3)
        return pg.palm_orientation(T_world_tool, self.handle, self.p_world_receiver_body, self.grasp_style.palm_roll_rad)

    def seen_giver_points(self) -> Array:
        """What the receiver sees of the robot near the tool now: the surface points (K, 3)
        [m] of its forearm, wrist and gripper (``sim.person.giver_view``)."""
        d = self.data
        return giver_points(self.model, self._giver_geoms, d.geom_xpos, d.geom_xmat)

    def _record_grasp_moment(self, T_world_palm: Array) -> None:
        """Keep the scene as it is when the receiver's hand closes on the handle (the first
        time): the eval layer measures the planner's prediction against it."""
        if self.receiver_grasp_moment is None:
            d = self.data
            self.receiver_grasp_moment = ReceiverGraspMoment(self.time(), self.truth_T_world_tool(),
                                                             np.asarray(T_world_palm, float).copy(),
                                                             d.geom_xpos.copy(), d.geom_xmat.copy())

    def _set_hand_mocap(self) -> None:
        d = self.data
        R, p = self.R_world_palm, self.p_world_palm
        key = (self.curl, *p.tolist(), *R.ravel().tolist())
        if key == self._mocap_key:
            return
        self._mocap_key = key
        d.mocap_pos[self._hand_mocap] = p
        q = np.zeros(4)
        mujoco.mju_mat2Quat(q, R.ravel())
        d.mocap_quat[self._hand_mocap] = q
        _, frames = rx.hand_chain_local(self.curl)
        for name, Ts in frames.items():
            i = self._seg_mocap[name]
            d.mocap_pos[i] = R @ Ts[:3, 3] + p
            mujoco.mju_mat2Quat(q, (R @ Ts[:3, :3]).ravel())
            d.mocap_quat[i] = q

    def _check_contacts(self) -> None:
        d, m = self.data, self.model
        for i in range(d.ncon):
            con = d.contact[i]
            b1, b2 = m.geom_bodyid[con.geom1], m.geom_bodyid[con.geom2]
            if (b1 in self._robot_bodies and b2 in self._hand_bodies) or (b2 in self._robot_bodies and b1 in self._hand_bodies):
                if self.first_robot_receiver_contact is None:
                    self.first_robot_receiver_contact = self.time()
                    self.first_contact_geoms = (m.geom(con.geom1).name or m.body(b1).name,
                                                m.geom(con.geom2).name or m.body(b2).name)
                    self.events.append((self.time(), "robot_receiver_contact"))
                self._last_distance_m = 0.0
                self.min_robot_receiver_distance_m = 0.0

    def _robot_receiver_distance(self) -> float:
        """Smallest distance between any robot collision geom and the receiver [m], up
        to 0.5 m. Pairs are screened by bounding spheres, nearest first, so only a few
        exact distance queries run per call."""
        m, d = self.model, self.data
        xh = d.geom_xpos[self._hand_geoms]
        xr = d.geom_xpos[self._robot_geoms]
        lower = (np.linalg.norm(xh[:, None, :] - xr[None, :, :], axis=2)
                 - m.geom_rbound[self._hand_geoms][:, None] - m.geom_rbound[self._robot_geoms][None, :])
        best = 0.5
        order = np.argsort(lower, axis=None)
        ft = np.zeros(6)
        for k in order[:40]:
            i, j = divmod(int(k), lower.shape[1])
            if lower[i, j] >= best:
                break
            dist = mujoco.mj_geomDistance(m, d, int(self._hand_geoms[i]), int(self._robot_geoms[j]), best, ft)
            best = min(best, dist)
        return max(0.0, float(best))

    # ------------------------------------------------------------------ ground truth
    def truth_T_world_tool(self) -> Array:
        d = self.data
        return make_T(d.xmat[self._tool_body].reshape(3, 3), d.xpos[self._tool_body])

    def truth_T_world_tcp(self) -> Array:
        d = self.data
        return make_T(d.site_xmat[self._tcp_site].reshape(3, 3), d.site_xpos[self._tcp_site])

    def truth_T_world_palm(self) -> Array:
        return make_T(self.R_world_palm, self.p_world_palm)

    def truth_handle_free_end_m(self, T_world_tool: Array | None = None) -> float:
        """Where the free part of the presented handle ends toward the functional end, as the
        receiver sees the robot now (``sim.person.proxy_grasp.free_end_m``: axis coordinate
        [m] from ``self.handle.seen.origin``, tool frame)."""
        T = self.truth_T_world_tool() if T_world_tool is None else T_world_tool
        return pg.free_end_m(self.handle, T, self.seen_giver_points())

    def truth_palm_grasp_target(self) -> Array:
        """Where the palm centre goes to hold the handle (3,) [m]: the receiver's own rule
        and style (``sim.person.proxy_grasp.palm_pose``) on the free part of the handle as
        it sees it (refreshed every ``FREE_END_EVERY`` ticks)."""
        T = self.truth_T_world_tool()
        return pg.palm_pose(T, self.handle, self.grasp_style, self.p_world_receiver_body, self._free_end_cached(T))[:3, 3]

    #: Ticks between the receiver's looks at the robot on the handle (50 ms): the free part's
    #: end is a tool-frame coordinate and the robot holds the tool, so it changes only as the
    #: tool turns in the pads - slowly against a reach.
    FREE_END_EVERY = 25

    def _free_end_cached(self, T_world_tool: Array) -> float:
        cached = self._free_end
        if cached is None or self.tick - cached[0] >= self.FREE_END_EVERY or cached[0] > self.tick:
            self._free_end = (self.tick, self.truth_handle_free_end_m(T_world_tool))
        return self._free_end[1]

    def _tool_lifted(self, holding: bool) -> bool:
        """The robot, ``holding`` the tool, has lifted it more than 5 cm off the table."""
        return holding and float(self.data.xpos[self._tool_body][2]) > self.config.scene.table_height_m + 0.05

    def truth_presenting(self) -> bool:
        """The receiver sees the tool being offered: the robot holds it, lifted at least
        5 cm off the table, with the handle within ``reach_radius_m`` of the resting palm
        (people reach for an object coming toward them, not for one across the table)."""
        if not self.truth_robot_holding():
            return False
        T = self.truth_T_world_tool()
        if float(T[2, 3]) < self.config.scene.table_height_m + 0.05:
            return False
        c = T[:3, :3] @ self.handle.center + T[:3, 3]
        return float(np.linalg.norm(c - self.p_hand_rest)) < self.config.reach_radius_m

    def truth_pad_tool_contacts(self) -> int:
        d, m = self.data, self.model
        n = 0
        pads = set(self._pad_geoms.tolist())
        for i in range(d.ncon):
            g1, g2 = d.contact[i].geom1, d.contact[i].geom2
            if (g1 in pads and g2 in self._tool_geoms) or (g2 in pads and g1 in self._tool_geoms):
                n += 1
        return n

    def truth_finger_tool_contacts(self) -> list[tuple[str, Array]]:
        """Contacts between any gripper geom and the tool: (tool geom name, world point)."""
        d, m = self.data, self.model
        out = []
        for i in range(d.ncon):
            con = d.contact[i]
            g1, g2 = con.geom1, con.geom2
            for a, b in ((g1, g2), (g2, g1)):
                if a in self._tool_geoms and m.geom_bodyid[b] in self._robot_bodies:
                    out.append((m.geom(a).name, con.pos.copy()))
        return out

    def _contact_geoms(self) -> list[list[int]]:
        """[geom1, geom2] of each contact of the current step (one array read, not one
        ``MjContact`` wrapper per contact)."""
        return self.data.contact.geom[: self.data.ncon].tolist()

    def truth_robot_holding(self) -> bool:
        """Both pads touch the tool."""
        tool, left, right = self._tool_geoms, self._left_pads, self._right_pads
        l = r = False
        for g1, g2 in self._contact_geoms():
            if g2 in tool:
                l |= g1 in left
                r |= g1 in right
            if g1 in tool:
                l |= g2 in left
                r |= g2 in right
        return l and r

    def truth_grip_force_n(self) -> float:
        """Sum of the normal forces between the pads and the tool [N] / 2 (squeeze force)."""
        d, m = self.data, self.model
        total = 0.0
        f6 = np.zeros(6)
        pads, tool = self._pads, self._tool_geoms
        for i, (g1, g2) in enumerate(self._contact_geoms()):
            if (g1 in pads and g2 in tool) or (g2 in pads and g1 in tool):
                mujoco.mj_contactForce(m, d, i, f6)
                total += abs(f6[0])
        return total / 2.0

    def truth_receiver_load_n(self) -> Array:
        """Force the receiver's hand exerts on the tool (3,) [N], world: the take force while
        the robot still holds it, the grasp constraint's force after."""
        d, m = self.data, self.model
        if not d.eq_active[self._weld]:
            return self._take_force.copy()
        rows = np.where((d.efc_type == mujoco.mjtConstraint.mjCNSTR_EQUALITY) & (d.efc_id == self._weld))[0]
        if len(rows) < 3:
            return np.zeros(3)
        return -d.efc_force[rows[:3]].copy()

    def truth_knock_force_n(self) -> Array:
        """The injected knock's force on the tool during the last step (3,) [N], world."""
        return self._knock_force.copy()

    def receiver_hand_geom_ids(self) -> frozenset[int]:
        """The geoms of the receiver's grasping hand (the proxy's palm and finger segments;
        not the torso): the one thing besides the gripper that may touch the tool in a
        handover without it being a bump."""
        m = self.model
        bodies = {m.body(HAND_BODY).id} | {m.body(f"receiver/{n}").id for n in rx.segment_lengths()}
        return frozenset(g for g in range(m.ngeom) if m.geom_bodyid[g] in bodies)

    def truth_receiver_taking(self) -> bool:
        """The receiver's hand has closed on the handle (taking the load, or holding)."""
        return self._take_t0 is not None or bool(self.data.eq_active[self._weld])

    def truth_receiver_holds(self) -> bool:
        """The receiver holds the tool on its own (grasp constraint active)."""
        return bool(self.data.eq_active[self._weld])

    def truth_tool_on_floor(self) -> bool:
        return float(self.data.xpos[self._tool_body][2]) < self.config.scene.table_height_m - 0.1

    def truth_tool_dropped(self) -> bool:
        """The tool fell (here: it lies on the floor)."""
        return self.truth_tool_on_floor()

    def truth_tool_speed(self) -> float:
        return float(np.linalg.norm(self.data.qvel[self.model.jnt_dofadr[self.model.joint("tool_free").id]:][:3]))

    def close(self) -> None:
        for r in self._renderers.values():
            r.close()
        self._renderers.clear()


def tool_rest_T(tool: ToolModel, xy: tuple[float, float], yaw: float, table_height_m: float) -> Array:
    """Resting pose of a tool lying z-up on the table at ``xy`` with ``yaw`` [rad]."""
    zmin = float(tool.bounds_m()[0, 2])
    return make_T(R_from_axis_angle([0, 0, 1], yaw), [xy[0], xy[1], table_height_m - zmin])


__all__ = ["CellConfig", "HANDS", "ReceiverGraspMoment", "SimCell", "make_cell", "tool_rest_T", "quat_to_R"]

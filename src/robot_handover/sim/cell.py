"""The simulated robot cell: a MuJoCo world implementing :class:`RobotCell`.

Besides the robot interface, the cell exposes ground truth for evaluation
(``truth_*`` methods: tool pose, receiver load, contacts) that a real robot does
not have; episodes only use it through the ground-truth tool locator.

The cell's parts, their names importable from here too: its configuration
(:mod:`~robot_handover.sim.cell_config`), its cameras (:mod:`~robot_handover.sim.cell_camera`),
the proxy receiver, its own object that the cell steps each tick
(:mod:`~robot_handover.sim.cell_receiver`), and the ground truth (:mod:`~robot_handover.sim.cell_truth`).
The cell with the physical person (:mod:`~robot_handover.sim.person_cell`) steps its person,
``sim.person.physical_hand.PhysicalHand``, through the same hook (``receiver.step(cell)``).
"""

from __future__ import annotations

import mujoco
import numpy as np
from numpy.typing import NDArray

from robot_handover.geometry import R_from_axis_angle, R_to_quat, clip_scalar, make_T, quat_to_R
from robot_handover.robot import description as rd
from robot_handover.signals import GripperState, JointState, KinematicModel, Wrench
from robot_handover.sim import receiver as rx
# The cell's parts (their names importable from here too).
from robot_handover.sim.cell_camera import CellCamera
from robot_handover.sim.cell_config import CellConfig
from robot_handover.sim.cell_receiver import G, GIVER_BODY, ProxyHand, ProxyReceiver, ReceiverGraspMoment
from robot_handover.sim.cell_truth import CellTruth
from robot_handover.sim.knock import Knock
from robot_handover.sim.person import proxy_grasp as pg
from robot_handover.sim.person.giver_view import giver_geom_ids
from robot_handover.sim.scene import HAND_BODY, HAND_WELD, TOOL_BODY, build_scene_spec
from robot_handover.sim.servo import feedforward_ctrl, servo_lag_s
from robot_handover.sim.wrist_sensor import integrated_wrench
from robot_handover.tools.model import ToolModel
from robot_handover.tools.view import adjusted_tool_view

Array = NDArray[np.float64]
#: Distance between the two distal pad box centres along the closing axis when the pads
#: touch (measured in this model by closing on nothing) [m].
PAD_GAP_CLOSED_M = 0.0084


#: The receiver hands :func:`make_cell` builds.
HANDS = ("proxy", "physical")


def make_cell(tool: ToolModel, config: CellConfig = CellConfig(), behaviour=None, seed: int = 0) -> "SimCell":
    """The cell for ``config.hand``: :class:`SimCell` with the proxy hand, or
    ``sim.person_cell.PhysicalHandCell`` (``behaviour`` then names the person's profile)."""
    if config.hand == "physical":
        from robot_handover.sim.person_cell import PhysicalHandCell

        return PhysicalHandCell(tool, config, behaviour, seed)
    if config.hand != "proxy":
        raise ValueError(f"unknown receiver hand {config.hand!r}; valid: {HANDS}")
    return SimCell(tool, config, behaviour, seed)


class SimCell(CellCamera, ProxyReceiver, CellTruth):
    """The MuJoCo handover cell. One :meth:`step` = one control period (2 ms)."""

    def __init__(self, tool: ToolModel, config: CellConfig = CellConfig(),
                 behaviour: rx.ReceiverBehaviour | None = None, seed: int = 0) -> None:
        self.tool = tool
        self.config = config
        # The receiver is its own object; the cell steps it each tick (sim.cell_receiver).
        self.receiver = self._new_receiver(behaviour, seed)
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
        self._kv_over_kp = servo_lag_s(m, self._arm_act)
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
        self._view_data()
        self.reset(seed)

    def _view_data(self) -> None:
        """Views of the data's arrays that every tick reads, made once: each ``data.qpos``
        etc. makes a new view, and these stay valid (MjData does not move its buffers)."""
        d = self.data
        self._qpos, self._qvel, self._ctrl, self._act_force = d.qpos, d.qvel, d.ctrl, d.actuator_force
        self._y_tcp = d.site_xmat[self._tcp_site].reshape(3, 3)[:, 1]
        self._p_pad_left, self._p_pad_right = d.geom_xpos[self._pad_geoms[0]], d.geom_xpos[self._pad_geoms[2]]
        self._v6 = np.zeros(6)
        self._R_tool, self._p_tool = d.xmat[self._tool_body].reshape(3, 3), d.xpos[self._tool_body]
        self._R_tcp, self._p_tcp = d.site_xmat[self._tcp_site].reshape(3, 3), d.site_xpos[self._tcp_site]

    # ------------------------------------------------------------------ set-up
    def _new_receiver(self, behaviour: rx.ReceiverBehaviour | None, seed: int) -> ProxyHand:
        """The cell's receiver, the object it resets and steps each tick: the proxy hand with
        ``behaviour`` (reach-grasp-pull by default). A cell with another hand makes its own
        (``sim.person_cell``); ``seed`` is the cell's construction seed."""
        return ProxyHand(behaviour if behaviour is not None else rx.ReachGraspPull())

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
        self._reset_robot()
        self._place_tool(rng)
        self._reset_receiver(rng, seed)
        self._wrench_integrated = None
        for _ in range(int(c.settle_s / m.opt.timestep)):
            self._mj_step()
        d.time = 0.0
        # The settled tool's centre of mass above the table [m]: "lifted" and "fell back"
        # are measured from it, not from the tool frame's origin, which a scanned mesh may
        # place anywhere (the Workshop pliers' lies 16 cm below the table top).
        self.tool_rest_com_height_m = float(d.xipos[self._tool_body][2]) - c.scene.table_height_m
        self._reset_records(seed)

    def _reset_robot(self) -> None:
        """The arm at home, its command there, the gripper open."""
        d = self.data
        d.qpos[self._arm_q] = rd.Q_HOME
        d.ctrl[self._arm_act] = rd.Q_HOME
        self._q_cmd = rd.Q_HOME.copy()
        self._grip_cmd = 0.0
        d.ctrl[self._grip_act] = 0.0

    def _place_tool(self, rng: np.random.Generator) -> None:
        """The tool lying in its resting pose — its adjusted frame (longest box edge
        horizontal, as the planners see it; for a procedural tool the tool frame itself, for
        a Workshop mesh not its file frame) — at a position and yaw drawn from ``rng``,
        dropped 3 mm above the table (the reset then lets it settle)."""
        c, d = self.config, self.data
        xy = np.asarray(c.tool_xy_m) + rng.uniform(-1, 1, 2) * np.asarray(c.tool_xy_range_m)
        yaw = c.tool_yaw_rad + rng.uniform(-1, 1) * c.tool_yaw_range_rad
        R_world_tool = R_from_axis_angle([0, 0, 1], yaw) @ self._R_view_tool
        zmin = float(np.min(np.asarray(self.tool.mesh().vertices) @ R_world_tool[2]))
        d.qpos[self._tool_q:self._tool_q + 3] = [xy[0], xy[1], c.scene.table_height_m - zmin + 0.003]
        d.qpos[self._tool_q + 3:self._tool_q + 7] = R_to_quat(R_world_tool)
        self.tool_yaw_rad = float(yaw)

    def _reset_records(self, seed: int) -> None:
        """The tick count, the events, the contact and distance records, the TCP's
        acceleration, and the knock for ``seed`` (when configured)."""
        c = self.config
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
        return self.data.time

    def kinematics(self) -> KinematicModel:
        if self._kin is None:
            from robot_handover.robot.description import kinematic_model

            self._kin = kinematic_model(rd.RobotMount((0.0, 0.0, self.config.scene.table_height_m), -np.pi / 2))
        return self._kin

    def joint_state(self) -> JointState:
        # (Fancy indexing copies already.)
        return JointState(self.time(), self._qpos[self._arm_q], self._qvel[self._arm_v],
                          self._act_force[self._arm_act], self._q_cmd.copy())

    def command_joints(self, q_target: Array) -> None:
        q = np.asarray(q_target, dtype=float)
        if q.shape != (6,) or not np.all(np.isfinite(q)):
            raise ValueError(f"joint targets must be 6 finite values [rad], got {q!r}")
        # Velocity feed-forward (sim.servo), with dq_des from consecutive commands.
        dq_des = np.clip((q - self._q_cmd) / self.control_dt, -rd.DQ_MAX, rd.DQ_MAX)
        self._q_cmd = q.copy()
        self._ctrl[self._arm_act] = feedforward_ctrl(q, dq_des, self._kv_over_kp)

    def command_gripper(self, close: float, force_limit_n: float | None = None) -> None:
        self._grip_cmd = float(clip_scalar(close, 0.0, 1.0))
        self._ctrl[self._grip_act] = 255.0 * self._grip_cmd
        if force_limit_n is not None:
            if not np.isfinite(force_limit_n) or force_limit_n < 0:
                raise ValueError(f"force limit must be a finite value >= 0 [N], got {force_limit_n}")
            self._grip_force_limit = float(force_limit_n)
            f_act = self._grip_force_limit / self.config.pad_force_per_actuator_n
            self.model.actuator_forcerange[self._grip_act] = [-max(f_act, 0.5), f_act]

    def gripper_state(self) -> GripperState:
        gap = abs(float(np.dot(self._p_pad_left - self._p_pad_right, self._y_tcp)))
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
        v = self._v6
        mujoco.mj_objectVelocity(self.model, self.data, mujoco.mjtObj.mjOBJ_SITE, self._tcp_site, v, 0)
        return v[3:].copy()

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

    def close(self) -> None:
        for r in self._renderers.values():
            r.close()
        self._renderers.clear()


def tool_rest_T(tool: ToolModel, xy: tuple[float, float], yaw: float, table_height_m: float) -> Array:
    """Resting pose of a tool lying z-up on the table at ``xy`` with ``yaw`` [rad]."""
    zmin = float(tool.bounds_m()[0, 2])
    return make_T(R_from_axis_angle([0, 0, 1], yaw), [xy[0], xy[1], table_height_m - zmin])


__all__ = ["CellConfig", "HANDS", "ReceiverGraspMoment", "SimCell", "make_cell", "tool_rest_T", "quat_to_R"]

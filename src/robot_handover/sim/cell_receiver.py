"""The simulated cell's proxy receiver (:mod:`robot_handover.sim.cell`): the kinematic
hand (a mocap palm and finger segments) that the receiver behaviour drives each tick, its
take of the tool (paper 003 §II-B's load profile, then a weld that carries it away), what
it observes and decides by its own rules (``sim.person.proxy_grasp``,
``sim.person.handover_place``, ``sim.person.giver_view``), and the scene kept when its hand
closes on the handle.

The receiver is its own object, :class:`ProxyHand`: it holds its state (palm, curl, grasp
style, the take) and its behaviour, and the world (the cell) steps it once a tick,
``receiver.step(world)``; :class:`ProxyReceiver` gives the cell its receiver's names."""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
from numpy.typing import NDArray

from robot_handover.geometry import R_to_quat, clip_scalar, make_T, min_jerk, vec_norm
from robot_handover.signals import HandObservation
from robot_handover.sim import receiver as rx
from robot_handover.sim.person import proxy_grasp as pg
from robot_handover.sim.person.giver_view import giver_points
from robot_handover.sim.person.handover_place import expected_handover_place
from robot_handover.sim.scene import RECEIVER_CHEST_ABOVE_TABLE_M

Array = NDArray[np.float64]
G = 9.81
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


class ProxyHand:
    """The proxy receiver: its behaviour, its state and its rules. The world it lives in
    (:class:`~robot_handover.sim.cell.SimCell`: model, data, tool, events, ground truth)
    resets it (:meth:`reset`) and steps it once a control period (:meth:`step`).

    Attributes (after :meth:`reset`; world frame, SI units):
        behaviour: what the receiver does (``sim.receiver``).
        p_hand_rest: the resting palm (3,) [m].
        p_world_palm, R_world_palm: the palm centre (3,) [m] and frame (3, 3).
        curl: finger curl [rad] (0 open, ``receiver.CURL_CLOSED`` closed).
        grasp_style: how this receiver takes a handle (``sim.person.proxy_grasp``).
        p_world_handover_expected: where it expects to take the tool (3,) [m].
        push: its push on the robot's wrist (3,) [N]; close_hand: its hand closes.
        take_t0: when its take started [s] (None when not taking); take_force: its force on
            the tool (3,) [N].
    """

    def __init__(self, behaviour: rx.ReceiverBehaviour) -> None:
        self.behaviour = behaviour

    def reset(self, world, rng: np.random.Generator, seed: int) -> None:
        """The receiver for ``seed``: its resting palm drawn from ``rng``, its grasp style,
        the hand open and not taking, then (with the model's kinematics up to date) where
        it expects the handover and its behaviour's own generator, drawn from ``rng``."""
        c = world.config
        m, d = world.model, world.data
        self.p_hand_rest = np.asarray(c.hand_rest_m) + rng.uniform(-1, 1, 3) * np.asarray(c.hand_rest_range_m)
        self.p_world_palm = self.p_hand_rest.copy()
        # How this receiver takes a handle: its own generator, so the draws above and below stay.
        self.grasp_style = pg.style_for_seed(seed)
        self.R_world_palm = self.palm_orientation(world, None)
        self.curl = 0.0
        self.close_hand = False
        self.gesture = ""
        self.push = np.zeros(3)
        self.pull = np.zeros(3)
        d.eq_active[world._weld] = 0
        self.take_t0: float | None = None
        self.take_force = np.zeros(3)
        self.T_tool_palm = np.eye(4)
        self.take_rise_s = 0.5
        self.mocap_key = None
        world._set_hand_mocap()
        mujoco.mj_forward(m, d)
        self.p_world_handover_expected = self._expected_handover(world)
        self.behaviour.reset(np.random.default_rng(rng.integers(2**31)), self.p_hand_rest,
                             self.p_world_handover_expected, 0.0)

    def observation(self, t: float) -> HandObservation:
        """The receiver's 21 hand keypoints as they are at ``t`` [s] (the truth a hand tracker
        sees); the open-palm gesture spreads the thumb (:func:`receiver.open_palm_keypoints_local`)."""
        if self.gesture == "open_palm" and self.curl == 0.0:
            kp = rx.open_palm_keypoints_local()
        else:
            kp, _ = rx.hand_chain_local(self.curl)
        return HandObservation(t, kp @ self.R_world_palm.T + self.p_world_palm, True)

    def step(self, world) -> None:
        """One tick of the receiver: behaviour → palm motion, finger curl, and the take.

        The take follows the human load profile of paper 003 §II-B: once the hand has
        closed on the handle, the receiver's hand exerts a force on the tool at the
        handle that rises to the tool's weight over ``take_rise_s`` (minimum-jerk) and
        then keeps growing as a slight pull, up and toward the body; the hand moves
        with the tool meanwhile. When the robot lets go, the hand holds the tool through
        a weld constraint and carries it away. The applied force is real, so the robot's
        wrist sensor sees the load leave.
        """
        d = world.data
        welded = bool(d.eq_active[world._weld])
        taking = self.take_t0 is not None and not welded
        holding = world.truth_robot_holding()
        presenting = world.truth_presenting(holding)
        cmd = self.behaviour.command(world.time(), self._sense(world, welded, taking, holding, presenting))
        self._follow_command(world, cmd)
        d.xfrc_applied[world._tool_body] = 0.0
        self.take_force = np.zeros(3)
        if taking:
            if not cmd.close_hand:
                self.take_t0 = None
                world.events.append((world.time(), "receiver_let_go"))
            else:
                self._hold_during_take(world, holding)
                return
        self._move_palm(world, cmd)
        if not welded and self.take_t0 is None:
            self._look_and_grasp(world, cmd, presenting)
        if welded and not cmd.close_hand:
            d.eq_active[world._weld] = 0
            self.take_t0 = None
            world.events.append((world.time(), "receiver_let_go"))
        world._set_hand_mocap()

    def _sense(self, world, welded: bool, taking: bool, holding: bool, presenting: bool) -> rx.ReceiverSense:
        """What the receiver senses this tick: its palm, the offered handle's grasp target
        while the tool is ``presenting`` (or while it watches the lifted tool, for a gesturing
        behaviour), whether the robot holds the tool, whether its own hand has it (``welded``
        or ``taking``), and the table."""
        lifted = world._tool_lifted(holding)
        watches = lifted and bool(getattr(getattr(self.behaviour, "config", None), "gesture", False))
        target = world.truth_palm_grasp_target() if (presenting or watches) else None
        return rx.ReceiverSense(world.time(), self.p_world_palm.copy(), target if presenting else None,
                                holding, welded or taking, lifted, target if watches else None,
                                np.array([0.0, 0.0, world.config.scene.table_height_m]))

    def _follow_command(self, world, cmd: rx.ReceiverCommand) -> None:
        """The behaviour's gesture (an event when one starts), the finger curl toward open or
        closed (fully in 0.3 s) and the push on the robot's wrist."""
        if cmd.gesture and not self.gesture:
            world.events.append((world.time(), f"receiver_gesture_{cmd.gesture}"))
        self.gesture = cmd.gesture
        rate = rx.CURL_CLOSED / 0.3 * world.control_dt
        self.curl = float(clip_scalar(self.curl + (rate if cmd.close_hand else -rate), 0.0, rx.CURL_CLOSED))
        self.close_hand = bool(cmd.close_hand)
        self.push = np.asarray(cmd.push_force_world_n, float)

    def _hold_during_take(self, world, holding: bool) -> None:
        """During the take the palm moves with the tool; the take's force acts while the
        robot still holds the tool, the weld takes over once it lets go."""
        T_palm = world.truth_T_world_tool() @ self.T_tool_palm
        self.R_world_palm, self.p_world_palm = T_palm[:3, :3].copy(), T_palm[:3, 3].copy()
        if holding:
            self._apply_take_force(world, world.time() - self.take_t0)
        else:
            self._activate_weld(world)
        world._set_hand_mocap()

    def _move_palm(self, world, cmd: rx.ReceiverCommand) -> None:
        """The palm toward the behaviour's target, at most 1.5 m/s."""
        # The take is force-based (:meth:`_apply_take_force`): ``cmd.pull_world`` is the kinematic
        # stand-in for it and is not applied here.
        target = np.asarray(cmd.p_world_palm_target, float)
        # The hand moves at most 1.5 m/s (human reach peak speeds ~1-1.5 m/s).
        step = target - self.p_world_palm
        n = vec_norm(step)
        vmax = 1.5 * world.control_dt
        self.p_world_palm = self.p_world_palm + (step if n <= vmax else step * vmax / n)

    def _look_and_grasp(self, world, cmd: rx.ReceiverCommand, presenting: bool) -> None:
        """The palm's orientation on the handle while ``presenting``, and the take's start once
        the closed hand (curl at least 90 %) is within 4 mm of its grasp target: the palm's
        pose on the tool, the take's rise time drawn (from the world's generator), the grasp
        moment kept."""
        self.R_world_palm = self.palm_orientation(world, world.truth_T_world_tool() if presenting else None)
        if cmd.close_hand and self.curl >= 0.9 * rx.CURL_CLOSED and presenting:
            if vec_norm(self.p_world_palm - world.truth_palm_grasp_target()) < 0.004:
                self.take_t0 = world.time()
                self.T_tool_palm = np.linalg.inv(world.truth_T_world_tool()) @ make_T(self.R_world_palm, self.p_world_palm)
                self.take_rise_s = float(world.rng.uniform(*world.config.take_rise_s))
                world.events.append((world.time(), "receiver_grasped"))
                world._record_grasp_moment(world.truth_T_world_palm())

    def _apply_take_force(self, world, t_take: float) -> None:
        """The receiver's force on the tool (3,) [N] ``t_take`` seconds into the take,
        applied at the handle centre (force and the matching torque about the COM)."""
        c = world.config
        W = world.tool.mass_kg * G
        s = float(np.clip(t_take / self.take_rise_s, 0.0, None))
        lift = W * float(min_jerk(min(s, 1.0))) + c.take_pull_rate_weights_per_s * W * max(0.0, t_take - self.take_rise_s)
        lift = min(lift, c.take_max_weights * W)
        toward = np.array([*c.scene.receiver_body_xy_m, 0.0]) - np.array([*self.p_world_palm[:2], 0.0])
        toward /= max(np.linalg.norm(toward), 1e-9)
        pull = c.take_pull_rate_weights_per_s * W * max(0.0, t_take - 0.5 * self.take_rise_s)
        pull = min(pull, c.take_max_weights * W)
        f = np.array([0.0, 0.0, lift]) + pull * toward
        T = world.truth_T_world_tool()
        p_handle = T[:3, :3] @ world.handle.center + T[:3, 3]
        r = p_handle - world.data.xipos[world._tool_body]
        world.data.xfrc_applied[world._tool_body, :3] = f
        world.data.xfrc_applied[world._tool_body, 3:] = np.cross(r, f)
        self.take_force = f

    def _expected_handover(self, world) -> Array:
        """Where the receiver expects to take the tool: the configured location, or its own
        rule (``sim.person.handover_place``: midway between the robot arm's shoulder, as it
        stands in the scene, and the receiver's upper body). Needs the model's kinematics."""
        if world.config.receiver_handover_m is not None:
            return np.asarray(world.config.receiver_handover_m, float)
        p_shoulder = world.data.xpos[world.model.body(GIVER_BODY).id].copy()
        return expected_handover_place(p_shoulder, world.p_world_receiver_body)

    def _activate_weld(self, world) -> None:
        d, m = world.data, world.model
        T_world_palm = make_T(self.R_world_palm, self.p_world_palm)
        T_palm_tool = np.linalg.inv(T_world_palm) @ world.truth_T_world_tool()
        # Weld data: anchor (3), relative pose of body2 in body1 (pos 3, quat 4), torque scale.
        m.eq_data[world._weld, 0:3] = 0.0
        m.eq_data[world._weld, 3:6] = T_palm_tool[:3, 3]
        m.eq_data[world._weld, 6:10] = R_to_quat(T_palm_tool[:3, :3])
        m.eq_data[world._weld, 10] = 1.0
        d.eq_active[world._weld] = 1
        world.events.append((world.time(), "receiver_grasped"))

    def palm_orientation(self, world, T_world_tool: Array | None) -> Array:
        """The receiver's palm on the presented handle, by its own rule and style
        (``sim.person.proxy_grasp.palm_orientation``); palm down and fingers toward -x
        while nothing is presented."""
        if T_world_tool is None:
            return np.array([[-1.0, 0, 0], [0, 1.0, 0], [0, 0, -1.0]]) @ np.eye(3)
        # Kept for the tool pose it was computed at: the grasp target and the palm ask for it
        # at the same pose in one tick (the style and the body are fixed per receiver).
        key = (T_world_tool.tobytes(), self.grasp_style)
        if getattr(self, "_palm_R_key", None) != key:
            self._palm_R = pg.palm_orientation(T_world_tool, world.handle, world.p_world_receiver_body,
                                               self.grasp_style.palm_roll_rad)
            self._palm_R_key = key
        return self._palm_R.copy()

    def pose_mocap(self, world) -> None:
        """The palm's and the finger segments' mocap bodies at the palm's pose and curl
        (skipped when neither changed since the last call). The segments' poses are one
        stacked matmul each for positions and rotations: per element the same products as
        ``R @ t`` and ``R @ R_seg`` (checked bit for bit)."""
        R, p = self.R_world_palm, self.p_world_palm
        key = (self.curl, *p.tolist(), *R.ravel().tolist())
        if key == self.mocap_key:
            return
        self.mocap_key = key
        pos, quat = self._mocap_views(world)
        pos[world._hand_mocap] = p
        q = np.zeros(4)
        mujoco.mju_mat2Quat(q, R.ravel())
        quat[world._hand_mocap] = q
        ids, t_segs, R_segs = self._segment_frames(world, self.curl)
        pos[ids] = np.matmul(R, t_segs)[..., 0] + p
        R_world_segs = np.matmul(R, R_segs).reshape(-1, 9)
        for i, R_seg in zip(ids.tolist(), R_world_segs):
            mujoco.mju_mat2Quat(q, R_seg)
            quat[i] = q

    def _mocap_views(self, world) -> tuple[Array, Array]:
        """``data.mocap_pos`` and ``data.mocap_quat``, viewed once (each attribute read makes
        a new view; these stay valid)."""
        views = getattr(self, "_mocap_view_cache", None)
        if views is None or views[0] is not world.data:
            views = self._mocap_view_cache = (world.data, world.data.mocap_pos, world.data.mocap_quat)
        return views[1], views[2]

    def _segment_frames(self, world, curl: float) -> tuple[NDArray[np.int64], Array, Array]:
        """The finger segments' mocap ids (S,), positions (S, 3, 1) and rotations (S, 3, 3) in
        the palm frame at ``curl`` (:func:`receiver.hand_chain_local`'s frames), kept for the
        last curl."""
        cached = getattr(self, "_segment_frames_cache", None)
        if cached is None or cached[0] != curl:
            _, frames = rx.hand_chain_local(curl)
            ids = np.array([world._seg_mocap[name] for name in frames], dtype=np.int64)
            t_segs = np.array([Ts[:3, 3] for Ts in frames.values()])[..., None]
            R_segs = np.array([Ts[:3, :3] for Ts in frames.values()])
            cached = self._segment_frames_cache = (curl, (ids, t_segs, R_segs))
        return cached[1]


def _receiver_state(name: str, doc: str, settable: bool = False) -> property:
    """A cell attribute that is its receiver's (``cell.receiver.<name>``)."""
    def get(self):
        return getattr(self.receiver, name)

    def put(self, value) -> None:
        setattr(self.receiver, name, value)

    return property(get, put if settable else None, doc=doc)


class ProxyReceiver:
    """The cell's side of its receiver (methods of :class:`~robot_handover.sim.cell.SimCell`,
    which holds the model, the data and ``receiver``, a :class:`ProxyHand`): it resets and
    steps the receiver, poses its hand in the scene, and keeps the receiver's names on the
    cell (``cell.p_world_palm`` is ``cell.receiver.p_world_palm``, and so on).

    The physical person's cell (``sim.person_cell``) holds a
    ``sim.person.physical_hand.PhysicalHand`` there instead, reset, stepped and observed
    the same way; it has the palm, rest, curl, push and close-hand names, not the proxy's
    behaviour, grasp style, expected handover or take."""

    behaviour = _receiver_state("behaviour", "The receiver's behaviour (a fault may swap it).", True)
    p_hand_rest = _receiver_state("p_hand_rest", "The receiver's resting palm (3,) [m].")
    p_world_palm = _receiver_state("p_world_palm", "The receiver's palm centre (3,) [m].", True)
    R_world_palm = _receiver_state("R_world_palm", "The receiver's palm frame (3, 3).", True)
    curl = _receiver_state("curl", "The receiver's finger curl [rad].", True)
    grasp_style = _receiver_state("grasp_style", "How the receiver takes a handle.")
    p_world_handover_expected = _receiver_state("p_world_handover_expected",
                                                "Where the receiver expects to take the tool (3,) [m].")
    _push = _receiver_state("push", "The receiver's push on the robot's wrist (3,) [N].", True)
    _close_hand = _receiver_state("close_hand", "Whether the receiver's hand closes.", True)
    _take_t0 = _receiver_state("take_t0", "When the receiver's take started [s], or None.")
    _take_force = _receiver_state("take_force", "The receiver's force on the tool (3,) [N].")

    def _reset_receiver(self, rng: np.random.Generator, seed: int) -> None:
        """The receiver for ``seed`` (:meth:`ProxyHand.reset`)."""
        self.receiver.reset(self, rng, seed)

    def receiver_hand(self) -> HandObservation:
        """The receiver's 21 hand keypoints as they are (:meth:`ProxyHand.observation`)."""
        return self.receiver.observation(self.time())

    def _receiver_tick(self) -> None:
        """One tick of the receiver (:meth:`ProxyHand.step`)."""
        self.receiver.step(self)

    @property
    def p_world_receiver_body(self) -> Array:
        """The receiver's upper body (3,) [m], the point the palm faces a handle from
        (``sim.person.proxy_grasp.palm_orientation``)."""
        return np.array([*self.config.scene.receiver_body_xy_m,
                         self.config.scene.table_height_m + RECEIVER_CHEST_ABOVE_TABLE_M])

    def _palm_orientation(self, T_world_tool: Array | None) -> Array:
        """The receiver's palm on the presented handle (:meth:`ProxyHand.palm_orientation`)."""
        return self.receiver.palm_orientation(self, T_world_tool)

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
        """The proxy hand's mocap bodies at the receiver's palm and curl (:meth:`ProxyHand.pose_mocap`;
        a cell with another hand leaves them)."""
        self.receiver.pose_mocap(self)

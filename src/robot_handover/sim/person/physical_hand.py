"""The physical person as the world steps it: the person's articulated hand in the MuJoCo
scene (``hand_model``), the person who moves it (``behaviour.Person``), and what its hand
carries (``load``).

:class:`PhysicalHand` is the receiver of ``sim.person_cell.PhysicalHandCell``, its own
object as the proxy receiver is (``sim.cell_receiver.ProxyHand``): the cell builds it into
the scene (:meth:`PhysicalHand.add_to`), resets it (:meth:`~PhysicalHand.reset` before the
scene settles, :meth:`~PhysicalHand.rest` after) and steps it once a control period,
``receiver.step(world)``. Each tick it gives the person only what a person sees and feels
(``behaviour.PersonSense``): the tool's pose, whether the robot presents and holds it, the
robot's geometry near the tool (the world's ``seen_giver_points``), its own palm pose and
the load in its hand; then it moves the hand's arm target, its fingers and their strength
as the person commands. The hand holds the tool only by its contacts: no weld to the tool,
no force on it.

The world (``world`` below) is the cell: its model and data, tool, configuration, clock
(``time()``, ``tick``, ``control_dt``), events, and its truths of the robot's hold and
presentation. Nothing here imports the robot's ``planning``, ``control`` or ``episode``.
"""

from __future__ import annotations

import mujoco
import numpy as np
from numpy.typing import NDArray

from robot_handover.geometry import clip_scalar, make_T
from robot_handover.signals import HandObservation
from robot_handover.sim.person import hand_model as hm
from robot_handover.sim.person.behaviour import Person, PersonCommand, PersonSense
from robot_handover.sim.person.handle import SeenHandle
from robot_handover.sim.person.load import HandLoad, hand_load
from robot_handover.sim.person.population import PersonProfile, make_profile

Array = NDArray[np.float64]
G = 9.81
#: Ticks between refreshes of what the person sees of the robot near the tool (50 ms).
SEE_GIVER_EVERY = 25
#: Keypoint order of :meth:`PhysicalHand.observation` (MediaPipe): body or site per keypoint.
KEYPOINTS = ("hand", "thbase", "thmiddle", "thdistal", "S_thtip",
             *(n for f in ("ff", "mf", "rf", "lf") for n in (f"{f}proximal", f"{f}middle", f"{f}distal", f"S_{f}tip")))
#: The person's upper body in the scene (``sim.scene``): a receiver body the robot must not touch.
TORSO_BODY = "receiver/torso"
#: Largest spacing of the points of the tool's surface the person sees [m].
SEEN_SURFACE_SPACING_M = 0.01
#: The person's states in which it has the tool or goes on with it (``Person.state``).
TAKING_STATES = ("take", "carry", "withdraw", "rest")


def person_profile(behaviour, seed: int) -> PersonProfile:
    """The person a cell is built with: ``behaviour`` itself when it is a
    :class:`PersonProfile`, else the profile it names (``population.PROFILES``; None is
    "typical") drawn from ``seed``'s own stream (``[seed, 14]``)."""
    if isinstance(behaviour, PersonProfile):
        return behaviour
    name = "typical" if behaviour is None else behaviour
    if not isinstance(name, str):
        raise TypeError(f"the physical hand's receiver is a profile or its name, got {type(behaviour).__name__}")
    return make_profile(name, np.random.default_rng([int(seed), 14]))


class PhysicalHand:
    """The physical person: its hand in the scene, its rules, its state.

    Attributes (world frame, SI units):
        profile: who the person is (``population.PersonProfile``).
        hand_spec: what :meth:`add_to` added to the scene (``hand_model.HandSpec``).
        person: the person's rules and state (``behaviour.Person``; after :meth:`rest`).
        p_hand_rest: the receiver's resting palm place drawn at :meth:`reset` (3,) [m]; the
            hand rests ``profile.rest_dz_m`` above it.
        p_world_palm, R_world_palm: the palm centre (3,) [m] and frame (3, 3) at the last tick.
        curl: the person's grasp synergy [0, 1]; close_hand: whether it closes the hand.
        push: its push on the robot's wrist (3,) [N] (none: it acts on the tool by contact).
        grasp_failure: why the hand could not hold, or None.
        tool_offered: the robot has presented the tool at least once since :meth:`rest`.
        body_ids, geom_ids: the receiver's bodies and the geoms the robot keeps clear of
            (the hand's and the torso's); hand_geom_ids: the hand's collision geoms.
    """

    def __init__(self, profile: PersonProfile) -> None:
        self.profile = profile
        self.model: mujoco.MjModel | None = None

    # ------------------------------------------------------------------ set-up
    def add_to(self, spec: mujoco.MjSpec, p_world_rest: Array) -> hm.HandSpec:
        """Build the person's hand into the scene ``spec``, its wrist at ``p_world_rest`` (3,) [m]."""
        self.hand_spec = hm.add_hand(spec, self.profile.side, self.profile.hand_length_m, list(p_world_rest))
        return self.hand_spec

    def _bind(self, world) -> None:
        """The hand's indices in the world's compiled model, and what the person sees of
        the tool: its handle (``handle.SeenHandle``) and its shape's convex hull."""
        m, hs = world.model, self.hand_spec
        self.model, self.data = m, world.data
        self._root = m.body(hm.ROOT_BODY).id
        self._root_q = m.jnt_qposadr[m.joint(hm.PREFIX + "free").id]
        self._root_v = m.jnt_dofadr[m.joint(hm.PREFIX + "free").id]
        self._wrist_mocap = m.body_mocapid[m.body(hm.WRIST_MOCAP).id]
        self.actuator_ids = np.array([m.actuator(a).id for a in hs.actuators])
        self._force_max = m.actuator_forcerange[self.actuator_ids, 1].copy()
        self.hand_geom_ids = frozenset(m.geom(g).id for g in hs.collision_geoms)
        self._tool_geoms = frozenset(world._tool_geoms)
        self._T_palm_root = np.linalg.inv(hs.T_root_palm)
        self._kp = [("site", m.site(hm.PREFIX + n).id) if n.startswith("S_") else
                    ("body", m.body(hm.ROOT_BODY if n == "hand" else hm.PREFIX + n).id) for n in KEYPOINTS]
        torso = m.body(TORSO_BODY).id
        self.body_ids = {m.body(b).id for b in hs.bodies} | {torso}
        self.geom_ids = np.array(sorted(self.hand_geom_ids | {g for g in range(m.ngeom) if m.geom_bodyid[g] == torso}))
        self.seen_handle = SeenHandle.of(world.tool)
        self._weight_n = world.tool.mass_kg * G
        # What the person sees of the tool's shape: its convex hull's vertices (N, 3) [m], tool frame.
        hull = world.tool.mesh().convex_hull
        self._tool_hull = np.asarray(hull.vertices, dtype=float)
        # ... and that hull's surface at points no more than SEEN_SURFACE_SPACING_M apart, what
        # the person's reach keeps clear of (``reach_path``).
        self._tool_surface = np.asarray(hull.subdivide_to_size(SEEN_SURFACE_SPACING_M).vertices, dtype=float)

    def reset(self, world, rng: np.random.Generator, seed: int) -> None:
        """Before the scene settles: the receiver's resting place drawn from ``rng`` (the
        draw the proxy receiver makes, ``sim.cell_receiver.ProxyHand.reset``)."""
        if self.model is None:
            self._bind(world)
        c = world.config
        self.p_hand_rest = np.asarray(c.hand_rest_m) + rng.uniform(-1, 1, 3) * np.asarray(c.hand_rest_range_m)

    def rest(self, world) -> None:
        """After the scene settled: the hand at rest, palm down, fingers toward the robot,
        open, and the person's rules from that rest."""
        pf = self.profile
        p_rest = self.p_hand_rest + np.array([0.0, 0.0, pf.rest_dz_m])
        y = np.array([-1.0, 0.0, 0.0]) if pf.side == "right" else np.array([1.0, 0.0, 0.0])
        z = np.array([0.0, 0.0, -1.0])
        T_rest = make_T(np.column_stack([np.cross(y, z), y, z]), p_rest)
        self.place(T_rest)
        self.person = Person(pf, self.seen_handle, self._weight_n, self.hand_spec.scale, T_rest,
                             world.p_world_receiver_body, world.control_dt, asks=world.config.person_asks,
                             tool_points=self._tool_hull, table_z=world.config.scene.table_height_m,
                             tool_surface=self._tool_surface)
        self._load_tick = -1
        self._load: HandLoad | None = None
        self._giver_points: Array | None = None
        self._n_person_events = 0
        self.grasp_failure: str | None = None
        self.tool_offered = False
        self.curl, self.close_hand, self.push = 0.0, False, np.zeros(3)
        self.R_world_palm, self.p_world_palm = T_rest[:3, :3].copy(), T_rest[:3, 3].copy()

    def place(self, T_world_palm: Array) -> None:
        """Teleport the hand (and its arm target) to a palm pose (4, 4), at rest and open."""
        m, d = self.model, self.data
        T = T_world_palm @ self._T_palm_root
        q = np.zeros(4)
        mujoco.mju_mat2Quat(q, T[:3, :3].ravel())
        d.mocap_pos[self._wrist_mocap], d.mocap_quat[self._wrist_mocap] = T[:3, 3], q
        d.qpos[self._root_q:self._root_q + 3], d.qpos[self._root_q + 3:self._root_q + 7] = T[:3, 3], q
        d.qvel[self._root_v:self._root_v + 6] = 0.0
        d.ctrl[self.actuator_ids] = hm.synergy_targets(0.0)
        mujoco.mj_forward(m, d)

    # ------------------------------------------------------------------ what the hand is and carries
    def palm_pose(self) -> Array:
        """The palm's pose now (4, 4), world (the hand's root body and ``HandSpec.T_root_palm``)."""
        d = self.data
        return make_T(d.xmat[self._root].reshape(3, 3), d.xpos[self._root]) @ self.hand_spec.T_root_palm

    def load(self, tick: int) -> HandLoad:
        """What the hand's contacts carry at the world's ``tick`` (computed once per tick)."""
        if self._load_tick != tick or self._load is None:
            self._load = hand_load(self.model, self.data, self.hand_geom_ids, self._tool_geoms)
            self._load_tick = tick
        return self._load

    def holds(self, tick: int) -> bool:
        """Opposing hand contacts carry at least half of the tool's weight."""
        return self.load(tick).holds(self._weight_n)

    def taking(self, tick: int) -> bool:
        """The person takes, has or goes on with the tool, or its hand holds it."""
        return self.person.state in TAKING_STATES or self.holds(tick)

    def observation(self, t: float) -> HandObservation:
        """The hand's 21 keypoints as they are at ``t`` [s] (the truth a hand tracker sees)."""
        d = self.data
        kp = np.array([d.site_xpos[i] if kind == "site" else d.xpos[i] for kind, i in self._kp])
        return HandObservation(t, kp, True)

    def grasp_location(self) -> dict | None:
        """Where the person chose to hold (tool frame): the palm pose (4, 4) and its
        coordinate along the person's handle axis [m] from the handle's origin; None before
        it chose."""
        g = self.person.grasp
        if g is None:
            return None
        return {"T_tool_palm": g.T_tool_palm.copy(), "t_along_m": g.t_along_m, "on_handle": g.on_handle}

    def summary(self) -> dict:
        """The person, for the episode's metrics."""
        pf = self.profile
        return {"receiver_hand": "physical", "receiver_profile": pf.name, "receiver_behaviour": pf.behaviour,
                "receiver_side": pf.side, "receiver_hand_length_m": pf.hand_length_m}

    # ------------------------------------------------------------------ the person's tick
    def step(self, world) -> None:
        """One tick of the person: what it senses, its command to the hand, and its events."""
        holding = world.truth_robot_holding()
        presenting = world.truth_presenting(holding)
        self.tool_offered |= presenting
        T_palm = self.palm_pose()
        sense = PersonSense(world.time(), world.truth_T_world_tool(), presenting, holding,
                            self._seen_giver(world, presenting), T_palm, self.load(world.tick),
                            world._tool_lifted(holding))
        self._follow(self.person.command(sense))
        self.R_world_palm, self.p_world_palm = T_palm[:3, :3].copy(), T_palm[:3, 3].copy()
        self._report(world, T_palm)

    def _seen_giver(self, world, presenting: bool) -> Array | None:
        """The robot near the tool as the person sees it (K, 3) [m], refreshed every
        ``SEE_GIVER_EVERY`` ticks while the tool is offered, while the person asks for it
        and while it reaches for it (it watches where its hand goes), until it closes in;
        None on the other ticks."""
        p = self.person
        watching = p.state in ("ask", "reach", "recoil") or (presenting and p.state == "wait")
        if watching and (self._giver_points is None or world.tick % SEE_GIVER_EVERY == 0):
            self._giver_points = world.seen_giver_points()
            return self._giver_points
        return None

    def _follow(self, cmd: PersonCommand) -> None:
        """The arm's wrist target at the commanded palm pose, the fingers toward the grasp
        synergy, their strength at the commanded share."""
        d, m = self.data, self.model
        T = cmd.T_world_palm_target @ self._T_palm_root
        q = np.zeros(4)
        mujoco.mju_mat2Quat(q, T[:3, :3].ravel())
        d.mocap_pos[self._wrist_mocap], d.mocap_quat[self._wrist_mocap] = T[:3, 3], q
        d.ctrl[self.actuator_ids] = hm.synergy_targets(cmd.closure)
        f = float(clip_scalar(cmd.effort, 0.0, 1.0)) * self._force_max
        m.actuator_forcerange[self.actuator_ids, 0], m.actuator_forcerange[self.actuator_ids, 1] = -f, f
        self.curl = float(cmd.closure)
        self.close_hand = cmd.closure > 0.0
        self.push = np.zeros(3)

    def _report(self, world, T_palm: Array) -> None:
        """The person's new events into the world's (a take and a let-go also as the
        receiver's), its first grasp failure, and the scene when it takes (the world keeps
        the first, ``record_grasp_moment``)."""
        p = self.person
        for t, name in p.events[self._n_person_events:]:
            world.events.append((t, name))
            if name == "person_take":
                world.events.append((t, "receiver_grasped"))
            elif name == "person_let-go":
                world.events.append((t, "receiver_let_go"))
        self._n_person_events = len(p.events)
        if p.grasp_failure and self.grasp_failure is None:
            self.grasp_failure = p.grasp_failure
        if p.state == "take" and p.grasp is not None:
            world._record_grasp_moment(T_palm)

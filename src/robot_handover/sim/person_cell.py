"""The cell with the physical receiver: the person's articulated hand (``sim.person``) in
place of the proxy palm. Selected by ``CellConfig.hand = "physical"`` (``sim.cell.make_cell``).

The proxy's bodies stay in the model (so the robot side of :class:`SimCell` is unchanged)
but neither collide nor show. The person's hand holds the tool only by its contacts: no
weld to the tool, no force on it. What the cell reports about the receiver comes from those
contacts: its load (:meth:`truth_receiver_load_n`, the contact forces on the tool) and
whether it holds (:meth:`truth_receiver_holds`: opposing contacts carrying at least half the
tool's weight). The cell gives the person what a person sees and feels
(``person.behaviour.PersonSense``): the tool's pose, whether the robot presents it, the
robot's geometry near the tool, its own hand pose and the load in its hand. When the hand
takes the tool the cell keeps the scene (``SimCell.receiver_grasp_moment``), against which
the eval layer measures where the robot's planner expected the hand.

The person is drawn once per cell, from its construction seed (``reset`` with another seed
keeps the same person and varies the rest).
"""

from __future__ import annotations

import mujoco
import numpy as np
from numpy.typing import NDArray

from robot_handover.geometry import clip_scalar, make_T
from robot_handover.signals import HandObservation
from robot_handover.sim.cell import CellConfig, SimCell
from robot_handover.sim.person import hand_model as hm
from robot_handover.sim.person.behaviour import Person, PersonSense
from robot_handover.sim.person.handle import SeenHandle
from robot_handover.sim.person.load import HandLoad, hand_load
from robot_handover.sim.person.population import PersonProfile, make_profile
from robot_handover.sim.scene import HAND_BODY
from robot_handover.tools.model import ToolModel

Array = NDArray[np.float64]
G = 9.81
#: Ticks between refreshes of what the person sees of the robot near the tool (50 ms).
SEE_GIVER_EVERY = 25
#: Keypoint order of ``receiver_hand`` (MediaPipe): body or site per keypoint.
_KEYPOINTS = ("hand", "thbase", "thmiddle", "thdistal", "S_thtip",
              *(n for f in ("ff", "mf", "rf", "lf") for n in (f"{f}proximal", f"{f}middle", f"{f}distal", f"S_{f}tip")))


class PhysicalHandCell(SimCell):
    """:class:`SimCell` whose receiver is the person's articulated hand.

    Args:
        behaviour: the person: a :class:`PersonProfile`, a profile name
            (``person.population.PROFILES``), or None for "typical".
    """

    def __init__(self, tool: ToolModel, config: CellConfig = CellConfig(), behaviour=None, seed: int = 0) -> None:
        if isinstance(behaviour, PersonProfile):
            self.profile = behaviour
        else:
            name = "typical" if behaviour is None else behaviour
            if not isinstance(name, str):
                raise TypeError(f"the physical hand's receiver is a profile or its name, got {type(behaviour).__name__}")
            self.profile = make_profile(name, np.random.default_rng([int(seed), 14]))
        self._person_ready = False
        super().__init__(tool, config, None, seed)

    # ------------------------------------------------------------------ set-up
    def _scene_spec(self, tool: ToolModel, config: CellConfig) -> mujoco.MjSpec:
        spec = super()._scene_spec(tool, config)
        for g in spec.geoms:
            if g.name.startswith("receiver/"):  # the proxy palm and finger segments
                g.contype, g.conaffinity, g.group = 0, 0, 5
                g.rgba = [0.0, 0.0, 0.0, 0.0]
        self.hand_spec = hm.add_hand(spec, self.profile.side, self.profile.hand_length_m, list(config.hand_rest_m))
        return spec

    def _init_person(self) -> None:
        m = self.model
        hs = self.hand_spec
        self._root = m.body(hm.ROOT_BODY).id
        self._root_q = m.jnt_qposadr[m.joint(hm.PREFIX + "free").id]
        self._root_v = m.jnt_dofadr[m.joint(hm.PREFIX + "free").id]
        self._wrist_mocap = m.body_mocapid[m.body(hm.WRIST_MOCAP).id]
        self._person_act = np.array([m.actuator(a).id for a in hs.actuators])
        self._person_force_max = m.actuator_forcerange[self._person_act, 1].copy()
        self._person_geoms = frozenset(m.geom(g).id for g in hs.collision_geoms)
        self._tool_geom_set = frozenset(self._tool_geoms)
        self._T_palm_root = np.linalg.inv(hs.T_root_palm)
        self._kp = [("site", m.site(hm.PREFIX + n).id) if n.startswith("S_") else
                    ("body", m.body(hm.ROOT_BODY if n == "hand" else hm.PREFIX + n).id) for n in _KEYPOINTS]
        person_bodies = {m.body(b).id for b in hs.bodies}
        torso = m.body("receiver/torso").id
        self._hand_bodies = person_bodies | {torso}
        self._hand_geoms = np.array(sorted(self._person_geoms | {g for g in range(m.ngeom) if m.geom_bodyid[g] == torso}))
        self.seen_handle = SeenHandle.of(self.tool)
        # What the person sees of the tool's shape: its convex hull's vertices (N, 3) [m], tool frame.
        self._tool_hull = np.asarray(self.tool.mesh().convex_hull.vertices, dtype=float)
        self._person_ready = True

    def reset(self, seed: int) -> None:
        """As :meth:`SimCell.reset`, then the person's hand at rest, open, and its rules."""
        super().reset(seed)
        if not self._person_ready:
            self._init_person()
        pf = self.profile
        p_rest = self.p_hand_rest + np.array([0.0, 0.0, pf.rest_dz_m])
        # At rest: palm down, fingers toward the robot.
        y = np.array([-1.0, 0.0, 0.0]) if pf.side == "right" else np.array([1.0, 0.0, 0.0])
        z = np.array([0.0, 0.0, -1.0])
        T_rest = make_T(np.column_stack([np.cross(y, z), y, z]), p_rest)
        self._place_hand(T_rest)
        self.person = Person(pf, self.seen_handle, self.tool.mass_kg * G, self.hand_spec.scale, T_rest,
                             self.p_world_receiver_body, self.control_dt, asks=self.config.person_asks,
                             tool_points=self._tool_hull, table_z=self.config.scene.table_height_m)
        self._load_tick = -1
        self._load: HandLoad | None = None
        self._giver_points: Array | None = None
        self._n_person_events = 0
        self.receiver_grasp_failure: str | None = None
        self._tool_was_lifted = False
        self.R_world_palm, self.p_world_palm = T_rest[:3, :3].copy(), T_rest[:3, 3].copy()

    def _place_hand(self, T_world_palm: Array) -> None:
        """Teleport the hand (and its arm target) to a palm pose, at rest and open."""
        m, d = self.model, self.data
        T = T_world_palm @ self._T_palm_root
        q = np.zeros(4)
        mujoco.mju_mat2Quat(q, T[:3, :3].ravel())
        d.mocap_pos[self._wrist_mocap], d.mocap_quat[self._wrist_mocap] = T[:3, 3], q
        d.qpos[self._root_q:self._root_q + 3], d.qpos[self._root_q + 3:self._root_q + 7] = T[:3, 3], q
        d.qvel[self._root_v:self._root_v + 6] = 0.0
        d.ctrl[self._person_act] = hm.synergy_targets(0.0)
        mujoco.mj_forward(m, d)

    def _set_hand_mocap(self) -> None:
        """The proxy's mocap bodies do not move: nothing of them collides or shows."""

    # ------------------------------------------------------------------ the person's tick
    def _palm_pose(self) -> Array:
        d = self.data
        return make_T(d.xmat[self._root].reshape(3, 3), d.xpos[self._root]) @ self.hand_spec.T_root_palm

    def hand_load(self) -> HandLoad:
        """What the hand's contacts carry now (computed once per tick)."""
        if self._load_tick != self.tick or self._load is None:
            self._load = hand_load(self.model, self.data, self._person_geoms, self._tool_geom_set)
            self._load_tick = self.tick
        return self._load

    def _receiver_tick(self) -> None:
        d = self.data
        holding = self.truth_robot_holding()
        presenting = self.truth_presenting(holding)
        self._tool_was_lifted |= presenting
        if (presenting or self.person.state == "ask") and self.person.state in ("wait", "ask", "reach") and (self._giver_points is None or self.tick % SEE_GIVER_EVERY == 0):
            self._giver_points = self.seen_giver_points()
            seen = self._giver_points
        else:
            seen = None
        T_palm = self._palm_pose()
        sense = PersonSense(self.time(), self.truth_T_world_tool(), presenting, holding, seen,
                            T_palm, self.hand_load(), self._tool_lifted(holding))
        cmd = self.person.command(sense)
        T = cmd.T_world_palm_target @ self._T_palm_root
        q = np.zeros(4)
        mujoco.mju_mat2Quat(q, T[:3, :3].ravel())
        d.mocap_pos[self._wrist_mocap], d.mocap_quat[self._wrist_mocap] = T[:3, 3], q
        d.ctrl[self._person_act] = hm.synergy_targets(cmd.closure)
        f = float(clip_scalar(cmd.effort, 0.0, 1.0)) * self._person_force_max
        self.model.actuator_forcerange[self._person_act, 0], self.model.actuator_forcerange[self._person_act, 1] = -f, f
        self.curl = float(cmd.closure)
        self._close_hand = cmd.closure > 0.0
        self._push = np.zeros(3)
        self.R_world_palm, self.p_world_palm = T_palm[:3, :3].copy(), T_palm[:3, 3].copy()
        for t, name in self.person.events[self._n_person_events:]:
            self.events.append((t, name))
            if name == "person_take":
                self.events.append((t, "receiver_grasped"))
            elif name == "person_let-go":
                self.events.append((t, "receiver_let_go"))
        self._n_person_events = len(self.person.events)
        if self.person.grasp_failure and self.receiver_grasp_failure is None:
            self.receiver_grasp_failure = self.person.grasp_failure
        if self.person.state == "take" and self.person.grasp is not None:
            self._record_grasp_moment(T_palm)

    def receiver_summary(self) -> dict:
        """The person, for the episode's metrics."""
        pf = self.profile
        return {"receiver_hand": "physical", "receiver_profile": pf.name, "receiver_behaviour": pf.behaviour,
                "receiver_side": pf.side, "receiver_hand_length_m": pf.hand_length_m}

    # ------------------------------------------------------------------ what the cell reports
    def receiver_hand(self) -> HandObservation:
        d = self.data
        kp = np.array([d.site_xpos[i] if kind == "site" else d.xpos[i] for kind, i in self._kp])
        return HandObservation(self.time(), kp, True)

    def truth_T_world_palm(self) -> Array:
        return self._palm_pose()

    def receiver_hand_geom_ids(self) -> frozenset[int]:
        """The person's hand's collision geoms (not the torso)."""
        return self._person_geoms

    def truth_receiver_load_n(self) -> Array:
        """Force the hand's contacts exert on the tool (3,) [N], world."""
        return self.hand_load().force_world_n.copy()

    def truth_receiver_holds(self) -> bool:
        """Opposing hand contacts carry at least half of the tool's weight."""
        return self.hand_load().holds(self.tool.mass_kg * G)

    def truth_receiver_taking(self) -> bool:
        return self.person.state in ("take", "carry", "withdraw", "rest") or self.truth_receiver_holds()

    def truth_tool_dropped(self) -> bool:
        """The tool fell: it lies on the floor, or, once the robot has lifted it, nobody
        holds it and its centre of mass is within 5 cm of its rest height on the table
        (it fell from the handover onto the table)."""
        if self.truth_tool_on_floor():
            return True
        low = self.tool_lift_m() < 0.05
        return self._tool_was_lifted and low and not self.truth_robot_holding() and not self.truth_receiver_holds()

    def truth_receiver_grasp_location(self) -> dict | None:
        """Where the person chose to hold (tool frame): the palm pose (4, 4) and its
        coordinate along the person's handle axis [m] from the handle's origin; None before
        it chose."""
        g = self.person.grasp
        if g is None:
            return None
        return {"T_tool_palm": g.T_tool_palm.copy(), "t_along_m": g.t_along_m, "on_handle": g.on_handle}

"""A bench for the physical receiver without the robot: a giver that holds the tool by a
stiff weld to a mocap body at its shaft, offers it still, and lets go when told (the weld
switched off). The person (``sim.person``) acts by its own rules on what the bench shows it."""

from __future__ import annotations

from dataclasses import dataclass, field

import mujoco
import numpy as np

from robot_handover.geometry import make_T
from robot_handover.sim.person import hand_model as hm
from robot_handover.sim.person.behaviour import Person, PersonSense
from robot_handover.sim.person.handle import SeenHandle
from robot_handover.sim.person.load import HandLoad, hand_load
from robot_handover.sim.person.population import PersonProfile
from robot_handover.sim.scene import SceneConfig, _add_tool
from robot_handover.tools.registry import get_tool

G = 9.81
P_HANDLE = np.array([0.5, 0.4, 1.0])
P_BODY = np.array([0.5, 0.95, 1.2])


@dataclass
class Rig:
    model: mujoco.MjModel
    data: mujoco.MjData
    person: Person
    hand: hm.HandSpec
    weight_n: float
    giver_points: np.ndarray
    log: list = field(default_factory=list)

    def __post_init__(self) -> None:
        m = self.model
        self.tool_body = m.body("tool").id
        self.root = m.body(hm.ROOT_BODY).id
        self.mocap = m.body_mocapid[m.body(hm.WRIST_MOCAP).id]
        self.acts = np.array([m.actuator(a).id for a in self.hand.actuators])
        self.fmax = m.actuator_forcerange[self.acts, 1].copy()
        self.hand_geoms = frozenset(m.geom(g).id for g in self.hand.collision_geoms)
        self.tool_geoms = frozenset(g for g in range(m.ngeom) if m.geom_bodyid[g] == self.tool_body)
        self.giver = m.equality("giver").id

    def T_world_tool(self) -> np.ndarray:
        d = self.data
        return make_T(d.xmat[self.tool_body].reshape(3, 3), d.xpos[self.tool_body])

    def T_world_palm(self) -> np.ndarray:
        d = self.data
        return make_T(d.xmat[self.root].reshape(3, 3), d.xpos[self.root]) @ self.hand.T_root_palm

    def load(self) -> HandLoad:
        return hand_load(self.model, self.data, self.hand_geoms, self.tool_geoms)

    def giver_holds(self) -> bool:
        return bool(self.data.eq_active[self.giver])

    def let_go(self) -> None:
        self.data.eq_active[self.giver] = 0

    def step(self) -> None:
        d = self.data
        holding = self.giver_holds()
        sense = PersonSense(float(d.time), self.T_world_tool(), holding, holding,
                            self.giver_points if holding else None, self.T_world_palm(), self.load())
        cmd = self.person.command(sense)
        T = cmd.T_world_palm_target @ np.linalg.inv(self.hand.T_root_palm)
        q = np.zeros(4)
        mujoco.mju_mat2Quat(q, T[:3, :3].ravel())
        d.mocap_pos[self.mocap], d.mocap_quat[self.mocap] = T[:3, 3], q
        d.ctrl[self.acts] = hm.synergy_targets(cmd.closure)
        f = float(np.clip(cmd.effort, 0.0, 1.0)) * self.fmax
        self.model.actuator_forcerange[self.acts, 0], self.model.actuator_forcerange[self.acts, 1] = -f, f
        mujoco.mj_step(self.model, d)

    def run_until(self, cond, t_max: float) -> bool:
        while self.data.time < t_max:
            self.step()
            if cond(self):
                return True
        return False


def make_rig(tool_name: str = "screwdriver", **profile) -> Rig:
    """The bench with ``tool_name`` held still, its handle's axis pointing at the person
    (world -y from the person's side: the giver's end away from the person) at 1 m height,
    and a person of ``PersonProfile(**profile)`` resting 30 cm away."""
    tool = get_tool(tool_name)
    h = SeenHandle.of(tool)
    a = np.array([0.0, -1.0, 0.0])
    v, c = np.cross(h.axis, a), float(np.dot(h.axis, a))
    K = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
    R = np.eye(3) + K + K @ K / (1.0 + c)
    p = P_HANDLE - R @ h.origin
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, R.ravel())
    spec = mujoco.MjSpec()
    spec.option.timestep = 0.002
    spec.worldbody.add_geom(name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[2, 2, 0.1])
    _add_tool(spec, tool, SceneConfig())
    body = next(b for b in spec.bodies if b.name == "tool")
    body.pos, body.quat = p.tolist(), q.tolist()
    giver = spec.worldbody.add_body(name="giver_hand", mocap=True, pos=p.tolist(), quat=q.tolist())
    weld = spec.add_equality(name="giver", type=mujoco.mjtEq.mjEQ_WELD, objtype=mujoco.mjtObj.mjOBJ_BODY,
                             name1="giver_hand", name2="tool")
    weld.data = np.array([0, 0, 0, 0, 0, 0, 1, 0, 0, 0, 1, 0], float)
    weld.solref = [0.004, 1.0]
    pf = PersonProfile(**{"reaction_s": 0.2, "reach_s": 1.1, "palm_roll_rad": 0.0, "grasp_fraction": 0.5, **profile})
    rest = P_HANDLE + np.array([0.0, 0.3, -0.05])
    hs = hm.add_hand(spec, pf.side, pf.hand_length_m, rest)
    m = spec.compile()
    d = mujoco.MjData(m)
    y = np.array([-1.0, 0.0, 0.0]) if pf.side == "right" else np.array([1.0, 0.0, 0.0])
    z = np.array([0.0, 0.0, -1.0])
    T_rest = make_T(np.column_stack([np.cross(y, z), y, z]), rest)
    Tr = T_rest @ np.linalg.inv(hs.T_root_palm)
    mujoco.mju_mat2Quat(q, Tr[:3, :3].ravel())
    ja = m.jnt_qposadr[m.joint(hm.PREFIX + "free").id]
    d.qpos[ja:ja + 3], d.qpos[ja + 3:ja + 7] = Tr[:3, 3], q
    mid = m.body_mocapid[m.body(hm.WRIST_MOCAP).id]
    d.mocap_pos[mid], d.mocap_quat[mid] = Tr[:3, 3], q
    mujoco.mj_forward(m, d)
    # What the person sees of the giver: its fingers 3 cm beyond the handle's functional end.
    giver_pts = (h.origin + h.axis * (h.t_hi_m + 0.03) + np.array([[0, 0, 0.0], [0, 0.01, 0], [0, -0.01, 0]])) @ R.T + p
    person = Person(pf, h, tool.mass_kg * G, hs.scale, T_rest, P_BODY,
                    tool_points=np.asarray(tool.mesh().convex_hull.vertices, float))
    return Rig(m, d, person, hs, tool.mass_kg * G, giver_pts)

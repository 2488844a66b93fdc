"""Run scripted demonstrations in MuJoCo and record them as :class:`Demonstration` values (layer 8).

Per demonstration: build the scene around the drawn manipulandum pose, let the
manipulandum settle, then drive the mocap target along the script at the
simulation step (2 ms), recording every ``record_every`` steps the tool pose,
the manipulandum pose, and at *every* step the tool-manipulandum contacts from
MuJoCo's contact list (``data.contact``), each mapped into the tool frame and
attributed to the nearest recorded sample (a hammer's knock lasts a few ms).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import mujoco
import numpy as np

from robot_handover.geometry.transforms import R_to_quat, make_T
from robot_handover.sim.demonstrations.scenes import MANIP_BODY, TARGET_BODY, TOOL_BODY, Scene, build_scene
from robot_handover.sim.demonstrations.scripts import DemoVariation, Script, make_script
from robot_handover.skills.tasks import get_task
from robot_handover.skills.types import Demonstration
from robot_handover.tools.model import ToolModel


@dataclass(frozen=True)
class DemoConfig:
    """How demonstrations are recorded.

    Attributes:
        n_demos: demonstrations per tool (paper 000 §III: "twenty demonstrations per tool
            in simulation").
        seed: seed of every random choice.
        timestep_s: simulation step [s] (the project's 500 Hz control period).
        record_every: record one sample every this many steps (10 -> 50 Hz).
        settle_s: time the manipulandum settles before the script starts [s].
        n_particles: particles in the pot (stir).
        variation: amounts of variation between demonstrations.
    """

    n_demos: int = 20
    seed: int = 0
    timestep_s: float = 0.002
    record_every: int = 10
    settle_s: float = 0.3
    n_particles: int = 18
    variation: DemoVariation = DemoVariation()

    def __post_init__(self) -> None:
        if self.n_demos < 1:
            raise ValueError(f"n_demos must be >= 1, got {self.n_demos}")
        if self.record_every < 1:
            raise ValueError(f"record_every must be >= 1, got {self.record_every}")


def _body_T(data: mujoco.MjData, bid: int) -> np.ndarray:
    return make_T(data.xmat[bid].reshape(3, 3), data.xpos[bid])


class _Driver:
    """A scene's MuJoCo state and the ids that driving and recording it need."""

    def __init__(self, scene: Scene):
        m = scene.model
        self.scene, self.m, self.d = scene, m, mujoco.MjData(m)
        self.tool_bid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, TOOL_BODY)
        self.target_mocap = m.body_mocapid[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, TARGET_BODY)]
        self.manip_bid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, MANIP_BODY)
        self.free_adr = m.jnt_qposadr[m.body_jntadr[self.tool_bid]]

    def set_target(self, T: np.ndarray) -> None:
        """Put the mocap target (the tool's weld partner) at the pose ``T`` (4, 4)."""
        self.d.mocap_pos[self.target_mocap] = T[:3, 3]
        self.d.mocap_quat[self.target_mocap] = R_to_quat(T[:3, :3])

    def settle(self, T0: np.ndarray, settle_s: float, timestep_s: float) -> None:
        """Start the tool (and its target) at ``T0`` (4, 4) and let the manipulandum settle."""
        self.set_target(T0)
        a = self.free_adr
        self.d.qpos[a : a + 3] = T0[:3, 3]
        self.d.qpos[a + 3 : a + 7] = R_to_quat(T0[:3, :3])
        mujoco.mj_forward(self.m, self.d)
        for _ in range(int(round(settle_s / timestep_s))):
            mujoco.mj_step(self.m, self.d)

    def tool_T(self) -> np.ndarray:
        return _body_T(self.d, self.tool_bid)

    def manip_T(self) -> np.ndarray:
        """The manipulandum frame (4, 4) now (the start pose for a static one)."""
        if self.manip_bid < 0:
            return self.scene.T_world_manip0
        return _body_T(self.d, self.manip_bid) @ self.scene.manip_body_frame_offset

    def contacts_tool(self, T_wt: np.ndarray) -> list[np.ndarray]:
        """The tool-manipulandum contacts touching now, in the tool frame at ``T_wt`` (4, 4)
        (3,) [m], in MuJoCo's contact order."""
        tool_geoms, manip_geoms = self.scene.tool_geom_ids, self.scene.manip_geom_ids
        out = []
        for i in range(self.d.ncon):
            c = self.d.contact[i]
            g1, g2 = int(c.geom1), int(c.geom2)
            if (g1 in tool_geoms and g2 in manip_geoms) or (g2 in tool_geoms and g1 in manip_geoms):
                if c.dist > 0.001:  # a contact candidate within margin, not touching
                    continue
                out.append(T_wt[:3, :3].T @ (np.asarray(c.pos) - T_wt[:3, 3]))
        return out


@dataclass
class _Recording:
    """What a demonstration recorded: sample times (K,) [s], tool and manipulandum poses
    (K of (4, 4)), and each contact's sample index and tool-frame point (3,) [m]."""

    t_s: list[float] = field(default_factory=list)
    T_tool: list[np.ndarray] = field(default_factory=list)
    T_manip: list[np.ndarray] = field(default_factory=list)
    contact_frame: list[int] = field(default_factory=list)
    p_contact: list[np.ndarray] = field(default_factory=list)


def _run_script(drv: _Driver, script: Script, cfg: DemoConfig) -> _Recording:
    """Drive the target along the script at every step, sample every ``record_every`` steps
    and attribute every step's contacts to the nearest sample."""
    rec = _Recording()
    n_steps = int(np.ceil(script.duration_s / cfg.timestep_s))
    for k in range(n_steps + 1):
        t = k * cfg.timestep_s
        drv.set_target(script.pose_at(t))
        mujoco.mj_step(drv.m, drv.d)
        T_wt = drv.tool_T()
        if k % cfg.record_every == 0:
            rec.t_s.append(t)
            rec.T_tool.append(T_wt)
            rec.T_manip.append(drv.manip_T())
        frame = int(round(k / cfg.record_every))
        for p_tool in drv.contacts_tool(T_wt):
            rec.contact_frame.append(frame)
            rec.p_contact.append(p_tool)
    return rec


def record_demonstration(task: str, tool: ToolModel, index: int, rng: np.random.Generator, cfg: DemoConfig) -> Demonstration:
    """Record one demonstration of ``task`` with ``tool``."""
    spec = get_task(task)
    script = make_script(task, tool, index, rng, cfg.variation)
    scene = build_scene(tool, spec.manipulandum, script.T_world_manip, rng, cfg.n_particles, cfg.timestep_s)
    drv = _Driver(scene)
    drv.settle(script.pose_at(0.0), cfg.settle_s, cfg.timestep_s)
    rec = _run_script(drv, script, cfg)
    c_frame_arr = np.minimum(np.asarray(rec.contact_frame, dtype=np.int64), len(rec.t_s) - 1)
    return Demonstration(
        task=task,
        tool_name=tool.name,
        manipulandum_name=spec.manipulandum + ("_wall" if script.params.get("wall") else ""),
        t_s=np.asarray(rec.t_s),
        T_world_tool=np.stack(rec.T_tool),
        T_world_manip=np.stack(rec.T_manip),
        contact_frame=c_frame_arr,
        p_tool_contact=np.asarray(rec.p_contact, dtype=float).reshape(-1, 3),
        is_container=scene.is_container,
        params=dict(script.params),
    )


def record_demonstrations(task: str, tool: ToolModel, cfg: DemoConfig | None = None) -> list[Demonstration]:
    """``cfg.n_demos`` seeded demonstrations of ``task`` with ``tool`` (default: 20)."""
    cfg = cfg or DemoConfig()
    get_task(task)
    rng = np.random.default_rng(cfg.seed)
    return [record_demonstration(task, tool, i, rng, cfg) for i in range(cfg.n_demos)]


__all__ = ["DemoConfig", "record_demonstration", "record_demonstrations"]

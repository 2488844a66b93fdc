"""Run scripted demonstrations in MuJoCo and record them as :class:`Demonstration` values (layer 8).

Per demonstration: build the scene around the drawn manipulandum pose, let the
manipulandum settle, then drive the mocap target along the script at the
simulation step (2 ms), recording every ``record_every`` steps the tool pose,
the manipulandum pose, and at *every* step the tool-manipulandum contacts from
MuJoCo's contact list (``data.contact``), each mapped into the tool frame and
attributed to the nearest recorded sample (a hammer's knock lasts a few ms).
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from robot_handover.geometry.transforms import R_to_quat, make_T
from robot_handover.sim.demonstrations.scenes import MANIP_BODY, TARGET_BODY, TOOL_BODY, build_scene
from robot_handover.sim.demonstrations.scripts import DemoVariation, make_script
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


def record_demonstration(task: str, tool: ToolModel, index: int, rng: np.random.Generator, cfg: DemoConfig) -> Demonstration:
    """Record one demonstration of ``task`` with ``tool``."""
    spec = get_task(task)
    script = make_script(task, tool, index, rng, cfg.variation)
    scene = build_scene(tool, spec.manipulandum, script.T_world_manip, rng, cfg.n_particles, cfg.timestep_s)
    m = scene.model
    d = mujoco.MjData(m)
    tool_bid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, TOOL_BODY)
    target_mocap = m.body_mocapid[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, TARGET_BODY)]
    manip_bid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, MANIP_BODY)
    free_adr = m.jnt_qposadr[m.body_jntadr[tool_bid]]

    def set_target(T: np.ndarray) -> None:
        d.mocap_pos[target_mocap] = T[:3, 3]
        d.mocap_quat[target_mocap] = R_to_quat(T[:3, :3])

    T0 = script.pose_at(0.0)
    set_target(T0)
    d.qpos[free_adr : free_adr + 3] = T0[:3, 3]
    d.qpos[free_adr + 3 : free_adr + 7] = R_to_quat(T0[:3, :3])
    mujoco.mj_forward(m, d)
    for _ in range(int(round(cfg.settle_s / cfg.timestep_s))):
        mujoco.mj_step(m, d)

    def manip_T() -> np.ndarray:
        if manip_bid < 0:
            return scene.T_world_manip0
        return _body_T(d, manip_bid) @ scene.manip_body_frame_offset

    n_steps = int(np.ceil(script.duration_s / cfg.timestep_s))
    ts, T_tool, T_manip, c_frame, c_pts = [], [], [], [], []
    tool_geoms, manip_geoms = scene.tool_geom_ids, scene.manip_geom_ids
    for k in range(n_steps + 1):
        t = k * cfg.timestep_s
        set_target(script.pose_at(t))
        mujoco.mj_step(m, d)
        T_wt = _body_T(d, tool_bid)
        if k % cfg.record_every == 0:
            ts.append(t)
            T_tool.append(T_wt)
            T_manip.append(manip_T())
        frame = int(round(k / cfg.record_every))
        for i in range(d.ncon):
            c = d.contact[i]
            g1, g2 = int(c.geom1), int(c.geom2)
            if (g1 in tool_geoms and g2 in manip_geoms) or (g2 in tool_geoms and g1 in manip_geoms):
                if c.dist > 0.001:  # a contact candidate within margin, not touching
                    continue
                p_tool = T_wt[:3, :3].T @ (np.asarray(c.pos) - T_wt[:3, 3])
                c_frame.append(frame)
                c_pts.append(p_tool)
    n_rec = len(ts)
    c_frame_arr = np.minimum(np.asarray(c_frame, dtype=np.int64), n_rec - 1)
    return Demonstration(
        task=task,
        tool_name=tool.name,
        manipulandum_name=spec.manipulandum + ("_wall" if script.params.get("wall") else ""),
        t_s=np.asarray(ts),
        T_world_tool=np.stack(T_tool),
        T_world_manip=np.stack(T_manip),
        contact_frame=c_frame_arr,
        p_tool_contact=np.asarray(c_pts, dtype=float).reshape(-1, 3),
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

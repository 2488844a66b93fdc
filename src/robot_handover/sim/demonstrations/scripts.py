"""Scripted demonstrators: how a person would move the source tool through each task (layer 8).

A script is a piecewise motion of the tool frame in the world (the common frame of
:mod:`robot_handover.sim.world`: the manipulandum is placed on the demonstration table, whose
top is at :data:`~robot_handover.sim.demonstrations.scenes.TABLE_TOP_Z_M`), built around a
*use point* on the tool's functional part (spoon bowl centre, spatula blade centre,
knife edge, hammer face, screwdriver tip) and the task's nominal *start-of-use
pose*:

1. hover: start 6 cm back from the start-of-use pose along the approach direction;
2. approach: straight line to the start-of-use pose (min-jerk);
3. effective motion: the task (stir circles, push, press and saw, three knocks, turn);
4. withdrawal: straight back 6 cm (min-jerk).

Variation per demonstration (the paper says only "twenty demonstrations per tool
in simulation"; these amounts are chosen to be what a careful person does):

* manipulandum pose: position +-2 cm, yaw per task (block +-30 deg, soft block
  +-60 deg, others free), the screw alternately in a table and in a wall with
  +-8 deg tilt;
* start-of-use pose: position noise 2 mm (std per axis), orientation noise 1.5 deg
  (std per axis of the rotation vector);
* the symmetry choice: the hammer's direction about the nail and the spoon's
  phase on the circle spread over 2 pi (golden-ratio sequence + 10 deg noise), the
  screwdriver's way into the slot 0 or pi (alternating in pairs);
* speed: all durations scaled by U(0.8, 1.25);
* tremor: 0.5 mm sinusoidal wobble of the held tool at 3-6 Hz, random phase.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np
from numpy.typing import NDArray

from robot_handover.geometry.transforms import R_from_axis_angle, make_T, min_jerk, so3_exp
from robot_handover.sim.demonstrations.scenes import TABLE_TOP_Z_M
from robot_handover.tools.model import ToolModel

Array = NDArray[np.float64]

#: Hover / withdrawal distance [m].
HOVER_M = 0.06


@dataclass(frozen=True)
class DemoVariation:
    """Amounts of variation between demonstrations (see module docstring).

    Attributes:
        manip_position_m: half-range of the manipulandum position offset [m].
        start_position_std_m: start-of-use position noise (std per axis) [m].
        start_orientation_std_rad: start-of-use orientation noise (std per axis) [rad].
        speed_range: (lo, hi) factor on all durations.
        tremor_m: tremor amplitude [m].
    """

    manip_position_m: float = 0.02
    start_position_std_m: float = 0.002
    start_orientation_std_rad: float = float(np.deg2rad(1.5))
    speed_range: tuple[float, float] = (0.8, 1.25)
    tremor_m: float = 0.0005


@dataclass(frozen=True, eq=False)
class Script:
    """A scripted demonstration.

    Attributes:
        T_world_manip: manipulandum frame (4, 4) for the scene.
        duration_s: total duration [s].
        pose_at: t [s] -> T_world_tool target (4, 4).
        params: the variation drawn.
    """

    T_world_manip: Array
    duration_s: float
    pose_at: Callable[[float], Array]
    params: dict[str, float]


def _functional_bounds(tool: ToolModel) -> Array:
    parts = tool.parts_with_role("functional")
    if not parts:
        raise ValueError(f"tool {tool.name!r} has no part with role 'functional'; a demonstrator needs one")
    v = np.vstack([p.mesh.vertices for p in parts])
    return np.vstack([v.min(axis=0), v.max(axis=0)])


def use_point_tool(task: str, tool: ToolModel) -> Array:
    """The point of the tool (3,) [m, tool frame] the script puts on the manipulandum."""
    b = _functional_bounds(tool)
    c = b.mean(axis=0)
    v = np.vstack([p.mesh.vertices for p in tool.parts_with_role("functional")])
    if task in ("stir", "push"):
        return c
    if task == "cut":  # on the edge (-y side), at the blade's middle
        near = v[np.abs(v[:, 0] - c[0]) < 0.25 * (b[1, 0] - b[0, 0])]
        return np.array([c[0], near[:, 1].min(), c[2]])
    if task == "knock":  # the centre of the head's -y face
        return np.array([c[0], b[0, 1], c[2]])
    if task == "screw":  # the tip's end
        return np.array([b[1, 0], c[1], c[2]])
    raise ValueError(f"no demonstrator for task {task!r}")


def _place(R_world_tool: Array, p_world_use: Array, p_tool_use: Array) -> Array:
    """Tool pose whose use point ``p_tool_use`` sits at ``p_world_use``."""
    return make_T(R_world_tool, p_world_use - R_world_tool @ p_tool_use)


def _spread_angle(index: int, rng: np.random.Generator, noise_rad: float = float(np.deg2rad(10.0))) -> float:
    """A direction [rad] for demonstration ``index`` that, over the set, covers the circle evenly
    (golden-ratio sequence plus noise): a demonstrator asked to show a task that works from
    any direction shows several directions, not twenty random ones."""
    golden = (np.sqrt(5.0) - 1.0) / 2.0
    a = 2 * np.pi * ((index * golden) % 1.0) - np.pi + rng.normal(0.0, noise_rad)
    return float((a + np.pi) % (2 * np.pi) - np.pi)


def _on_table(x: float, y: float, height_m: float) -> Array:
    """The world point (3,) [m] at (``x``, ``y``), ``height_m`` above the table top."""
    return np.array([x, y, TABLE_TOP_Z_M + height_m])


def _yaw(a: float) -> Array:
    return R_from_axis_angle([0, 0, 1], a)


def _lerp_T(T0: Array, T1: Array, s: float) -> Array:
    """Straight-line interpolation of position, same rotation (approach/withdrawal are translations)."""
    out = T1.copy()
    out[:3, 3] = (1 - s) * T0[:3, 3] + s * T1[:3, 3]
    return out


def _noise_rotation(rng: np.random.Generator, std_rad: float) -> Array:
    return so3_exp(rng.normal(0.0, std_rad, 3))


@dataclass(frozen=True, eq=False)
class _Draw:
    """What every demonstration draws first (in this order), whatever its task.

    Attributes:
        p_use: the tool's use point (3,) [m, tool frame].
        speed: factor on all durations.
        dp: manipulandum position offset (3,) [m] (none in height).
        R_noise: start-of-use orientation noise (3, 3).
        p_noise: start-of-use position noise (3,) [m].
    """

    p_use: Array
    speed: float
    dp: Array
    R_noise: Array
    p_noise: Array


@dataclass(frozen=True, eq=False)
class _Motion:
    """A task's effective motion.

    Attributes:
        T_world_manip: manipulandum frame (4, 4).
        effective: s in [0, 1] -> T_world_tool (4, 4) along the effective motion.
        duration_s: its duration [s].
        approach_dir: unit direction (3,) back from the start of use to the hover pose.
        params: the task's own variation drawn (e.g. its symmetry angle).
    """

    T_world_manip: Array
    effective: Callable[[float], Array]
    duration_s: float
    approach_dir: Array
    params: dict[str, float]


def _draw(task: str, tool: ToolModel, rng: np.random.Generator, var: DemoVariation) -> _Draw:
    """The use point and the variation common to all tasks (speed, manipulandum offset,
    start-of-use noise); raises ValueError for a task without a demonstrator."""
    p_use = use_point_tool(task, tool)
    speed = float(rng.uniform(*var.speed_range))
    dp = rng.uniform(-var.manip_position_m, var.manip_position_m, 3) * [1, 1, 0]
    R_noise = _noise_rotation(rng, var.start_orientation_std_rad)
    p_noise = rng.normal(0.0, var.start_position_std_m, 3)
    return _Draw(p_use, speed, dp, R_noise, p_noise)


def _stir(v: _Draw, index: int, rng: np.random.Generator) -> _Motion:
    """One and a half circles in the pot, the tool vertical, started at a spread phase."""
    yaw_m = float(rng.uniform(-np.pi, np.pi))
    T_wm = make_T(_yaw(yaw_m), _on_table(0.45, 0.0, 0.0) + v.dp)
    phi0 = yaw_m + _spread_angle(index, rng)  # spread relative to the pot
    R_base = np.column_stack([[0, 0, -1.0], [-1.0, 0, 0], [0, 1.0, 0]])  # x down, z tangent
    r_c, h = 0.05, 0.045
    centre = T_wm[:3, 3]

    def effective(s: float) -> Array:
        phi = phi0 + 3 * np.pi * s
        R = _yaw(phi) @ v.R_noise @ R_base
        return _place(R, centre + _yaw(phi) @ [r_c, 0, h] + v.p_noise, v.p_use)

    return _Motion(T_wm, effective, 3.0 * v.speed, np.array([0, 0, 1.0]), {"symmetry_angle_rad": phi0})


def _push(v: _Draw, index: int, rng: np.random.Generator) -> _Motion:
    """The blade tilted 35 deg pushes the block 15 cm along +x."""
    T_wm = make_T(_yaw(np.deg2rad(rng.uniform(-30, 30))), _on_table(0.45, 0.0, 0.0) + v.dp)
    a = np.deg2rad(35.0)
    R = v.R_noise @ np.column_stack([[np.sin(a), 0, -np.cos(a)], [0, 1.0, 0], [np.cos(a), 0, np.sin(a)]])
    p0 = T_wm[:3, 3] + np.array([-0.075, 0, 0.045]) + v.p_noise

    def effective(s: float) -> Array:
        return _place(R, p0 + [0.15 * min_jerk(s), 0, 0], v.p_use)

    approach_dir = np.array([-1.0, 0, 0.3]) / np.linalg.norm([-1.0, 0, 0.3])
    return _Motion(T_wm, effective, 1.5 * v.speed, approach_dir, {})


def _cut(v: _Draw, index: int, rng: np.random.Generator) -> _Motion:
    """The edge presses 2 mm into the soft block, then saws along its line."""
    T_wm = make_T(_yaw(np.deg2rad(rng.uniform(-60, 60))), _on_table(0.45, 0.0, 0.05) + v.dp)
    R_mt = np.column_stack([[1.0, 0, 0], [0, 0, 1.0], [0, -1.0, 0]])  # edge (-y) down, along the line
    R = T_wm[:3, :3] @ v.R_noise @ R_mt
    x0 = float(rng.uniform(-0.01, 0.01))

    def effective(s: float) -> Array:
        depth = 0.012 * min_jerk(min(1.0, s / 0.2))  # 2 mm into the soft block
        saw = 0.025 * np.sin(2 * np.pi * 2 * max(0.0, s - 0.2) / 0.8)
        p_m = np.array([x0 + saw, 0.0, 0.01 - depth]) + v.p_noise * [1, 1, 0]  # the hand feels the top
        return _place(R, T_wm[:3, :3] @ p_m + T_wm[:3, 3], v.p_use)

    return _Motion(T_wm, effective, 3.0 * v.speed, T_wm[:3, :3] @ [0, 0, 1.0], {})


def _knock(v: _Draw, index: int, rng: np.random.Generator) -> _Motion:
    """Three knocks on the nail, the hammer swung about a pivot 30 cm behind its head."""
    yaw_m = float(rng.uniform(-np.pi, np.pi))
    T_wm = make_T(_yaw(yaw_m), _on_table(0.45, 0.0, 0.03) + v.dp)
    psi = yaw_m + _spread_angle(index, rng)  # spread relative to the nail
    x = np.array([np.cos(psi), np.sin(psi), 0.0])
    R0 = v.R_noise @ np.column_stack([x, [0, 0, 1.0], np.cross(x, [0, 0, 1.0])])
    lever = 0.30
    p_noise = v.p_noise * [1, 1, 0]  # the demonstrator aims at the head: no height error
    pivot = T_wm[:3, 3] - lever * x + p_noise
    beta_up, beta_over = np.arctan2(0.05, lever), np.arctan2(0.004, lever)
    axis = np.cross(x, [0, 0, 1.0])  # rotating about it by +beta lifts the head
    T_contact = _place(R0, T_wm[:3, 3] + p_noise, v.p_use)

    def swing(beta: float) -> Array:
        R = R_from_axis_angle(axis, -beta)  # sign: positive beta lifts the head (checked below)
        T = np.eye(4)
        T[:3, :3] = R
        T[:3, 3] = pivot - R @ pivot
        return T @ T_contact

    # Make "positive beta lifts the head" true whatever the handedness of ``axis``.
    if (swing(0.1) @ np.append(v.p_use, 1))[2] < (T_contact @ np.append(v.p_use, 1))[2]:
        axis = -axis

    def effective(s: float) -> Array:
        k = s * 3.0
        ph = k - np.floor(k) if s < 1.0 else 0.0
        beta = beta_up - (beta_up + beta_over) * np.sin(np.pi * ph) ** 2
        return swing(beta)

    return _Motion(T_wm, effective, 3 * 0.7 * v.speed, np.array([0, 0, 1.0]), {"symmetry_angle_rad": psi})


def _screw(v: _Draw, index: int, rng: np.random.Generator) -> _Motion:
    """Three quarters of a turn of a screw in a table or (odd ``index``) in a wall."""
    wall = index % 2 == 1
    tilt = _noise_rotation(rng, np.deg2rad(8.0) / np.sqrt(2))  # ~8 deg total tilt
    spin = _yaw(rng.uniform(-np.pi, np.pi))
    if wall:  # axis out of a wall at x = 0.55, 0.2 m above the table, pointing back toward -x
        R_mount = np.column_stack([[0, 0, 1.0], [0, 1.0, 0], [-1.0, 0, 0]])
        T_wm = make_T(tilt @ R_mount @ spin, _on_table(0.55, 0.0, 0.2) + v.dp * [0, 1, 0])
    else:
        T_wm = make_T(tilt @ spin, _on_table(0.45, 0.0, 0.012) + v.dp)
    way = np.pi * ((index // 2) % 2)  # both ways, independent of table/wall
    R_mt = _yaw(way) @ v.R_noise @ np.column_stack([[0, 0, -1.0], [1.0, 0, 0], [0, -1.0, 0]])
    turn = -1.5 * np.pi
    p_m0 = np.array([0.0, 0.0, -0.0015]) + v.p_noise * [1, 1, 0.2]

    def effective(s: float) -> Array:
        Rz = _yaw(turn * min_jerk(s))
        return T_wm @ _place(Rz @ R_mt, Rz @ p_m0, v.p_use)

    params = {"wall": float(wall), "symmetry_angle_rad": way}
    return _Motion(T_wm, effective, 2.5 * v.speed, T_wm[:3, :3] @ [0, 0, 1.0], params)


#: The effective motion of each task: (common draw, demonstration index, rng) -> motion.
_MOTIONS: dict[str, Callable[[_Draw, int, np.random.Generator], _Motion]] = {
    "stir": _stir, "push": _push, "cut": _cut, "knock": _knock, "screw": _screw,
}


def _script(motion: _Motion, speed: float, rng: np.random.Generator, var: DemoVariation) -> Script:
    """Hover, approach, the effective motion, withdrawal and hover again, with the tremor
    (its frequencies and phases drawn last)."""
    effective, t_eff, approach_dir = motion.effective, motion.duration_s, motion.approach_dir
    t_app, t_wd = 0.5 * speed, 0.4 * speed
    T_start = effective(0.0)
    T_end = effective(1.0)
    T_hover = T_start.copy()
    T_hover[:3, 3] += HOVER_M * approach_dir
    T_away = T_end.copy()
    T_away[:3, 3] += HOVER_M * approach_dir
    t_hold = 0.2
    f_tremor = rng.uniform(3.0, 6.0, 3)
    ph_tremor = rng.uniform(0, 2 * np.pi, 3)
    durations = (t_hold, t_app, t_eff, t_wd, t_hold)
    total = float(sum(durations))

    def pose_at(t: float) -> Array:
        if t < t_hold:
            T = T_hover
        elif t < t_hold + t_app:
            T = _lerp_T(T_hover, T_start, float(min_jerk((t - t_hold) / t_app)))
        elif t < t_hold + t_app + t_eff:
            T = effective((t - t_hold - t_app) / t_eff)
        elif t < t_hold + t_app + t_eff + t_wd:
            T = _lerp_T(T_end, T_away, float(min_jerk((t - t_hold - t_app - t_eff) / t_wd)))
        else:
            T = T_away
        T = T.copy()
        T[:3, 3] += var.tremor_m * np.sin(2 * np.pi * f_tremor * t + ph_tremor)
        return T

    params = {"speed_scale": speed, **motion.params}
    return Script(T_world_manip=motion.T_world_manip, duration_s=total, pose_at=pose_at, params=params)


def make_script(task: str, tool: ToolModel, index: int, rng: np.random.Generator, var: DemoVariation) -> Script:
    """Draw one demonstration of ``task`` with ``tool`` (``index`` alternates table/wall screws)."""
    v = _draw(task, tool, rng, var)
    if task not in _MOTIONS:
        raise ValueError(f"no demonstrator for task {task!r}")
    return _script(_MOTIONS[task](v, index, rng), v.speed, rng, var)

"""Knowing that a tool is needed: constrained kinematics and the cascaded search of eq 6 (paper 004 §II-C).

``f_con(q, l, Delta)`` (eq 3) is the arm's forward kinematics with the joint limits
``Omega_q`` enforced by the IK solver (it clamps to the limits) and the task-space
constraint ``Omega_X`` of a channel checked against the hand's width. The cascaded search
(eq 6): ``q_min`` minimises ``J = alpha ||f_con(q) - p||^2`` without a tool (the IK's
damped least-squares iteration converges to the least task error when the target is out
of reach, i.e. the robot "saturates"); then ``Delta_min`` minimises ``J`` over the
augmentation at ``q_min``. For a length added along the residual direction,
``J(Delta) = alpha (L - Delta)^2 + beta Delta^2`` gives ``Delta_min = alpha L / (alpha + beta)``,
which is the paper's ``Delta_min = L`` (eq 8) as ``beta / alpha -> 0``. Time and discomfort
terms are omitted as in the paper's experiment (§III-G).

Planning never sees the simulated world: the solver is anything with ``solve`` and ``fk``
(e.g. :class:`robot_handover.kinematics.ik.DampedLeastSquaresIK` on the robot's own model).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Protocol, Sequence

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]


class IKSolver(Protocol):
    """What the reach test needs from an IK solver."""

    def solve(self, T_world_target: Array, q_seeds: list[Array] | None = None) -> Any:
        """Returns an object with ``q`` (6,) [rad]."""
        ...

    def fk(self, q: Array) -> Array:
        """TCP pose (4, 4) at ``q``."""
        ...


@dataclass(frozen=True)
class ReachConfig:
    """Cost weights and tolerances of eqs 4-6.

    Attributes:
        alpha: weight of the task error (eq 4).
        beta: weight of the augmentation (eq 4); small, so ``Delta_min`` is ``L`` (eq 8).
        reached_tol_m: a target counts as reached when the residual is below this [m]:
            1 mm, next to the IK's 0.5 mm convergence, so that what the need test calls
            reachable the executor's IK also reaches (a target a few mm beyond the
            boundary is not "within the constraints").
        rot_tol_rad: largest orientation error still accepted as the skill's orientation.
    """

    alpha: float = 1.0
    beta: float = 1e-6
    reached_tol_m: float = 0.001
    rot_tol_rad: float = 0.05


@dataclass(frozen=True)
class ReachResult:
    """Result of the cascaded search for one skill path.

    Attributes:
        q_min: (n, 6) best joint configuration per target without a tool [rad].
        p_reached: (n, 3) where the TCP gets at ``q_min`` [m].
        errors_m: (n,) task error ``||f_con(q_min) - p||`` per target [m].
        shortfall_m: ``L``, the largest error over the targets [m] (0 when all are reached).
        delta_min_m: minimal length augmentation (eq 6 / eq 8) [m].
        worst_index: index of the target with the largest error.
    """

    q_min: Array
    p_reached: Array
    errors_m: Array
    shortfall_m: float
    delta_min_m: float
    worst_index: int


def cascaded_reach(
    ik: IKSolver,
    targets_world: Array,
    R_world_tcp: Array,
    q_seeds: Sequence[Array],
    config: ReachConfig = ReachConfig(),
) -> ReachResult:
    """Eq 6 for a path of TCP targets (n, 3) [m] at a fixed hand orientation (3, 3)."""
    targets = np.atleast_2d(np.asarray(targets_world, dtype=float))
    if targets.shape[1] != 3:
        raise ValueError(f"targets_world: expected (n, 3), got {targets.shape}")
    qs, ps, es = [], [], []
    seeds = [np.asarray(s, float) for s in q_seeds]
    for p in targets:
        T = np.eye(4)
        T[:3, :3] = R_world_tcp
        T[:3, 3] = p
        res = ik.solve(T, seeds)
        T_got = ik.fk(res.q)
        # Orientation is part of the skill; a solution that gave it up does not count.
        R_err = T_got[:3, :3].T @ R_world_tcp
        ang = float(np.arccos(np.clip((np.trace(R_err) - 1.0) / 2.0, -1.0, 1.0)))
        e = float(np.linalg.norm(T_got[:3, 3] - p))
        if ang > config.rot_tol_rad:
            e = max(e, config.reached_tol_m * 2) + ang * 0.1
        qs.append(res.q)
        ps.append(T_got[:3, 3])
        es.append(e)
        seeds = [res.q] + seeds  # continuity along the path
    errors = np.array(es)
    k = int(np.argmax(errors))
    L = float(errors[k]) if errors[k] > config.reached_tol_m else 0.0
    delta = config.alpha * L / (config.alpha + config.beta)
    return ReachResult(np.array(qs), np.array(ps), errors, L, delta, k)


@dataclass(frozen=True)
class ChannelResult:
    """Task B's width test (eq 9).

    Attributes:
        fits: the hand (with clearance) is narrower than the channel.
        delta_min_m: ``w_c - w_h`` when it does not fit (negative), else 0 [m].
        depth_shortfall_m: how far past the mouth the controlled point must go when the
            hand cannot enter [m] (the stick must be at least this long).
    """

    fits: bool
    delta_min_m: float
    depth_shortfall_m: float


def channel_width_test(
    hand_width_m: float, channel_width_m: float, clearance_m: float, depth_past_mouth_m: float
) -> ChannelResult:
    """Whether the hand fits a channel of width ``w_c``; ``Delta_min = w_c - w_h`` (eq 9) if not.

    ``clearance_m`` is kept on each side so the hand does not touch the walls (Task B's
    second objective).
    """
    if channel_width_m <= 0 or hand_width_m <= 0:
        raise ValueError(f"widths must be positive, got hand {hand_width_m} m, channel {channel_width_m} m")
    w_h = hand_width_m + 2.0 * clearance_m
    if w_h < channel_width_m:
        return ChannelResult(True, 0.0, 0.0)
    return ChannelResult(False, channel_width_m - w_h, max(depth_past_mouth_m, 0.0))


@dataclass(frozen=True)
class ToolReachResult:
    """Eq 8 for the tool-holding hand (see :func:`tool_holding_shortfall`).

    Attributes:
        standoff_m: (n,) distance, per working-face target, from the face back along the
            stick to a reachable hand position [m]: the least one (to ``tol_m``) where it
            sets ``L``, else the largest standoff of the farther targets (a bound).
        shortfall_m: ``L``: the largest standoff plus ``margin_m`` [m]; a tool whose stick
            is longer (``l_T > L``) puts its working face on every target.
        margin_m: what ``L`` adds to the standoff [m].
        reachable: whether every target is reachable within ``s_max_m`` of stick.
        max_standoff_m: the longest standoff at which the hand still reaches every target
            [m]: a longer stick would bring the hand inside the arm's inner reach limit
            (the UR5e cannot put its hand over its own base).
    """

    standoff_m: Array
    shortfall_m: float
    margin_m: float
    reachable: bool
    max_standoff_m: float = float("inf")


class _HandReach:
    """``(c, s) -> bool``: whether the hand holding the tool reaches the standoff ``s`` [m]
    back from the working-face target ``c`` (3,) along the stick's direction ``d`` (3,),
    top-down at ``hand_height_m`` plus the target's height above ``z0`` [m], with the
    orientation ``R_world_hand`` (3, 3). The last two solutions seed the next solve first
    (continuity), the given seeds always kept."""

    def __init__(self, ik: IKSolver, R_world_hand: Array, d: Array, hand_height_m: float, z0: float,
                 q_seeds: Sequence[Array]):
        self.ik, self.R_world_hand, self.d = ik, R_world_hand, d
        self.hand_height_m, self.z0 = hand_height_m, z0
        self.base_seeds = [np.asarray(s, float) for s in q_seeds]
        self.recent: list[Array] = []

    def __call__(self, c: Array, s: float) -> bool:
        p = c - s * self.d
        p = np.array([p[0], p[1], self.hand_height_m + (c[2] - self.z0)])
        T = np.eye(4)
        T[:3, :3] = self.R_world_hand
        T[:3, 3] = p
        res = self.ik.solve(T, self.recent + self.base_seeds)
        if res.ok:
            self.recent.insert(0, res.q)
            del self.recent[2:]
        return bool(res.ok)


def _horizontal_unit(stick_dir_world: Array) -> Array:
    """The horizontal part of ``stick_dir_world`` (3,) as a unit vector (3,)."""
    d = np.asarray(stick_dir_world, float).copy()
    d[2] = 0.0
    if np.linalg.norm(d) < 1e-9:
        raise ValueError(f"stick_dir_world must have a horizontal part, got {stick_dir_world}")
    d /= np.linalg.norm(d)
    return d


def _least_standoffs(ok: _HandReach, C: Array, s_max_m: float, tol_m: float) -> tuple[Array, bool]:
    """Per target (n,) the least reachable standoff [m] (to ``tol_m``, at least the largest
    one found so far: farther targets first, their standoff is a lower bound for the others;
    ``s_max_m`` where none is reachable) and whether every target is reachable."""
    order = np.argsort(-np.linalg.norm(C[:, :2], axis=1))
    stand = np.zeros(len(C))
    s_lo_all, reachable = 0.0, True
    for k in order:
        c = C[k]
        if ok(c, s_lo_all):
            # Within the standoff already needed: that bound is all ``L`` needs.
            stand[k] = s_lo_all
            continue
        lo, hi = s_lo_all, s_max_m
        if not ok(c, hi):
            reachable = False
            stand[k] = s_max_m
            continue
        while hi - lo > tol_m:
            mid = 0.5 * (lo + hi)
            lo, hi = (lo, mid) if ok(c, mid) else (mid, hi)
        stand[k] = hi
        s_lo_all = hi
    return stand, reachable


def _longest_standoff(ok: _HandReach, C: Array, s_need: float, s_max_m: float, tol_m: float, step_m: float) -> float:
    """The longest standoff [m] at which the hand still reaches every target of ``C`` (n, 3)."""
    # Stepping outward from the needed one (the line may pass over the base and become
    # reachable again behind it, so no bisection over the whole range), on the targets
    # nearest the robot first, then bisection in the last step.
    s_far = s_max_m
    for k in np.argsort(np.linalg.norm(C[:, :2], axis=1)):
        c = C[k]
        lo = s_need
        while lo + step_m <= s_far and ok(c, lo + step_m):
            lo += step_m
        if lo + step_m > s_far:
            continue
        hi = lo + step_m
        while hi - lo > tol_m:
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if ok(c, mid) else (lo, mid)
        s_far = lo
    return s_far


def tool_holding_shortfall(
    ik: IKSolver,
    face_targets_world: Array,
    R_world_hand: Array,
    stick_dir_world: Array,
    hand_height_m: float,
    q_seeds: Sequence[Array],
    margin_m: float,
    s_max_m: float = 1.5,
    tol_m: float = 0.005,
    step_m: float = 0.03,
) -> ToolReachResult:
    """``L`` (eq 8) in the configuration in which the hand will hold the tool.

    The paper's ``L`` is the distance from the reach boundary to the target at ``q_min``.
    A tool is held differently from the bare hand's skill posture (here: top-down at the
    handle's height, the stick along ``stick_dir_world``), and the arm reaches less far in
    that posture, so ``L`` is taken there: for each target ``c`` (n, 3) where the tool's
    working face must be (its height is replaced by ``hand_height_m`` plus the target's own
    height above the task's lowest target, so approach points stay higher), the least
    standoff ``s >= 0`` such that the hand at ``c - s * stick_dir`` with orientation
    ``R_world_hand`` (3, 3) has an IK solution, found by bisection to ``tol_m`` [m]
    (the reachable set along a line toward the robot is taken as an interval, which holds
    for the UR5e beyond its inner singular cylinder). ``L`` = the largest standoff plus
    ``margin_m``: the hand grasps the handle a little behind the stick's proximal end and
    a straight tool's working point lies a little before its distal end.
    """
    C = np.atleast_2d(np.asarray(face_targets_world, dtype=float))
    if C.shape[1] != 3 or len(C) == 0:
        raise ValueError(f"face_targets_world: expected (n>0, 3), got {C.shape}")
    d = _horizontal_unit(stick_dir_world)
    if margin_m < 0 or s_max_m <= 0:
        raise ValueError(f"margin_m must be >= 0 and s_max_m > 0, got {margin_m}, {s_max_m}")
    ok = _HandReach(ik, R_world_hand, d, hand_height_m, float(C[:, 2].min()), q_seeds)
    stand, reachable = _least_standoffs(ok, C, s_max_m, tol_m)
    L = float(stand.max()) + margin_m
    # The longest standoff keeps the hand outside the arm's inner reach limit.
    s_far = _longest_standoff(ok, C, float(stand.max()), s_max_m, tol_m, step_m) if reachable else s_max_m
    return ToolReachResult(stand, L, margin_m, reachable, s_far if reachable else 0.0)

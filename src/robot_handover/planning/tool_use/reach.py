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
(e.g. :class:`robot_handover.control.ik.DampedLeastSquaresIK` on the robot's own model).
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
        reached_tol_m: a target counts as reached when the residual is below this [m]
            (the IK's convergence is 0.5 mm; 5 mm leaves room for the rotation trade-off).
        rot_tol_rad: largest orientation error still accepted as the skill's orientation.
    """

    alpha: float = 1.0
    beta: float = 1e-6
    reached_tol_m: float = 0.005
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

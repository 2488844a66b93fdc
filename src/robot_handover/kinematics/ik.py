"""Damped least-squares inverse kinematics on the robot's MuJoCo model (layer 1b).

Why our own solver rather than a QP-based library such as mink: the transport runs
closed-loop IK at 500 Hz with a budget of ~200 us per tick for the DMP step and the
IK step together (issue 5); one damped pseudo-inverse step on a 6-DOF arm is a
6x6 solve (~10 us), while a QP per tick costs about a millisecond. Paper 002 §4.2
uses the same damped pseudo-inverse. Joint limits are enforced by clamping and
a null-space pull toward a preferred posture keeps the arm away from them.

Error convention: e = [p_target - p, log(R_target R^T)] (6,), world frame, [m, rad].
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
from numpy.typing import NDArray

from robot_handover.geometry import so3_log, vec_norm
from robot_handover.signals import KinematicModel

Array = NDArray[np.float64]


@dataclass(frozen=True)
class IKConfig:
    """Solver settings.

    Attributes:
        damping: damping lambda of the pseudo-inverse [-] (units of m / rad mixed).
        rot_weight: weight of the rotation error relative to position [m/rad].
        tol_pos_m: position tolerance of a converged solve [m].
        tol_rot_rad: rotation tolerance of a converged solve [rad].
        max_iters: iterations per seed in :meth:`DampedLeastSquaresIK.solve`.
        max_step_rad: largest joint change of one iteration [rad].
        posture_gain: null-space pull toward the preferred posture [-].
    """

    damping: float = 0.03
    rot_weight: float = 0.3
    tol_pos_m: float = 5e-4
    tol_rot_rad: float = 5e-3
    max_iters: int = 200
    max_step_rad: float = 0.3
    posture_gain: float = 0.05


@dataclass(frozen=True)
class IKResult:
    """Outcome of a solve: joint positions (6,) [rad], whether it met the tolerances,
    the remaining position [m] and rotation [rad] errors, iterations used."""

    q: Array
    ok: bool
    pos_err_m: float
    rot_err_rad: float
    iters: int


class DampedLeastSquaresIK:
    """IK for the TCP site of a :class:`KinematicModel`.

    Holds its own ``MjData``; not thread-safe. ``T_world_*`` targets are converted to
    the model's frame (``T_world_model``) internally.
    """

    def __init__(self, kin: KinematicModel, config: IKConfig = IKConfig()) -> None:
        self.kin = kin
        self.config = config
        self.model = kin.model
        self.data = mujoco.MjData(self.model)
        self._site = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_SITE, kin.tcp_site)
        if self._site < 0:
            raise ValueError(f"site {kin.tcp_site!r} not in the kinematic model")
        self._dofs = np.array([self.model.jnt_dofadr[self.model.joint(j).id] for j in kin.joint_names])
        self._qadr = np.array([self.model.jnt_qposadr[self.model.joint(j).id] for j in kin.joint_names])
        self._jacp = np.zeros((3, self.model.nv))
        self._jacr = np.zeros((3, self.model.nv))
        self._J = np.zeros((6, 6))
        self._e = np.zeros(6)
        self._W = np.diag([1.0, 1.0, 1.0, config.rot_weight, config.rot_weight, config.rot_weight])
        self._T_model_world = np.linalg.inv(kin.T_world_model)
        # The damping term of every solve (lambda^2 I), built once.
        self._lam2_I = config.damping**2 * np.eye(6)
        # Views of the data's arrays, made once: each ``data.site_xpos`` etc. makes a new view,
        # and these stay valid (MjData does not move its buffers).
        self._qpos = self.data.qpos
        self._p_site = self.data.site_xpos[self._site]
        self._R_site = self.data.site_xmat[self._site].reshape(3, 3)

    # -- forward kinematics -------------------------------------------------------
    def fk(self, q: Array) -> Array:
        """TCP pose in the world (4, 4) at joint positions ``q`` (6,)."""
        self._set_q(q)
        T = np.zeros((4, 4))
        T[:3, :3] = self._R_site
        T[:3, 3] = self._p_site
        T[3, 3] = 1.0
        return self.kin.T_world_model @ T

    def jacobian(self, q: Array) -> Array:
        """The TCP's geometric Jacobian (6, 6) at ``q``: linear rows first, in the robot
        model's frame (its z is the world's z: the mount turns about z only)."""
        self._set_q(q)
        return self._jacobian().copy()

    def _set_q(self, q: Array) -> None:
        self._qpos[self._qadr] = q
        mujoco.mj_kinematics(self.model, self.data)
        mujoco.mj_comPos(self.model, self.data)

    def _error(self, T_base_target: Array) -> Array:
        self._e[:3] = T_base_target[:3, 3] - self._p_site
        self._e[3:] = so3_log(T_base_target[:3, :3] @ self._R_site.T)
        return self._e

    def _jacobian(self) -> Array:
        mujoco.mj_jacSite(self.model, self.data, self._jacp, self._jacr, self._site)
        self._J[:3] = self._jacp[:, self._dofs]
        self._J[3:] = self._jacr[:, self._dofs]
        return self._J

    def _dls(self, J: Array, e: Array) -> Array:
        Jw = self._W @ J
        return Jw.T @ np.linalg.solve(Jw @ Jw.T + self._lam2_I, self._W @ e)

    # -- one step at control rate -------------------------------------------------
    def step(self, q: Array, T_world_target: Array, max_dq: float | None = None) -> tuple[Array, float, float]:
        """One damped pseudo-inverse step from ``q`` toward the target.

        Returns the new joint positions (6,), clamped to the limits and to ``max_dq``
        per joint [rad] when given, and the position [m] and rotation [rad] errors
        before the step.
        """
        self._set_q(q)
        e = self._error(self._T_model_world @ T_world_target)
        pos_err, rot_err = vec_norm(e[:3]), vec_norm(e[3:])
        dq = self._dls(self._jacobian(), e)
        if max_dq is not None:
            peak = float(np.abs(dq).max())
            if peak > max_dq:
                dq *= max_dq / peak
        return np.clip(q + dq, self.kin.q_min, self.kin.q_max), pos_err, rot_err

    # -- a full solve for planning ------------------------------------------------
    def solve(self, T_world_target: Array, q_seeds: list[Array] | None = None) -> IKResult:
        """Iterate from each seed (default: home) until the tolerances are met; the best
        result over the seeds is returned, ``ok`` False when none converged."""
        c = self.config
        T_target = self._T_model_world @ T_world_target
        seeds = q_seeds if q_seeds else [self.kin.q_home]
        best: IKResult | None = None
        for seed in seeds:
            q = np.clip(np.asarray(seed, dtype=float).copy(), self.kin.q_min, self.kin.q_max)
            q_pref = q.copy()
            for it in range(1, c.max_iters + 1):
                self._set_q(q)
                e = self._error(T_target)
                pe, re = float(np.linalg.norm(e[:3])), float(np.linalg.norm(e[3:]))
                if pe < c.tol_pos_m and re < c.tol_rot_rad:
                    res = IKResult(q.copy(), True, pe, re, it)
                    break
                J = self._jacobian()
                dq = self._dls(J, e)
                # Null-space pull toward the seed posture keeps the solution near it. The
                # 6 x 6 Jacobian has a null space (pinv's cut-off: singular values below
                # 1e-15 of the largest) only at an exact singularity. Since s_min >=
                # |det J| / s_max^5 and s_max <= |J|_F, |det J| >= 1e-12 |J|_F^6 rules one
                # out, and the pseudo-inverse (an SVD, a third of a planning solve's time)
                # is computed only where this bound cannot.
                if abs(np.linalg.det(J)) < 1e-12 * float(np.sum(J * J)) ** 3:
                    Jp = np.linalg.pinv(J)
                    dq += (np.eye(6) - Jp @ J) @ (c.posture_gain * (q_pref - q))
                peak = float(np.max(np.abs(dq)))
                if peak > c.max_step_rad:
                    dq *= c.max_step_rad / peak
                q = np.clip(q + dq, self.kin.q_min, self.kin.q_max)
            else:
                self._set_q(q)
                e = self._error(T_target)
                res = IKResult(q.copy(), False, float(np.linalg.norm(e[:3])), float(np.linalg.norm(e[3:])), c.max_iters)
            if res.ok:
                return res
            if best is None or res.pos_err_m + 0.1 * res.rot_err_rad < best.pos_err_m + 0.1 * best.rot_err_rad:
                best = res
        assert best is not None
        return best

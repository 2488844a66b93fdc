"""Reactive transport: the DMP of paper 002 coupled to the receiver's hand, behind the
``TransportController`` seam of :mod:`robot_handover.control.parts`.

Notation in :mod:`robot_handover.control.dmp` and :mod:`robot_handover.control.coupling`.

What one :meth:`DMPTransport.step` does:

1. **Goal.** If ``T_world_tcp_goal`` moved, the DMP's goal ``g`` is updated online (``x0``
   is kept, so eq (2) rescales the remaining forcing); the handover position used for the
   hand distance moves with it.
2. **Hand.** The palm centre is the mean of the six palm keypoints (0, 1, 5, 9, 13, 17;
   paper 001 §IV). An observation is *usable* when ``valid``, all six keypoints are finite,
   its time stamp is not in the future, it is newer than the last one used, and the palm has
   not jumped faster than ``max_hand_speed_mps`` since that one. The last usable observation
   is kept (zero-order hold) for at most ``hand_timeout_s``.
3. **Hold.** Before the first usable observation, and whenever the last one is older than
   ``hand_timeout_s`` (0.1 s by default: three frames of a 30 Hz hand tracker), the robot is
   held: the DMP state, its phase and the coupling filter are frozen and the commanded
   velocity is zero, so the commanded pose does not move toward the person on stale data.
   The commanded pose stops at once; decelerating the physical arm is the follower's job
   (IK with joint velocity/acceleration limits). When usable data return, the DMP resumes
   from rest and the filter of eq (7) restarts at rest at the current distance (the
   conservative "hand still" reading, since the hand's motion during the gap is unknown).
   This applies to every setting, NR included: the non-reactive DMP ignores the hand's
   motion, not its absence.
4. **DMP.** ``d = ||g_hand - p_palm||`` (eq 6) goes through the filter (eq 7) and sigmoids
   (eqs 8-10); ``tau = tau0 (1 + C_t)``; the position DOFs advance with ``C_s`` and
   ``k_ext f_ext`` (eqs 4, 11). Optional: the position is held to the straight line from the
   start (or the TCP position at the last goal update) to the goal (paper 001 §V-B).
5. **Orientation** follows the *same phase* by slerp: the slerp parameter is the progress
   of the reference minimum-jerk motion at the current phase,
   ``lambda(s) = min_jerk(t(s) / T)``, ``t(s) = -tau0 ln(s) / alpha_s`` (no quaternion DMP),
   never decreasing. The temporal coupling slows it with the position; the spatial
   coupling (a damping on the position only) would let it lead the position - by seconds
   while a far receiver's hand damps the carry - so that the TCP turned on the spot: a
   path in SE(3) the planner never checked, which took a hammer's wrist through its
   singularity into the forearm. With ``orientation_with_position`` (default) the
   progress is also held to the position's share of the way to the goal, so the carry
   keeps to the straight-line-and-slerp way the planner checks, only timed by the DMP.
   With ``z_rotation_only`` the goal rotation is reduced to its twist about world z, so the
   slerp is a rotation about world z only (paper 001 §V-B, the safe strategy).

The per-step cost is dominated by building the returned arrays; the DMP itself runs on
floats (see ``bench/bench_dmp.py``).
"""

from __future__ import annotations

import dataclasses

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from robot_handover.control.coupling import HandDistanceCoupling, ReactiveConfig, VirtualCompliance, paper_setting
from robot_handover.control.dmp import CartesianDMP, _in_range
from robot_handover.control.dmp_forcing import LearnedForcing, MinJerkForcingConfig, learn_min_jerk_forcing
from robot_handover.control.parts import TransportCommand
from robot_handover.geometry import R_to_quat, check_transform, quat_to_R, rotation_angle

if TYPE_CHECKING:  # only the type: the observation is read by attribute
    from robot_handover.signals import HandObservation

Array = NDArray[np.float64]

#: MediaPipe indices of the palm keypoints: wrist, thumb CMC, index/middle/ring/pinky MCP.
PALM_KEYPOINTS = (0, 1, 5, 9, 13, 17)


@dataclass(frozen=True)
class DMPTransportConfig:
    """Settings of the reactive transport (the DMP's own values are in :class:`ReactiveConfig`).

    Attributes:
        setting: the paper's controller setting, "NR", "R1" or "R2" (002 Table 1), used when
            no :class:`ReactiveConfig` is passed. Default R2, which the paper recommends
            as the trade-off (002 §7.2).
        dt_s: nominal control period [s] (500 Hz); a longer gap between two calls is
            integrated in sub-steps of at most this.
        max_substeps: most sub-steps in one call (a gap above ``max_substeps * dt_s`` is
            integrated with longer sub-steps; the implicit damping keeps that stable).
        hand_timeout_s: oldest hand observation still acted on [s]; older means hold.
        max_hand_speed_mps: a palm that moved faster than this since the last usable
            observation is an outlier and ignored [m/s] (human reaching peaks at ~1-2 m/s).
        p_tcp_handover_point: the point of the held tool the receiver reaches for (the handle
            centre), in the TCP frame (3,) [m]; ``g`` of eq (6) is this point at the goal pose.
        straight_line: hold the position to the straight line start -> goal (001 §V-B).
        z_rotation_only: rotate about world z only (001 §V-B).
        z_only_tilt_tol_rad: with ``z_rotation_only``, a start/goal pair whose relative
            rotation tilts the z axis by more than this is refused at reset [rad].
        done_tol_m: ``done`` once within this of the goal [m] ...
        done_speed_mps: ... and slower than this [m/s].
        goal_update_tol_m: goal moves smaller than this are ignored [m].
        d0_m: ``d0`` of eq (10), the hand's distance to the handover position at the start of
            the interaction [m], when the caller knows it (the palm at the receiver's
            gesture, 001); None: the distance at the first usable observation of the
            transport, which is the same when the receiver starts reaching with the robot
            but not when the receiver reached before the carry began (then ``d_f / d0``
            would read ~1, "far", for a hand already waiting at the handover position).
        orientation_with_position: the orientation's progress never leads the position's
            share of the way from where the goal was set to the goal (item 5 above).
        orientation_share: ... divided by this share (0, 1] of the way: the orientation
            arrives once the position has covered it (the plan's ``turn_share``: the turn
            done before the tool nears the receiver's hand).
        coupling_grace_s: for this long [s] after the first usable observation the DMP
            runs uncoupled (as NR; the distance filter of eq 7 runs all the same, so the
            coupling takes over with the hand's motion already filtered). 0 (the paper):
            coupled from the start. For a carry that starts on the receiver's request (001's
            gesture): the person has just asked and reacts to the robot's start before
            reaching, so at the start a still hand says nothing about whether they come;
            002's coupling reads it as "not coming" and slowed the whole carry (tau x 4.5
            at the start, measured 2.2 s against NR's 1.5 s for the same receivers). The
            hold on a lost hand applies during the grace as always.
        coupling_onset_s: after the grace, the coupling's terms come in over this long [s]
            (``C_t`` and ``c_s`` scaled by a weight rising linearly from 0 to 1); 0 (the
            paper): at once. Switched on at full strength after a grace, ``tau`` had jumped
            from ``tau0`` to ~2.5 ``tau0`` in one tick: the DMP's speed fell by 60 % at once,
            the carry's follower (acceleration-limited) overshot the DMP's position and
            had to stop to let it catch up (measured: 0.79 -> 0.02 -> 0.36 m/s within 0.3 s,
            a stall in the middle of the carry).
    """

    setting: str = "R2"
    dt_s: float = 0.002
    max_substeps: int = 25
    hand_timeout_s: float = 0.1
    max_hand_speed_mps: float = 5.0
    p_tcp_handover_point: tuple[float, float, float] = (0.0, 0.0, 0.0)
    straight_line: bool = False
    z_rotation_only: bool = False
    z_only_tilt_tol_rad: float = math.radians(2.0)
    done_tol_m: float = 0.01
    done_speed_mps: float = 0.01
    goal_update_tol_m: float = 1e-5
    d0_m: float | None = None
    orientation_with_position: bool = True
    orientation_share: float = 1.0
    coupling_grace_s: float = 0.0
    coupling_onset_s: float = 0.0

    def __post_init__(self) -> None:
        _in_range("dt_s", self.dt_s, 0.0, 0.02, lo_open=True)
        _in_range("max_substeps", self.max_substeps, 1, 1000)
        _in_range("hand_timeout_s", self.hand_timeout_s, 0.0, 2.0, lo_open=True)
        _in_range("max_hand_speed_mps", self.max_hand_speed_mps, 0.0, 100.0, lo_open=True)
        _in_range("z_only_tilt_tol_rad", self.z_only_tilt_tol_rad, 0.0, math.pi)
        _in_range("done_tol_m", self.done_tol_m, 0.0, 1.0, lo_open=True)
        _in_range("done_speed_mps", self.done_speed_mps, 0.0, 10.0, lo_open=True)
        _in_range("goal_update_tol_m", self.goal_update_tol_m, 0.0, 1.0)
        _in_range("orientation_share", self.orientation_share, 0.0, 1.0, lo_open=True)
        _in_range("coupling_grace_s", self.coupling_grace_s, 0.0, 10.0)
        _in_range("coupling_onset_s", self.coupling_onset_s, 0.0, 10.0)
        p = np.asarray(self.p_tcp_handover_point, dtype=float)
        if p.shape != (3,) or not np.all(np.isfinite(p)):
            raise ValueError(f"p_tcp_handover_point must be a finite (3,) offset [m], got {self.p_tcp_handover_point!r}")


def twist_about_world_z(R_rel: ArrayLike) -> tuple[float, float]:
    """Split a rotation (3, 3) into its twist about world z and the rest.

    Returns the twist angle ``psi`` [rad] in (-pi, pi] and the residual (swing) angle [rad]
    between ``R_rel`` and ``Rz(psi)``.
    """
    w, _, _, z = R_to_quat(R_rel)
    psi = 2.0 * math.atan2(z, w)
    if psi > math.pi:
        psi -= 2.0 * math.pi
    c, s = math.cos(psi), math.sin(psi)
    Rz = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    return psi, rotation_angle(Rz.T @ np.asarray(R_rel, dtype=float))


class DMPTransport:
    """The reactive DMP transport (module docstring). Implements ``TransportController``.

    Args:
        config: transport settings.
        reactive: the DMP and coupling values; default the paper's ``config.setting``.
        forcing: a learned forcing term to share between instances (learning takes ~20 ms);
            default learned here. The table does not depend on start or goal (eq 2 scales
            it by ``g - x0``), so it is computed once, not at every reset.
    """

    def __init__(
        self,
        config: DMPTransportConfig = DMPTransportConfig(),
        reactive: ReactiveConfig | None = None,
        forcing: LearnedForcing | None = None,
    ) -> None:
        self.config = config
        self.reactive = reactive if reactive is not None else paper_setting(config.setting)
        if forcing is None:
            forcing = learn_min_jerk_forcing(self.reactive.dmp, MinJerkForcingConfig())
        elif forcing.params != self.reactive.dmp:
            raise ValueError(f"forcing was learned for {forcing.params}, the transport uses {self.reactive.dmp}")
        self.forcing = forcing
        self.dmp = CartesianDMP(forcing.table, self.reactive.dmp)
        self.coupling = HandDistanceCoupling(self.reactive.coupling)
        self.compliance = VirtualCompliance(self.reactive.k_ext)
        self._p_tcp_h = np.asarray(config.p_tcp_handover_point, dtype=float)
        self._x = np.zeros(3)
        self._xd = np.zeros(3)
        self._reset_done = False

    # -- set-up -------------------------------------------------------------------
    def configure(self, **changes) -> None:
        """Change :class:`DMPTransportConfig` fields (e.g. ``straight_line``,
        ``z_rotation_only``, ``p_tcp_handover_point``) before the next :meth:`reset`; the
        planner's presentation constraints arrive this way. Unknown names raise."""
        known = {f.name for f in dataclasses.fields(self.config)}
        unknown = sorted(set(changes) - known)
        if unknown:
            raise ValueError(f"unknown transport settings {unknown}; known: {sorted(known)}")
        self.config = dataclasses.replace(self.config, **changes)
        self._p_tcp_h = np.asarray(self.config.p_tcp_handover_point, dtype=float)

    def reset(self, T_world_tcp_start: Array, T_world_tcp_goal: Array, t0: float) -> None:
        """Start a transport from the TCP pose ``T_world_tcp_start`` (4, 4) to
        ``T_world_tcp_goal`` (4, 4) at time ``t0`` [s]."""
        T0 = check_transform(T_world_tcp_start, "T_world_tcp_start")
        Tg = check_transform(T_world_tcp_goal, "T_world_tcp_goal")
        if not math.isfinite(t0):
            raise ValueError(f"t0 must be finite, got {t0!r}")
        self._R_start = T0[:3, :3].copy()
        self._q_start = R_to_quat(self._R_start)
        self.dmp.reset(T0[:3, 3], Tg[:3, 3])
        self._anchor = T0[:3, 3].copy()
        self._set_goal(Tg, check_tilt=True)
        self._t_last = float(t0)
        self._lam = 0.0
        self._obs_t = -math.inf
        self._p_palm: tuple[float, float, float] | None = None
        self._d0: float | None = None
        self._d = math.nan
        self._resume_filter = False
        self._hold = True
        self._rejected = 0
        self._t_first: float | None = None
        # The coupling's weight in force (see _coupling_weight): 1 until the first step
        # unless a grace holds it off.
        self._w = 0.0 if self.config.coupling_grace_s > 0.0 else 1.0
        self._reset_done = True
        self._last_cmd = self._command(hold=True)

    def _set_goal(self, Tg: Array, check_tilt: bool = False) -> None:
        self._T_goal_ref = Tg
        self._p_goal = Tg[:3, 3].copy()
        self.dmp.set_goal(self._p_goal)
        self._g_hand = self._p_goal + Tg[:3, :3] @ self._p_tcp_h
        R_goal = Tg[:3, :3]
        self._tilt_residual = 0.0
        if self.config.z_rotation_only:
            psi, tilt = twist_about_world_z(R_goal @ self._R_start.T)
            if check_tilt and tilt > self.config.z_only_tilt_tol_rad:
                raise ValueError(
                    f"z_rotation_only: the goal orientation tilts {math.degrees(tilt):.2f} deg away from a rotation "
                    f"about world z of the start (tolerance {math.degrees(self.config.z_only_tilt_tol_rad):.2f} deg)"
                )
            self._tilt_residual = tilt
            c, s = math.cos(psi), math.sin(psi)
            R_goal = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]) @ self._R_start
        q0 = self._q_start
        q1 = R_to_quat(R_goal)
        dot = float(np.dot(q0, q1))
        if dot < 0.0:
            q1, dot = -q1, -dot
        self._q0 = tuple(float(v) for v in q0)
        self._q1 = tuple(float(v) for v in q1)
        self._slerp_theta = math.acos(min(1.0, dot))
        self._way_m = float(np.linalg.norm(self.dmp.position() - self._p_goal))
        if self.config.straight_line:
            # The constraint line runs from where the TCP is now to the new goal.
            self._anchor = self.dmp.position()
            u = self._p_goal - self._anchor
            L = float(np.linalg.norm(u))
            self._line_u = u / L if L > 1e-9 else np.zeros(3)
            self._line_L = L

    # -- hand ---------------------------------------------------------------------
    def _take_hand(self, t: float, hand: HandObservation | None) -> None:
        if hand is None or not hand.valid:
            return
        ht = float(hand.t)
        if not (ht <= t + 1e-9 and ht > self._obs_t):
            if ht > t + 1e-9:
                self._rejected += 1
            return
        kp = np.asarray(hand.keypoints_world)
        if kp.shape != (21, 3):
            self._rejected += 1
            return
        p = kp[PALM_KEYPOINTS, :].mean(axis=0)
        px, py, pz = float(p[0]), float(p[1]), float(p[2])
        if not (math.isfinite(px) and math.isfinite(py) and math.isfinite(pz)):
            self._rejected += 1
            return
        fresh = self._p_palm is not None and (t - self._obs_t) <= self.config.hand_timeout_s
        if fresh:
            ox, oy, oz = self._p_palm  # type: ignore[misc]
            jump = math.sqrt((px - ox) ** 2 + (py - oy) ** 2 + (pz - oz) ** 2)
            if jump > self.config.max_hand_speed_mps * max(ht - self._obs_t, 1e-3):
                self._rejected += 1
                return
        self._p_palm = (px, py, pz)
        self._obs_t = ht

    # -- control tick -------------------------------------------------------------
    def step(
        self,
        t: float,
        hand: HandObservation | None,
        T_world_tcp_goal: Array,
        *,
        f_ext_world_n: Array | None = None,
    ) -> TransportCommand:
        """One control tick at time ``t`` [s].

        Args:
            t: the cell's clock [s]; calls with ``t`` not after the last one return the last
                command unchanged.
            hand: the latest hand observation or None.
            T_world_tcp_goal: the current TCP goal (4, 4); a change is an online goal update.
            f_ext_world_n: external force on the TCP (3,) [N] for the virtual compliance of
                eq (11) (the wrist reading minus its tare); None means none.
        """
        if not self._reset_done:
            raise RuntimeError("DMPTransport.step called before reset")
        if T_world_tcp_goal is not self._T_goal_ref:
            self._follow_goal(T_world_tcp_goal)
        self._take_hand(t, hand)
        dt = t - self._t_last
        if dt <= 0.0:
            return self._last_cmd
        self._t_last = t
        if self._p_palm is None or (t - self._obs_t) > self.config.hand_timeout_s:
            self._last_cmd = self._hold_still()
            return self._last_cmd
        self._hold = False
        d = self._hand_distance()
        fx, fy, fz = self._compliance_force(f_ext_world_n)
        self._advance(t, dt, d, fx, fy, fz)
        self._last_cmd = self._command(hold=False)
        return self._last_cmd

    def _follow_goal(self, T_world_tcp_goal: Array) -> None:
        """A new goal object: an online goal update (item 1) when it moved by more than
        ``goal_update_tol_m`` or turned, else only remembered as the current one."""
        Tg = np.asarray(T_world_tcp_goal, dtype=float)
        moved = float(np.linalg.norm(Tg[:3, 3] - self._p_goal)) > self.config.goal_update_tol_m
        if moved or not np.allclose(Tg[:3, :3], self._T_goal_ref[:3, :3], atol=1e-9):
            self._set_goal(check_transform(Tg, "T_world_tcp_goal"))
        else:
            self._T_goal_ref = T_world_tcp_goal

    def _hold_still(self) -> TransportCommand:
        """The hold of item 3: on entering it the DMP stops (zero velocity) and the distance
        filter is marked to restart; the held command."""
        if not self._hold:
            for d in self.dmp.dofs:
                d.xd = 0.0
            self._resume_filter = True
        self._hold = True
        return self._command(hold=True)

    def _hand_distance(self) -> float:
        """``d`` of eq (6) [m] from the held palm; starts the coupling at the first usable
        observation (``d0``) and restarts its filter at ``d`` after a hold."""
        px, py, pz = self._p_palm  # type: ignore[misc]
        gx, gy, gz = self._g_hand
        d = math.sqrt((gx - px) ** 2 + (gy - py) ** 2 + (gz - pz) ** 2)
        self._d = d
        if self._d0 is None:
            d0_m = self.config.d0_m
            self._d0 = max(d if d0_m is None else max(d0_m, d), 1e-3)
            self.coupling.reset(self._d0)
        elif self._resume_filter:
            self.coupling.filter.reset(d)
        self._resume_filter = False
        return d

    def _compliance_force(self, f_ext_world_n: Array | None) -> tuple[float, float, float]:
        """``k_ext f_ext`` of eq (11) per DOF [N]; zero without a (finite) force."""
        if f_ext_world_n is None:
            return 0.0, 0.0, 0.0
        k = self.compliance.k_ext
        fx, fy, fz = k * float(f_ext_world_n[0]), k * float(f_ext_world_n[1]), k * float(f_ext_world_n[2])
        if not (math.isfinite(fx) and math.isfinite(fy) and math.isfinite(fz)):
            return 0.0, 0.0, 0.0
        return fx, fy, fz

    def _advance(self, t: float, dt: float, d: float, fx: float, fy: float, fz: float) -> None:
        """Integrate the DMP over ``dt`` [s] in sub-steps of at most ``dt_s`` (item 4): the
        coupling filters ``d`` [m] each sub-step; uncoupled (as NR) during the grace."""
        cfg = self.config
        n = min(cfg.max_substeps, max(1, math.ceil(dt / cfg.dt_s - 1e-9)))
        h = dt / n
        tau0 = self.reactive.dmp.tau0
        dmp = self.dmp
        coup = self.coupling
        active = coup.params.active
        if self._t_first is None:
            self._t_first = t
        w = self._coupling_weight(t)
        self._w = w
        line = cfg.straight_line
        for _ in range(n):
            if active:
                coup.update(h, d)
                dmp.step(h, tau0 * (1.0 + w * coup.C_t), w * coup.c_s, fx, fy, fz)
            else:
                dmp.step(h, tau0, 0.0, fx, fy, fz)
            if line:
                self._project_to_line()

    def _coupling_weight(self, t: float) -> float:
        """The share [0, 1] of the coupling's terms in force at ``t`` [s]: 0 during the
        grace, rising linearly over ``coupling_onset_s`` after it, then 1."""
        cfg = self.config
        since = t - self._t_first - cfg.coupling_grace_s
        if since < 0.0:
            return 0.0
        if cfg.coupling_onset_s <= 0.0:
            return 1.0
        return min(1.0, since / cfg.coupling_onset_s)

    def _project_to_line(self) -> None:
        ux, uy, uz = self._line_u
        ax, ay, az = self._anchor
        a, b, c = self.dmp.dofs
        along = (a.x - ax) * ux + (b.x - ay) * uy + (c.x - az) * uz
        along = min(max(along, 0.0), self._line_L)
        a.x, b.x, c.x = ax + along * ux, ay + along * uy, az + along * uz
        v = a.xd * ux + b.xd * uy + c.xd * uz
        a.xd, b.xd, c.xd = v * ux, v * uy, v * uz

    def _command(self, hold: bool) -> TransportCommand:
        dmp = self.dmp
        s = dmp.s
        lam = self.forcing.progress_of_phase(s)
        tol = self.config.done_tol_m
        if self.config.orientation_with_position and self._way_m > tol:
            a, b, c = dmp.dofs
            g = self._p_goal
            left = math.sqrt((a.x - g[0]) ** 2 + (b.x - g[1]) ** 2 + (c.x - g[2]) ** 2) - tol
            covered = 1.0 - min(max(left, 0.0) / (self._way_m - tol), 1.0)
            lam = min(lam, min(covered / self.config.orientation_share, 1.0))
        if lam < self._lam:
            lam = self._lam
        self._lam = lam
        th = self._slerp_theta
        w0, x0, y0, z0 = self._q0
        w1, x1, y1, z1 = self._q1
        if th < 1e-6:
            a, b = 1.0 - lam, lam
        else:
            st = math.sin(th)
            a, b = math.sin((1.0 - lam) * th) / st, math.sin(lam * th) / st
        q = (a * w0 + b * w1, a * x0 + b * x1, a * y0 + b * y1, a * z0 + b * z1)
        T = np.eye(4)
        T[:3, :3] = quat_to_R(q)
        dmp.state_into(self._x, self._xd)
        T[:3, 3] = self._x
        v = np.zeros(3) if hold else self._xd.copy()
        x = self._x
        dist = math.sqrt((x[0] - self._p_goal[0]) ** 2 + (x[1] - self._p_goal[1]) ** 2 + (x[2] - self._p_goal[2]) ** 2)
        speed = 0.0 if hold else math.sqrt(float(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]))
        done = (not hold) and dist < self.config.done_tol_m and speed < self.config.done_speed_mps
        c = self.coupling
        info = {
            "phase": s,
            "orientation_progress": lam,
            "tau": self.reactive.dmp.tau0 * (1.0 + self._w * c.C_t),
            "coupling_weight": self._w,
            "C_t": c.C_t,
            "c_s": c.c_s,
            "sigma_d": c.sig_d,
            "sigma_dd": c.sig_dd,
            "hand_distance_m": self._d,
            "hand_distance_filtered_m": c.filter.d_f,
            "hand_distance_rate_filtered_mps": c.filter.dd_f,
            "hand_age_s": self._t_last - self._obs_t if self._p_palm is not None else math.inf,
            "hand_rejected": float(self._rejected),
            "hold": 1.0 if hold else 0.0,
            "goal_distance_m": dist,
            "speed_mps": speed,
            "z_tilt_residual_rad": self._tilt_residual,
        }
        return TransportCommand(T, v, done, info)

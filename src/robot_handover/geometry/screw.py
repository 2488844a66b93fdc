"""Screws and exponential coordinates of rigid motions in SE(3), numpy only (layer 1).

Conventions (as in Lynch & Park, *Modern Robotics*, ch. 3):

* A twist / exponential-coordinate vector is ``xi = (omega, v)`` (6,): angular part
  first [rad], linear part second [m]. ``se3_exp(xi)`` is the 4x4 transform
  ``exp([xi])``; ``se3_log`` is its inverse with ``|omega| <= pi``.
* A *screw axis* ``S = (omega, v)`` (6,) is a unit twist: ``|omega| = 1`` for a
  rotating screw, or ``omega = 0, |v| = 1`` for a pure translation. A motion is
  ``exp([S] theta)`` with the *angle* ``theta`` [rad] (rotation) or [m]
  (translation), ``theta >= 0``.
* For a rotating screw, ``v = -omega x q + h omega`` with ``q`` a point on the
  axis [m] and ``h`` the pitch [m/rad].
* A relative motion from pose ``T_a_b0`` to pose ``T_a_b1`` is expressed in the
  body frame of the start: ``T_b0_b1 = T_a_b0^-1 T_a_b1``; then
  ``T_a_b1 = T_a_b0 exp([S] theta)`` (see :func:`relative_screw`).

TRI-STAR (Qin et al. 2021, cited as [37] by paper 000 §II-C) represents each
trajectory segment between key points by such a screw axis and angle and groups
segments with similar screw axes; :func:`screw_similarity` is the measure used
for the grouping here.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from robot_handover.geometry.transforms import skew, so3_exp, so3_log

Array = NDArray[np.float64]

#: Below this rotation angle [rad] a motion is treated as a pure translation.
ROTATION_EPS_RAD = 1e-9


def _as_twist(xi: ArrayLike, name: str = "xi") -> Array:
    xi = np.asarray(xi, dtype=float)
    if xi.shape != (6,) or not np.all(np.isfinite(xi)):
        raise ValueError(f"{name} must be a finite 6-vector (omega, v), got {xi!r}")
    return xi


def _left_jacobian(omega: Array) -> Array:
    """The SO(3) left Jacobian G(theta) (3, 3) for the rotation vector ``omega`` [rad]:
    ``p = G v`` is the translation of ``exp([omega, v])``."""
    theta = float(np.linalg.norm(omega))
    K = skew(omega)
    if theta < 1e-6:
        return np.eye(3) + 0.5 * K + (K @ K) / 6.0
    return (
        np.eye(3)
        + (1.0 - np.cos(theta)) / theta**2 * K
        + (theta - np.sin(theta)) / theta**3 * (K @ K)
    )


def _left_jacobian_inv(omega: Array) -> Array:
    """Inverse of :func:`_left_jacobian` (3, 3)."""
    theta = float(np.linalg.norm(omega))
    K = skew(omega)
    if theta < 1e-6:
        return np.eye(3) - 0.5 * K + (K @ K) / 12.0
    half = theta / 2.0
    coef = (1.0 - half / np.tan(half)) / theta**2
    return np.eye(3) - 0.5 * K + coef * (K @ K)


def se3_exp(xi: ArrayLike) -> Array:
    """Matrix exponential of the twist ``xi = (omega, v)`` (6,): a 4x4 rigid transform."""
    xi = _as_twist(xi)
    w, v = xi[:3], xi[3:]
    T = np.eye(4)
    T[:3, :3] = so3_exp(w)
    T[:3, 3] = _left_jacobian(w) @ v
    return T


def se3_log(T: ArrayLike) -> Array:
    """Exponential coordinates ``(omega, v)`` (6,) of the rigid transform T (4, 4);
    ``|omega|`` in [0, pi]; ``se3_exp(se3_log(T)) == T``."""
    T = np.asarray(T, dtype=float)
    if T.shape != (4, 4):
        raise ValueError(f"T must be a 4x4 transform, got shape {T.shape}")
    w = so3_log(T[:3, :3])
    v = _left_jacobian_inv(w) @ T[:3, 3]
    return np.concatenate([w, v])


@dataclass(frozen=True)
class Screw:
    """A screw motion: unit screw axis and the angle moved along it.

    Attributes:
        S: unit screw axis (omega, v) (6,), see the module conventions.
        theta: angle [rad] for a rotating screw, distance [m] for a translation (>= 0).
    """

    S: Array
    theta: float

    @property
    def is_translation(self) -> bool:
        """True when the screw has no rotation (omega = 0)."""
        return bool(np.linalg.norm(self.S[:3]) < 0.5)

    @property
    def omega(self) -> Array:
        """Unit rotation axis (3,), or zeros for a translation."""
        return self.S[:3]

    @property
    def pitch_m_per_rad(self) -> float:
        """Pitch h = omega . v [m/rad] (0 for pure rotation; inf for a translation)."""
        if self.is_translation:
            return float("inf")
        return float(self.S[:3] @ self.S[3:])

    @property
    def point_on_axis(self) -> Array:
        """The point of the screw axis closest to the frame origin (3,) [m]
        (``q = omega x v``); zeros for a translation."""
        if self.is_translation:
            return np.zeros(3)
        return np.cross(self.S[:3], self.S[3:])

    def transform(self) -> Array:
        """The motion ``exp([S] theta)`` (4, 4)."""
        return se3_exp(self.S * self.theta)


def screw_from_twist(xi: ArrayLike) -> Screw:
    """Split exponential coordinates (6,) into a unit screw axis and an angle."""
    xi = _as_twist(xi)
    nw = float(np.linalg.norm(xi[:3]))
    if nw > ROTATION_EPS_RAD:
        return Screw(S=xi / nw, theta=nw)
    nv = float(np.linalg.norm(xi[3:]))
    if nv < 1e-15:
        # The identity motion: by convention a zero-length translation along +z.
        return Screw(S=np.array([0.0, 0.0, 0.0, 0.0, 0.0, 1.0]), theta=0.0)
    return Screw(S=np.concatenate([np.zeros(3), xi[3:] / nv]), theta=nv)


def screw_from_transform(T: ArrayLike) -> Screw:
    """The screw (axis, angle) of the motion T (4, 4) (angle <= pi for a rotation)."""
    return screw_from_twist(se3_log(T))


def relative_screw(T_a_b0: ArrayLike, T_a_b1: ArrayLike) -> Screw:
    """The screw that moves a body from ``T_a_b0`` to ``T_a_b1`` (both (4, 4)), in the
    body frame of the start: ``T_a_b1 = T_a_b0 @ exp([S] theta)``."""
    T0 = np.asarray(T_a_b0, dtype=float)
    T1 = np.asarray(T_a_b1, dtype=float)
    return screw_from_transform(np.linalg.solve(T0, T1))


def apply_screw(T_a_b0: ArrayLike, S: ArrayLike, theta: float) -> Array:
    """The end pose ``T_a_b0 @ exp([S] theta)`` (4, 4) of a segment that starts at ``T_a_b0``."""
    return np.asarray(T_a_b0, dtype=float) @ se3_exp(_as_twist(S, "S") * float(theta))


def screw_similarity(S1: ArrayLike, S2: ArrayLike, length_scale_m: float = 0.05) -> float:
    """Similarity in [0, 1] of two unit screw axes (6,) (same frame).

    Chosen measure (TRI-STAR groups "similar screw axes" without fixing one):

    * two translations: ``max(0, v1 . v2)`` (same direction);
    * two rotations: ``max(0, w1 . w2) * exp(-d / length_scale_m) * exp(-|h1 - h2| / length_scale_m)``
      with ``d`` the distance [m] between the two axis lines and ``h`` the pitches [m/rad];
    * a rotation and a translation: 0.

    Args:
        length_scale_m: distance [m] at which axis offset / pitch difference cuts the
            similarity by a factor e.
    """
    a = screw_from_twist(_as_twist(S1, "S1"))
    b = screw_from_twist(_as_twist(S2, "S2"))
    if length_scale_m <= 0:
        raise ValueError(f"length_scale_m must be > 0, got {length_scale_m}")
    if a.is_translation and b.is_translation:
        return float(max(0.0, a.S[3:] @ b.S[3:]))
    if a.is_translation != b.is_translation:
        return 0.0
    cos_w = float(max(0.0, a.omega @ b.omega))
    d = line_distance(a.point_on_axis, a.omega, b.point_on_axis, b.omega)
    dh = abs(a.pitch_m_per_rad - b.pitch_m_per_rad)
    return cos_w * float(np.exp(-d / length_scale_m)) * float(np.exp(-dh / length_scale_m))


def line_distance(p1: ArrayLike, u1: ArrayLike, p2: ArrayLike, u2: ArrayLike) -> float:
    """Distance [m] between the lines ``p1 + s u1`` and ``p2 + s u2`` (unit directions (3,))."""
    p1, u1, p2, u2 = (np.asarray(x, dtype=float) for x in (p1, u1, p2, u2))
    n = np.cross(u1, u2)
    nn = float(np.linalg.norm(n))
    dp = p2 - p1
    if nn < 1e-9:  # parallel
        return float(np.linalg.norm(dp - (dp @ u1) * u1))
    return float(abs(dp @ n) / nn)


def swing_twist_angle(R: ArrayLike, axis: ArrayLike) -> float:
    """Twist angle [rad] in (-pi, pi] of the rotation R (3, 3) about the unit ``axis`` (3,)
    (the swing-twist decomposition ``R = R_swing R_twist(axis)`` via the quaternion)."""
    R = np.asarray(R, dtype=float)
    a = np.asarray(axis, dtype=float)
    a = a / np.linalg.norm(a)
    w = so3_log(R)
    th = float(np.linalg.norm(w))
    if th < 1e-12:
        return 0.0
    qw = np.cos(th / 2.0)
    qv = np.sin(th / 2.0) * w / th
    proj = float(qv @ a)
    # qw >= 0 because th is in [0, pi], so the result lies in [-pi, pi].
    return float(2.0 * np.arctan2(proj, qw))

"""Rigid transforms in SE(3) and rotations in SO(3), numpy only.

Conventions (stated once for the whole project):

* ``T_a_b`` is a 4x4 homogeneous matrix that maps points expressed in frame
  ``b`` into frame ``a``: ``p_a = T_a_b @ [p_b, 1]``. Composition chains the
  inner frame names: ``T_a_c = T_a_b @ T_b_c``.
* ``R_a_b`` is the 3x3 rotation part of ``T_a_b``; ``p_a_b`` its translation
  (the origin of ``b`` expressed in ``a``), in metres.
* Quaternions are ``(w, x, y, z)`` as in MuJoCo, unit norm. ``q`` and ``-q``
  are the same rotation; :func:`quat_canonical` picks ``w >= 0``.
* Angles in radians.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

Array = NDArray[np.float64]

_EPS = 1e-12
#: The identity (4, 4), copied where a transform starts from it (``np.eye`` allocates and
#: fills one each call; a copy of this one is the same array, faster).
_EYE4 = np.eye(4)
_EYE4.flags.writeable = False


def vec_norm(v: ArrayLike) -> float:
    """Euclidean norm of a vector (or the Frobenius norm of an array): ``np.linalg.norm``'s
    own arithmetic (the square root of the raveled array's dot product with itself, so the
    same bits), without its argument handling, which costs several times the arithmetic
    on a 3-vector in the control loop."""
    x = v if type(v) is np.ndarray and v.dtype == np.float64 else np.asarray(v, dtype=float)
    x = x.ravel(order="K")
    return math.sqrt(x.dot(x))


def cross3(a: Array, b: Array) -> Array:
    """The cross product (3,) of two 3-vectors: ``np.cross``'s arithmetic (each component
    one product less another, in float64), in scalars, without its axis handling."""
    a0, a1, a2 = float(a[0]), float(a[1]), float(a[2])
    b0, b1, b2 = float(b[0]), float(b[1]), float(b[2])
    return np.array([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0])


def clip_scalar(x: float, lo: float, hi: float) -> float:
    """``x`` clipped to ``[lo, hi]`` (NaN stays NaN, as with ``np.clip``), for a scalar."""
    return min(max(x, lo), hi)


def make_T(R: ArrayLike, p: ArrayLike) -> Array:
    """Homogeneous transform from rotation ``R`` (3, 3) and translation ``p`` (3,) [m]."""
    T = _EYE4.copy()
    T[:3, :3] = np.asarray(R, dtype=float)
    T[:3, 3] = np.asarray(p, dtype=float)
    return T


def T_inv(T: ArrayLike) -> Array:
    """Inverse of a rigid transform (4, 4), exact for rigid motions."""
    T = np.asarray(T, dtype=float)
    R = T[:3, :3]
    out = _EYE4.copy()
    out[:3, :3] = R.T
    out[:3, 3] = -R.T @ T[:3, 3]
    return out


def transform_points(T_a_b: ArrayLike, p_b: ArrayLike) -> Array:
    """Map points (N, 3) or (3,) from frame ``b`` into frame ``a``."""
    T = np.asarray(T_a_b, dtype=float)
    p = np.asarray(p_b, dtype=float)
    return p @ T[:3, :3].T + T[:3, 3]


def skew(v: ArrayLike) -> Array:
    """The 3x3 cross-product matrix of ``v`` (3,)."""
    x, y, z = np.asarray(v, dtype=float)
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def R_from_axis_angle(axis: ArrayLike, angle: float) -> Array:
    """Rotation by ``angle`` [rad] about the unit vector ``axis`` (3,) (Rodrigues)."""
    a = np.asarray(axis, dtype=float)
    n = np.linalg.norm(a)
    if n < _EPS:
        return np.eye(3)
    a = a / n
    K = skew(a)
    return np.eye(3) + np.sin(angle) * K + (1.0 - np.cos(angle)) * (K @ K)


def so3_exp(omega: ArrayLike) -> Array:
    """Exponential map: rotation vector ``omega`` (3,) [rad] to R (3, 3)."""
    w = np.asarray(omega, dtype=float)
    theta = float(np.linalg.norm(w))
    if theta < _EPS:
        return np.eye(3) + skew(w)
    return R_from_axis_angle(w / theta, theta)


def so3_log(R: ArrayLike) -> Array:
    """Logarithm map: R (3, 3) to rotation vector (3,) with norm in [0, pi]."""
    R = np.asarray(R, dtype=float)
    # (A scalar min/max instead of np.clip and the diagonal summed in np.trace's order: the
    # same values, a fifth of the time; this runs in every IK iteration.)
    cos_t = min(1.0, max(-1.0, (float(R[0, 0]) + float(R[1, 1]) + float(R[2, 2]) - 1.0) / 2.0))
    theta = float(np.arccos(cos_t))
    if theta < 1e-9:
        return np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]]) / 2.0
    if np.pi - theta < 0.05:
        # Near pi (within d = 0.05 rad): the axis from the symmetric part,
        # (R + R^T)/2 = cos(t) I + (1 - cos(t)) a a^T, its sign from the skew part
        # (2 sin(t) a), the angle by atan2. There arccos resolves the angle only to
        # ~1e-16 / d^2: the skew part divided by 2 sin(t) from it gave an axis off in
        # length by 2e-4 at d = 1e-6 (a round trip off by 1.6e-3), and the diagonal's axis
        # of either sign turned by 2 d the wrong way (found by hypothesis). Beyond 0.05 rad
        # the general form is good to ~1e-13. The IK's small errors never come this close.
        A = ((R + R.T) / 2.0 - cos_t * np.eye(3)) / (1.0 - cos_t)
        i = int(np.argmax(np.diag(A)))
        a = A[:, i] / np.sqrt(max(A[i, i], _EPS))
        a = a / np.linalg.norm(a)
        w = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
        if float(a @ w) < 0.0:
            a = -a
        return a * math.atan2(float(np.linalg.norm(w)) / 2.0, cos_t)
    w = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    return w * theta / (2.0 * np.sin(theta))



def snap_pose(T: ArrayLike, step: float = 1e-6) -> Array:
    """``T`` (4, 4) on a grid: its translation rounded to ``step`` [m] and its rotation
    vector to ``step`` [rad], the rotation rebuilt from the rounded vector (exactly
    orthonormal to rounding). Two estimates that differ by far less than ``step`` (the
    same registration summed in another thread order, ~1e-10) come out equal, but for
    the rare pair that straddles a grid line."""
    T = np.asarray(T, dtype=float)
    if T.shape != (4, 4) or not np.all(np.isfinite(T)):
        raise ValueError(f"T must be a finite (4, 4) transform, got shape {T.shape}")
    if not step > 0.0:
        raise ValueError(f"step must be > 0, got {step}")
    out = np.eye(4)
    out[:3, :3] = so3_exp(np.round(so3_log(T[:3, :3]) / step) * step)
    out[:3, 3] = np.round(T[:3, 3] / step) * step
    return out

def rotation_angle(R: ArrayLike) -> float:
    """Angle [rad] in [0, pi] of the rotation R (3, 3)."""
    R = np.asarray(R, dtype=float)
    return float(np.arccos(min(1.0, max(-1.0, (float(R[0, 0]) + float(R[1, 1]) + float(R[2, 2]) - 1.0) / 2.0))))


def angle_between_rotations(R_a: ArrayLike, R_b: ArrayLike) -> float:
    """Geodesic distance [rad] between two rotations (3, 3)."""
    return rotation_angle(np.asarray(R_a, dtype=float).T @ np.asarray(R_b, dtype=float))


def quat_canonical(q: ArrayLike) -> Array:
    """Unit quaternion (w, x, y, z) with w >= 0 (the sign ambiguity removed)."""
    q = np.asarray(q, dtype=float)
    q = q / vec_norm(q)
    return -q if q[0] < 0 else q


def quat_to_R(q: ArrayLike) -> Array:
    """Rotation matrix (3, 3) of the quaternion (w, x, y, z); normalises it first."""
    w, x, y, z = np.asarray(q, dtype=float) / vec_norm(q)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def R_to_quat(R: ArrayLike) -> Array:
    """Quaternion (w, x, y, z), w >= 0, of the rotation matrix R (3, 3) (Shepperd)."""
    R = np.asarray(R, dtype=float)
    # The diagonal summed in np.trace's order and math.sqrt for np.sqrt: the same values.
    tr = float(R[0, 0]) + float(R[1, 1]) + float(R[2, 2])
    if tr > 0:
        s = 2.0 * math.sqrt(tr + 1.0)
        q = np.array([0.25 * s, (R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s])
    elif R[0, 0] > R[1, 1] and R[0, 0] > R[2, 2]:
        s = 2.0 * np.sqrt(1.0 + R[0, 0] - R[1, 1] - R[2, 2])
        q = np.array([(R[2, 1] - R[1, 2]) / s, 0.25 * s, (R[0, 1] + R[1, 0]) / s, (R[0, 2] + R[2, 0]) / s])
    elif R[1, 1] > R[2, 2]:
        s = 2.0 * np.sqrt(1.0 + R[1, 1] - R[0, 0] - R[2, 2])
        q = np.array([(R[0, 2] - R[2, 0]) / s, (R[0, 1] + R[1, 0]) / s, 0.25 * s, (R[1, 2] + R[2, 1]) / s])
    else:
        s = 2.0 * np.sqrt(1.0 + R[2, 2] - R[0, 0] - R[1, 1])
        q = np.array([(R[1, 0] - R[0, 1]) / s, (R[0, 2] + R[2, 0]) / s, (R[1, 2] + R[2, 1]) / s, 0.25 * s])
    return quat_canonical(q)


def quat_mul(q1: ArrayLike, q2: ArrayLike) -> Array:
    """Hamilton product q1 * q2 (w, x, y, z): the rotation q2 followed by q1 in the fixed frame."""
    w1, x1, y1, z1 = np.asarray(q1, dtype=float)
    w2, x2, y2, z2 = np.asarray(q2, dtype=float)
    return np.array(
        [
            w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
            w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
            w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
            w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
        ]
    )


def quat_conj(q: ArrayLike) -> Array:
    """Conjugate (inverse for a unit quaternion)."""
    q = np.asarray(q, dtype=float)
    return np.array([q[0], -q[1], -q[2], -q[3]])


def quat_angle(q1: ArrayLike, q2: ArrayLike) -> float:
    """Rotation angle [rad] between two unit quaternions, invariant to the sign of either."""
    d = abs(float(np.dot(np.asarray(q1, dtype=float), np.asarray(q2, dtype=float))))
    d /= float(np.linalg.norm(q1) * np.linalg.norm(q2))
    return 2.0 * float(np.arccos(np.clip(d, -1.0, 1.0)))


def quat_slerp(q0: ArrayLike, q1: ArrayLike, t: float) -> Array:
    """Spherical interpolation from q0 (t=0) to q1 (t=1) along the shorter arc."""
    q0 = quat_canonical(q0)
    q1 = np.asarray(q1, dtype=float) / np.linalg.norm(q1)
    d = float(np.dot(q0, q1))
    if d < 0:
        q1, d = -q1, -d
    if d > 0.9995:
        q = q0 + t * (q1 - q0)
        return q / np.linalg.norm(q)
    th = np.arccos(d)
    return (np.sin((1 - t) * th) * q0 + np.sin(t * th) * q1) / np.sin(th)


def R_from_two_axes(x_axis: ArrayLike, z_hint: ArrayLike) -> Array:
    """Right-handed rotation whose x column is ``x_axis`` and whose z column is as close
    as possible to ``z_hint`` (both (3,), need not be unit). Raises if they are parallel."""
    x = np.asarray(x_axis, dtype=float)
    x = x / np.linalg.norm(x)
    z = np.asarray(z_hint, dtype=float)
    z = z - np.dot(z, x) * x
    nz = np.linalg.norm(z)
    if nz < 1e-9:
        raise ValueError(f"z_hint {np.asarray(z_hint).tolist()} is parallel to x_axis {x.tolist()}")
    z = z / nz
    y = np.cross(z, x)
    return np.column_stack([x, y, z])


def is_rotation(R: ArrayLike, tol: float = 1e-6) -> bool:
    """True when R (3, 3) is orthonormal with determinant +1 within ``tol``."""
    R = np.asarray(R, dtype=float)
    return R.shape == (3, 3) and np.allclose(R.T @ R, np.eye(3), atol=tol) and abs(np.linalg.det(R) - 1) < tol


def check_transform(T: ArrayLike, name: str = "T", tol: float = 1e-6) -> Array:
    """Validate a rigid transform at a boundary; returns it as float (4, 4) or raises ValueError
    naming ``name`` and what is wrong."""
    T = np.asarray(T, dtype=float)
    if T.shape != (4, 4):
        raise ValueError(f"{name} must be a 4x4 homogeneous transform, got shape {T.shape}")
    if not np.all(np.isfinite(T)):
        raise ValueError(f"{name} contains NaN or inf: {T.tolist()}")
    if not np.allclose(T[3], [0, 0, 0, 1], atol=tol):
        raise ValueError(f"{name} last row must be [0, 0, 0, 1], got {T[3].tolist()}")
    if not is_rotation(T[:3, :3], tol=max(tol, 1e-5)):
        raise ValueError(f"{name} rotation part is not orthonormal with det +1: {T[:3, :3].tolist()}")
    return T


def assert_T_close(T_a: ArrayLike, T_b: ArrayLike, atol_m: float = 1e-6, atol_rad: float = 1e-6) -> None:
    """Assert two transforms agree within ``atol_m`` [m] in position and ``atol_rad`` in rotation."""
    T_a = np.asarray(T_a, dtype=float)
    T_b = np.asarray(T_b, dtype=float)
    dp = float(np.linalg.norm(T_a[:3, 3] - T_b[:3, 3]))
    dr = angle_between_rotations(T_a[:3, :3], T_b[:3, :3])
    if dp > atol_m or dr > atol_rad:
        raise AssertionError(f"transforms differ by {dp:.3e} m and {dr:.3e} rad (tolerances {atol_m}, {atol_rad})")


def T_from_pos_quat(p: ArrayLike, q: ArrayLike) -> Array:
    """Transform from a position (3,) [m] and a quaternion (w, x, y, z)."""
    return make_T(quat_to_R(q), p)


def pos_quat_from_T(T: ArrayLike) -> tuple[Array, Array]:
    """Position (3,) and canonical quaternion (4,) of a transform."""
    T = np.asarray(T, dtype=float)
    return T[:3, 3].copy(), R_to_quat(T[:3, :3])


#: Peak over mean speed of the minimum-jerk profile :func:`min_jerk` (15/8): a move of
#: length L [m or rad] at peak speed v [per s] takes ``MIN_JERK_PEAK * L / v`` [s].
MIN_JERK_PEAK = 1.875


def min_jerk(s: float | Array) -> float | Array:
    """Minimum-jerk time scaling 10 s^3 - 15 s^4 + 6 s^5 for phase s in [0, 1] (clipped)."""
    s = np.clip(s, 0.0, 1.0)
    return 10 * s**3 - 15 * s**4 + 6 * s**5

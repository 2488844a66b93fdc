"""Properties of the SE(3)/SO(3) helpers and of the oriented bounding box."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from robot_handover.geometry.bbox import OrientedBox, min_volume_obb, width_profile
from robot_handover.geometry.transforms import (
    R_to_quat,
    T_inv,
    angle_between_rotations,
    check_transform,
    clip_scalar,
    cross3,
    is_rotation,
    make_T,
    quat_angle,
    quat_canonical,
    quat_mul,
    quat_to_R,
    so3_exp,
    so3_log,
    transform_points,
    vec_norm,
)

finite = st.floats(-10.0, 10.0, allow_nan=False, allow_infinity=False)
vec3 = st.tuples(finite, finite, finite).map(np.array)
unit_quat = (
    st.tuples(*[st.floats(-1.0, 1.0, allow_nan=False)] * 4)
    .filter(lambda q: np.linalg.norm(q) > 0.1)
    .map(lambda q: np.array(q) / np.linalg.norm(q))
)
# Rotation vectors with norm below pi (the log map's range), including values near pi.
rotvec = st.tuples(
    st.tuples(*[st.floats(-1.0, 1.0, allow_nan=False)] * 3).filter(lambda a: np.linalg.norm(a) > 1e-3),
    st.floats(0.0, np.pi - 1e-7),
).map(lambda t: np.array(t[0]) / np.linalg.norm(t[0]) * t[1])


def T_of(q: np.ndarray, p: np.ndarray) -> np.ndarray:
    return make_T(quat_to_R(q), p)


SETTINGS = settings(max_examples=60, deadline=None)


@SETTINGS
@given(unit_quat, vec3, unit_quat, vec3, unit_quat, vec3)
def test_composition_is_associative(q1, p1, q2, p2, q3, p3):
    A, B, C = T_of(q1, p1), T_of(q2, p2), T_of(q3, p3)
    np.testing.assert_allclose((A @ B) @ C, A @ (B @ C), atol=1e-9)


@SETTINGS
@given(unit_quat, vec3, st.lists(vec3, min_size=1, max_size=5))
def test_inverse_undoes_transform(q, p, pts):
    T = T_of(q, p)
    np.testing.assert_allclose(T @ T_inv(T), np.eye(4), atol=1e-9)
    P = np.array(pts)
    np.testing.assert_allclose(transform_points(T_inv(T), transform_points(T, P)), P, atol=1e-9)
    check_transform(T_inv(T))


@SETTINGS
@given(unit_quat)
def test_quaternion_round_trip_and_sign(q):
    R = quat_to_R(q)
    assert is_rotation(R)
    q2 = R_to_quat(R)
    assert q2[0] >= 0
    # Same rotation up to sign: the angle between them is zero either way.
    assert quat_angle(q, q2) < 1e-6
    assert quat_angle(q, -q) < 1e-6
    np.testing.assert_allclose(quat_to_R(-q), R, atol=1e-12)
    np.testing.assert_allclose(np.abs(quat_canonical(q)), np.abs(q2), atol=1e-7)


@SETTINGS
@given(unit_quat, unit_quat)
def test_quaternion_product_matches_matrix_product(q1, q2):
    np.testing.assert_allclose(quat_to_R(quat_mul(q1, q2)), quat_to_R(q1) @ quat_to_R(q2), atol=1e-9)


@SETTINGS
@given(rotvec)
def test_so3_exp_log_round_trip(w):
    R = so3_exp(w)
    assert is_rotation(R)
    w2 = so3_log(R)
    # Near pi the log is only determined up to the axis sign when theta == pi; below it is unique.
    assert angle_between_rotations(so3_exp(w2), R) < 1e-6
    if np.linalg.norm(w) < np.pi - 1e-3:
        np.testing.assert_allclose(w2, w, atol=1e-6)


@pytest.mark.parametrize("axis", [[1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 1, 0], [1, -2, 3]])
def test_so3_log_at_pi(axis):
    a = np.array(axis, dtype=float) / np.linalg.norm(axis)
    R = so3_exp(np.pi * a)
    w = so3_log(R)
    assert abs(np.linalg.norm(w) - np.pi) < 1e-6
    assert abs(abs(np.dot(w / np.linalg.norm(w), a)) - 1.0) < 1e-6
    assert angle_between_rotations(so3_exp(w), R) < 1e-6


# --------------------------------------------------------------------------- oriented bounding box


def box_points(extents, R, c, n=400, seed=0):
    """The 8 corners plus ``n`` points inside a box of ``extents`` at rotation R, centre c."""
    rng = np.random.default_rng(seed)
    e = np.asarray(extents, dtype=float)
    corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * e / 2
    inner = rng.uniform(-0.5, 0.5, (n, 3)) * e
    return np.vstack([corners, inner]) @ np.asarray(R).T + c


@SETTINGS
@given(
    rotvec,
    vec3,
    st.tuples(st.floats(0.05, 0.5), st.floats(0.05, 0.5), st.floats(0.05, 0.5)),
    st.integers(0, 10_000),
)
def test_obb_recovers_known_box_and_contains_all(w, c, ext, seed):
    R = so3_exp(w)
    pts = box_points(ext, R, c, seed=seed)
    box = min_volume_obb(pts)
    assert isinstance(box, OrientedBox)
    assert np.all(box.contains(pts, tol_m=1e-9))
    # The known box is feasible, so the minimum cannot be larger (up to round-off)...
    assert box.volume_m3 <= np.prod(ext) * (1 + 1e-9)
    # ...and the corners force it to be that box: extents sorted descending, axes right-handed.
    np.testing.assert_allclose(box.extents_m, np.sort(ext)[::-1], rtol=1e-6, atol=1e-9)
    assert np.linalg.det(box.axes) == pytest.approx(1.0, abs=1e-9)
    assert np.all(np.diff(box.extents_m) <= 1e-12)


def test_obb_primary_axis_of_a_rod():
    R = so3_exp([0.4, -0.9, 0.2])
    pts = box_points([0.30, 0.03, 0.02], R, [0.5, -0.2, 0.8])
    box = min_volume_obb(pts)
    assert abs(abs(np.dot(box.axes[:, 0], R[:, 0])) - 1.0) < 1e-6
    np.testing.assert_allclose(box.center_m, [0.5, -0.2, 0.8], atol=1e-9)


def test_obb_is_tighter_than_axis_aligned_for_a_rotated_slab():
    R = so3_exp([0.0, 0.0, np.pi / 4])
    pts = box_points([0.2, 0.05, 0.01], R, [0, 0, 0])
    aabb_volume = np.prod(pts.max(0) - pts.min(0))
    assert min_volume_obb(pts).volume_m3 < 0.5 * aabb_volume


def test_obb_degenerate_sets_and_bad_input():
    flat = np.array([[0, 0, 0], [1, 0, 0], [0, 2, 0], [1, 2, 0.0]])
    np.testing.assert_allclose(min_volume_obb(flat).extents_m, [2, 1, 0], atol=1e-12)
    seg = np.array([[0, 0, 0], [1, 1, 1.0]])
    np.testing.assert_allclose(min_volume_obb(seg).extents_m, [np.sqrt(3), 0, 0], atol=1e-12)
    with pytest.raises(ValueError, match="N, 3"):
        min_volume_obb(np.zeros((0, 3)))
    with pytest.raises(ValueError, match="NaN"):
        min_volume_obb(np.array([[0, 0, np.nan]]))


def test_width_profile_of_a_stepped_rod():
    rng = np.random.default_rng(1)
    # A 0.1 m x 0.028 m x 0.02 m handle followed by a 0.1 m x 0.006 m x 0.006 m shaft along x.
    handle = rng.uniform([0, -0.014, -0.010], [0.1, 0.014, 0.010], (4000, 3))
    shaft = rng.uniform([0.1, -0.003, -0.003], [0.2, 0.003, 0.003], (2000, 3))
    prof = width_profile(np.vstack([handle, shaft]), axis=[1, 0, 0], n_bins=10)
    assert prof.width_m.shape == (10,)
    # PCA of a sampled 28 x 20 mm section: the width axis is y within a few degrees.
    assert abs(np.dot(prof.width_axis, [0, 1, 0])) > np.cos(np.radians(3))
    # Bins away from the step (whose edge falls within sampling noise of x = 0.1 m).
    np.testing.assert_allclose(prof.width_m[:4], 0.028, atol=1.5e-3)
    np.testing.assert_allclose(prof.thickness_m[:4], 0.020, atol=1.5e-3)
    np.testing.assert_allclose(prof.width_m[6:], 0.006, atol=1e-3)
    assert prof.count.sum() == 6000
    with pytest.raises(ValueError, match="parallel"):
        width_profile(handle, axis=[1, 0, 0], width_axis=[2, 0, 0])


@settings(max_examples=200, deadline=None)
@given(st.lists(st.floats(-3.0, 3.0), min_size=3, max_size=3), st.lists(st.floats(-2.0, 2.0), min_size=3, max_size=3),
       st.floats(-5e-9, 5e-9))
def test_snap_pose_is_near_idempotent_and_merges_rounding_noise(w, p, eps) -> None:
    """A snapped pose is a rotation, within a grid step of the input, a fixed point of the
    snap, and the same for an input perturbed by rounding noise unless it straddles a
    grid line (the replay's determinism, ``perception.locator``)."""
    from robot_handover.geometry import snap_pose, so3_exp

    T = np.eye(4)
    T[:3, :3], T[:3, 3] = so3_exp(np.asarray(w)), np.asarray(p)
    S = snap_pose(T)
    assert np.allclose(S[:3, :3] @ S[:3, :3].T, np.eye(3), atol=1e-12)
    assert np.abs(S[:3, 3] - T[:3, 3]).max() <= 0.5e-6 + 1e-12
    assert angle_between_rotations(S[:3, :3], T[:3, :3]) <= 1e-5
    assert np.allclose(snap_pose(S), S, atol=1e-12)
    T2 = T.copy()
    T2[:3, 3] += eps
    grid = np.abs(np.round(T[:3, 3] / 1e-6) * 1e-6 - T[:3, 3])
    if np.all(np.abs(grid - 0.5e-6) > 1e-8):  # no coordinate on a grid line's edge
        assert np.array_equal(snap_pose(T2)[:3, 3], S[:3, 3])


def test_snap_pose_refuses_a_non_transform() -> None:
    from robot_handover.geometry import snap_pose

    with pytest.raises(ValueError, match="4, 4"):
        snap_pose(np.eye(3))
    with pytest.raises(ValueError, match="step"):
        snap_pose(np.eye(4), step=0.0)


def test_fast_vector_helpers_give_numpys_bits() -> None:
    """The control loop's scalar helpers must give numpy's results bit for bit (the episode
    fingerprints rest on it): norms of vectors, strided columns and matrices, cross
    products, and clipping (NaN kept)."""
    rng = np.random.default_rng(7)
    for _ in range(2000):
        a, b = rng.normal(size=3) * 10.0 ** rng.uniform(-6, 3), rng.normal(size=3)
        M = rng.normal(size=(3, 4))
        assert vec_norm(a) == np.linalg.norm(a)
        assert vec_norm(M[:, 1]) == np.linalg.norm(M[:, 1])
        assert vec_norm(M) == np.linalg.norm(M)
        assert vec_norm([1, 2, 2]) == 3.0
        assert np.array_equal(cross3(a, b), np.cross(a, b))
        assert np.array_equal(cross3(M[:, 0], b), np.cross(M[:, 0], b))
        x = float(rng.normal())
        assert clip_scalar(x, -0.5, 0.5) == float(np.clip(x, -0.5, 0.5))
    assert np.isnan(clip_scalar(float("nan"), 0.0, 1.0))


@pytest.mark.parametrize("d", [0.0, 1e-10, 1e-8, 1e-6, 1e-4, 1e-2, 0.049, 0.051, 0.3])
def test_so3_log_round_trips_near_pi(d):
    """Within d of pi arccos resolves the angle only to ~1e-16 / d^2 and the skew part's
    axis is tiny: the log took the axis from the diagonal with either sign, or divided by a
    sine off by 2e-4 (round trips off by 5e-8 and 1.6e-3)."""
    rng = np.random.default_rng(7)
    for _ in range(50):
        a = rng.normal(size=3)
        a /= np.linalg.norm(a)
        R = so3_exp(a * (np.pi - d))
        w = so3_log(R)
        assert np.linalg.norm(w) <= np.pi + 1e-12
        np.testing.assert_allclose(so3_exp(w), R, atol=1e-11)

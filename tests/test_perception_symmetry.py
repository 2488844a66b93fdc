"""Symmetries about the bounding-box centre, near symmetries, the colour term and the
merge of self-occluded clusters."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from robot_handover.geometry.transforms import R_from_axis_angle, make_T
from robot_handover.perception.registration import colour_ratio, model_surface, same_surface
from robot_handover.perception.segmentation import merge_occluded
from robot_handover.perception.symmetry import (
    about_point,
    describe_symmetries,
    near_symmetries,
    pose_error,
    tool_symmetries,
)
from robot_handover.tools.model import ToolModel, ToolPart


def _plate(offset: bool, notch: bool = False) -> ToolModel:
    """A 160 x 20 x 2 mm plate whose frame is at one end (offset) like a scanned ruler; with
    ``notch`` a 4 mm step along one end makes it nearly, not exactly, symmetric."""
    parts = []
    grip = trimesh.creation.box([0.04, 0.02, 0.002])
    grip.apply_translation([0.02, 0.0, 0.0])
    scale = trimesh.creation.box([0.12, 0.02, 0.002])
    scale.apply_translation([0.10, 0.0, 0.0])
    parts = [ToolPart("grip", grip, role="handle"), ToolPart("scale", scale, role="functional")]
    if notch:
        bump = trimesh.creation.box([0.03, 0.02, 0.004])
        bump.apply_translation([0.015, 0.0, 0.003])
        parts.append(ToolPart("bump", bump, role="handle"))
    if not offset:
        for p in parts:
            p.mesh.apply_translation([-0.08, 0.0, 0.0])
    rgba = {"grip": (0.1, 0.1, 0.1, 1.0), "scale": (1.0, 1.0, 0.5, 1.0), "bump": (0.1, 0.1, 0.1, 1.0)}
    return ToolModel(name="plate", parts=tuple(parts), mass_kg=0.05, com_tool_m=np.zeros(3),
                     inertia_com_kgm2=np.eye(3) * 1e-5, rgba=rgba)


def test_symmetries_are_found_about_the_bounding_box_centre() -> None:
    plate = _plate(offset=True)
    syms = tool_symmetries(plate)
    # A plain plate: the half-turns about its three axes through its centre (x = 80 mm).
    assert len(syms) == 4 and describe_symmetries(syms) == "2-fold about x + half-turn"
    S = about_point(R_from_axis_angle([0, 0, 1], np.pi), [0.08, 0.0, 0.0])
    assert any(np.allclose(S, Q, atol=1e-6) for Q in syms)
    # The turned plate's pose is no error modulo the symmetry, translation included.
    T = make_T(R_from_axis_angle([0, 0, 1], 0.3), [0.1, 0.2, 0.0])
    dt, dr = pose_error(T @ S, T, syms)
    assert dt < 1e-9 and dr < 1e-6
    # Without the symmetries the same poses are 160 mm and 180° apart.
    dt0, dr0 = pose_error(T @ S, T, (np.eye(3),))
    assert dt0 == pytest.approx(0.16, abs=1e-9) and np.degrees(dr0) == pytest.approx(180.0)


def test_near_symmetries_list_the_flips_of_a_nearly_symmetric_tool() -> None:
    notched = _plate(offset=False, notch=True)
    mc = model_surface(notched)
    assert describe_symmetries(tool_symmetries(notched)) == "none"
    near = near_symmetries(notched, mc.axes)
    # The half-turns about the long and the cross axis move the 4 mm step off the surface by about
    # its height (2.5–8 mm): near symmetries to be decided by the registration.
    assert len(near) >= 2
    for S in near:
        assert np.allclose(S[:3, :3] @ S[:3, :3].T, np.eye(3), atol=1e-9)
    plain = _plate(offset=False)
    assert near_symmetries(plain, model_surface(plain).axes) == ()  # exact symmetries need no decision
    T = np.eye(4)
    assert same_surface(T, T @ tool_symmetries(plain)[1], model_surface(plain), 0.005)
    assert not same_surface(T, T @ near[0], mc, 0.0005)


def test_colour_ratio_prefers_the_grouping_that_explains_the_colours() -> None:
    rng = np.random.default_rng(0)
    shade = rng.uniform(0.6, 1.0, size=(200, 1))  # lighting spreads both parts alike
    colours = np.vstack([shade[:100] * [0.1, 0.1, 0.1], shade[100:] * [1.0, 1.0, 0.5]])
    right = np.r_[np.zeros(100, int), np.ones(100, int)]
    wrong = right[::-1].copy()
    wrong[:50] = 0  # a flip mixes the two parts
    assert colour_ratio(colours, right) < 0.1
    assert colour_ratio(colours, wrong) > 0.5
    assert np.isnan(colour_ratio(colours, np.zeros(200, int)))  # one group explains nothing
    # Parts of the model carry their colour group.
    mc = model_surface(_plate(offset=False))
    assert mc.n_colour_groups == 2 and set(np.unique(mc.colour_group)) == {0, 1}


def test_clusters_touching_in_the_image_are_merged() -> None:
    # Three clusters: 0 and 1 two pixels apart in the image (an occluded joint), 2 far away.
    u0, v0 = np.meshgrid(np.arange(10, 30), np.arange(10, 20))
    u1, v1 = np.meshgrid(np.arange(32, 50), np.arange(12, 18))
    u2, v2 = np.meshgrid(np.arange(100, 110), np.arange(10, 20))
    px = np.vstack([np.column_stack([u.ravel(), v.ravel()]) for u, v in ((u0, v0), (u1, v1), (u2, v2))])
    labels = np.r_[np.zeros(u0.size, int), np.ones(u1.size, int), np.full(u2.size, 2)]
    out = merge_occluded(labels, np.array([0, 1, 2]), px, radius_px=4)
    assert set(out[labels == 1]) == {0} and set(out[labels == 2]) == {2}
    assert set(merge_occluded(labels, np.array([0, 1, 2]), px, radius_px=1)) == {0, 1, 2}


def test_distinct_symmetries_are_the_frames_a_located_pose_stands_for() -> None:
    from robot_handover.geometry.transforms import angle_between_rotations
    from robot_handover.perception.symmetry import distinct_symmetries
    from robot_handover.tools import get_tool

    hexagon = tool_symmetries(get_tool("stubby_screwdriver"))  # 6-fold about x
    kept = distinct_symmetries(hexagon, np.deg2rad(60.0))
    assert len(kept) == 6 and np.allclose(kept[0], np.eye(4))
    angles = sorted(float(np.degrees(angle_between_rotations(np.eye(3), S[:3, :3]))) for S in kept)
    assert angles == pytest.approx([0.0, 60.0, 60.0, 120.0, 120.0, 180.0], abs=1e-6)
    assert len(distinct_symmetries(hexagon, np.deg2rad(90.0))) == 3  # 0, 120 and 240 deg
    plate = tool_symmetries(_plate(offset=True))  # the three half-turns about the centre
    assert len(distinct_symmetries(plate, np.deg2rad(60.0))) == 4

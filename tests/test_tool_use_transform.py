"""Eq 10: the tool-hand transform from noisy position pairs."""

import numpy as np
import pytest

from robot_handover.planning.tool_use.tool_transform import estimate_tool_hand_transform, hand_position_for


def test_pseudo_inverse_recovers_tool_tip_within_5mm():
    # Hand held at the skill's fixed orientation; the tool centre point sits at a fixed
    # offset in the hand frame, here 0.42 m ahead and 0.06 m to the side, 0.09 m below.
    rng = np.random.default_rng(7)
    offset = np.array([0.42, -0.06, -0.09])
    # 12 hand placements spread over the region the hand will work in (30 x 30 x 10 cm).
    X_h = np.array([0.55, 0.0, 0.15]) + rng.uniform(-1, 1, size=(12, 3)) * [0.15, 0.15, 0.05]
    X_tcp = X_h + offset
    # Noise: the tool centre point from the head cloud's centroid, sigma 3 mm per axis
    # (depth-camera noise), the hand from joint encoders, sigma 0.5 mm.
    X_tcp_meas = X_tcp + rng.normal(0, 0.003, X_tcp.shape)
    X_h_meas = X_h + rng.normal(0, 0.0005, X_h.shape)
    T_th = estimate_tool_hand_transform(X_tcp_meas, X_h_meas)
    # Tool-centre-point targets of the task: the hand positions they need lie in that region.
    targets = np.array([0.55, 0.0, 0.15]) + offset + rng.uniform(-1, 1, size=(20, 3)) * [0.12, 0.12, 0.03]
    p_h = hand_position_for(T_th, targets)
    err = np.linalg.norm(p_h + offset - targets, axis=1)
    assert err.max() <= 0.005, err.max()


def test_rejects_too_few_or_planar_pairs():
    X = np.random.default_rng(0).normal(size=(3, 3))
    with pytest.raises(ValueError, match="n >= 4"):
        estimate_tool_hand_transform(X, X)
    flat = np.column_stack([np.random.default_rng(1).normal(size=(6, 2)), np.zeros(6)])
    with pytest.raises(ValueError, match="degenerate"):
        estimate_tool_hand_transform(flat, flat)

"""The tool-hand transform from position pairs by the pseudo-inverse of eq 10 (paper 004 §III-H).

Rows of ``X_tcp`` and ``X_h`` are homogeneous positions ``[x, y, z, 1]`` of the tool centre
point and of the hand measured at ``n >= 4`` hand placements that are not all in one
plane (the paper asks for non-collinear points; an affine 3D map needs four points that
span a volume). ``T_th = X_tcp^+ X_h`` (4, 4) then maps a tool-centre-point position to
the hand position that puts the tool there: ``[p_h, 1] = [p_tcp, 1] T_th`` (row vectors,
as in eq 10). The map holds for the hand orientation at which the pairs were taken,
which is the orientation the skill keeps (§III-D: goal orientation = start orientation).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

Array = NDArray[np.float64]


def _homogeneous(X: ArrayLike, name: str) -> Array:
    X = np.asarray(X, dtype=float)
    if X.ndim != 2 or X.shape[1] != 3:
        raise ValueError(f"{name}: expected (n, 3) positions [m], got shape {X.shape}")
    return np.column_stack([X, np.ones(len(X))])


def estimate_tool_hand_transform(X_tcp: ArrayLike, X_h: ArrayLike) -> Array:
    """``T_th`` (4, 4) of eq 10 from tool-centre-point (n, 3) and hand (n, 3) positions [m]."""
    A = _homogeneous(X_tcp, "X_tcp")
    B = _homogeneous(X_h, "X_h")
    if len(A) != len(B):
        raise ValueError(f"X_tcp has {len(A)} rows but X_h has {len(B)}")
    if len(A) < 4:
        raise ValueError(f"eq 10 needs n >= 4 position pairs, got {len(A)}")
    centred = A[:, :3] - A[:, :3].mean(axis=0)
    s = np.linalg.svd(centred, compute_uv=False)
    if s[-1] < 1e-3 * max(s[0], 1e-12):
        raise ValueError(f"tool-centre-point positions are degenerate (singular values {s}); spread them in 3D")
    return np.linalg.pinv(A) @ B


def hand_position_for(T_th: Array, p_tcp: ArrayLike) -> Array:
    """Hand position(s) (3,) or (n, 3) [m] that place the tool centre point at ``p_tcp``."""
    p = np.asarray(p_tcp, dtype=float)
    single = p.ndim == 1
    out = np.column_stack([np.atleast_2d(p), np.ones(len(np.atleast_2d(p)))]) @ T_th
    return out[0, :3] if single else out[:, :3]


def tool_position_for(T_th: Array, p_h: ArrayLike) -> Array:
    """Tool-centre-point position(s) for hand position(s) ``p_h`` (inverse map of eq 10) [m]."""
    p = np.atleast_2d(np.asarray(p_h, dtype=float))
    out = np.column_stack([p, np.ones(len(p))]) @ np.linalg.inv(T_th)
    return out[0, :3] if np.asarray(p_h).ndim == 1 else out[:, :3]

"""The mirror twin of a start-of-use pose: the same use with the tool turned half a turn
about its own primary axis, where the tool's shape and the task's motion allow it.

A learned contact-pose class (000 §II-C) holds the symmetry of the *source* tool's contact:
a knife cuts with its edge, never its spine, so the cut class has no symmetry. A novel tool
may have more: a spoon used to cut (level II) cuts as well with either rim of its bowl.
Turning the spoon by pi about its primary axis x (tool frame) gives a pose that is the
mirror image of the first across the plane through the axis with normal ``R z`` whenever
the tool is mirror-symmetric across its own x-z plane (``y -> -y``: ``Rx(pi) S = M_z S``).
That pose does the same task when the task's motion is mirror-invariant across that plane:
its net effective motion (the learned key-point segments of phase "effective", composed)
moves the contact centre within the plane and turns only about the plane's normal, at
every key point of the effective phase.

Both tests are measured, not assumed: the shape by the 95th percentile of the distance from
the tool's surface samples, mirrored, to the surface (``MIRROR_SHAPE_TOL_M``), the motion by
the share of the contact centre's displacement along the normal and of the rotation about
axes in the plane (``MIRROR_MOTION_TOL``). The planners try the twins only when no learned
orientation can be presented, and the in-hand adjustment counts the rotation to the
nearest of both (``planning.in_hand.usage_adjustment_deg``).
"""

from __future__ import annotations

import functools

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree

from robot_handover.geometry import so3_log
from robot_handover.geometry.screw import apply_screw
from robot_handover.skills.types import TaskSkill
from robot_handover.tools.model import ToolModel

Array = NDArray[np.float64]

#: Largest 95th-percentile distance [m] between the tool's mirrored surface samples and its
#: surface for the tool to count as mirror-symmetric across its x-z plane (1 mm: the metal
#: spoon 0.5 mm, the stubby screwdriver 0.5 mm, the procedural hammer 1.1 mm). A mesh cannot
#: tell an edge from a spine (the procedural knife's blade measures 0.9 mm), so twins are
#: offered to substitutes only (``usage_from``): the source tool's own demonstrations
#: already showed the symmetry its class holds.
MIRROR_SHAPE_TOL_M = 0.001
#: Largest share of the net effective motion out of the mirror plane [-].
MIRROR_MOTION_TOL = 0.25
#: Motion below these counts as none [m], [rad].
MOTION_FLOOR_M = 0.002
MOTION_FLOOR_RAD = float(np.radians(3.0))
#: The half turn about the tool's primary axis (4, 4).
T_TWIN = np.diag([1.0, -1.0, -1.0, 1.0])


@functools.lru_cache(maxsize=64)
def _mirror_error_m(tool_id: int, tool: ToolModel, n: int = 2000, n_surface: int = 30000) -> float:
    del tool_id
    P, _ = tool.sample_surface(n, seed=0)
    S, _ = tool.sample_surface(n_surface, seed=1)
    d, _ = cKDTree(S).query(P * np.array([1.0, -1.0, 1.0]))
    return float(np.percentile(d, 95))


def mirror_error_m(tool: ToolModel) -> float:
    """95th percentile [m] of the distance from the tool's surface samples (2,000, seed 0)
    mirrored across its x-z plane (``y -> -y``, tool frame) to its surface (a dense sample of
    30,000 points, seed 1: its spacing adds well under 1 mm)."""
    return _mirror_error_m(id(tool), tool)


def effective_motion(skill: TaskSkill) -> tuple[Array, Array]:
    """The effective motion of the source tool, in its start frame: after each segment of
    phase "effective" (composed from the start), the contact centre's displacement (E, 3)
    [m] and the rotation vector (E, 3) [rad]; (1, 3) zeros without such segments."""
    T = np.eye(4)
    c = np.asarray(skill.contact_area.center_tool, float)
    d, r = [np.zeros(3)], [np.zeros(3)]
    for seg in skill.trajectory:
        if seg.phase == "effective":
            T = apply_screw(T, seg.S, seg.theta)
            d.append(T[:3, :3] @ c + T[:3, 3] - c)
            r.append(so3_log(T[:3, :3]))
    return np.array(d), np.array(r)


def twin_allowed(skill: TaskSkill, tool: ToolModel, R_source_novel: Array) -> tuple[bool, str]:
    """Whether the half turn about ``tool``'s primary axis is another start-of-use pose for
    ``skill``'s task (see the module docstring); ``R_source_novel`` (3, 3) turns the novel
    tool's frame into the source's (the substitution's). Returns (allowed, why)."""
    err = mirror_error_m(tool)
    if err > MIRROR_SHAPE_TOL_M:
        return False, f"tool {tool.name!r} is not mirror-symmetric across its x-z plane ({err * 1000:.1f} mm)"
    D, Rv = effective_motion(skill)
    n = np.asarray(R_source_novel, float) @ np.array([0.0, 0.0, 1.0])
    d_out = float(np.max(np.abs(D @ n)))
    d_all = float(np.max(np.linalg.norm(D, axis=1)))
    r_in = float(np.max(np.linalg.norm(Rv - np.outer(Rv @ n, n), axis=1)))
    r_all = float(np.max(np.linalg.norm(Rv, axis=1)))
    if d_out > MIRROR_MOTION_TOL * d_all + MOTION_FLOOR_M:
        return False, f"the task's motion leaves the mirror plane ({d_out * 1000:.0f} mm of {d_all * 1000:.0f} mm)"
    if r_in > MIRROR_MOTION_TOL * r_all + MOTION_FLOOR_RAD:
        return False, f"the task turns the tool about an axis in the mirror plane ({np.degrees(r_in):.0f} deg)"
    return True, f"mirror-symmetric tool ({err * 1000:.1f} mm), planar motion"

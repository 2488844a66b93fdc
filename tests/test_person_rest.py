"""The person carries the tool it took back to its resting place without pressing it into
the table (sim.person.behaviour.Person._rest_carrying)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

pytest.importorskip("gymnasium_robotics", reason="the physical hand needs the 'person' extra")

from robot_handover.geometry import make_T  # noqa: E402
from robot_handover.sim.person.behaviour import TOOL_TABLE_CLEARANCE_M, Person, PersonSense  # noqa: E402
from robot_handover.sim.person.handle import SeenHandle  # noqa: E402
from robot_handover.sim.person.load import HandLoad  # noqa: E402
from robot_handover.sim.person.population import PersonProfile  # noqa: E402
from robot_handover.tools.registry import get_tool  # noqa: E402

TABLE_Z = 0.75
T_REST = make_T(np.column_stack([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]]), [0.5, 0.72, 0.92])


def _person(**kw) -> Person:
    tool = get_tool("screwdriver")
    return Person(replace(PersonProfile()), SeenHandle.of(tool), 0.96, 1.0, T_REST, np.array([0.5, 0.95, 1.2]), **kw)


def _lowest_z(points: np.ndarray, T_world_tool: np.ndarray) -> float:
    return float(np.min(points @ T_world_tool[2, :3] + T_world_tool[2, 3]))


def _sense(T_tool: np.ndarray, T_palm: np.ndarray) -> PersonSense:
    return PersonSense(0.0, T_tool, False, False, None, T_palm, HandLoad(np.zeros(3), 0, np.zeros((0, 3)), np.zeros(0)),
                       False)


@pytest.mark.parametrize("points_down", [True, False])
def test_the_carried_tool_stays_clear_of_the_table_and_the_hand_no_higher_than_it_needs(points_down):
    """A screwdriver held near one end, its length hanging straight down: at the rest
    (palm 17 cm above the table) it would reach into the table; the hand stops where its
    lowest point is 3 cm above the top. Held pointing up, the hand goes to its rest."""
    pts = np.asarray(get_tool("screwdriver").mesh().convex_hull.vertices, float)
    p = _person(tool_points=pts, table_z=TABLE_Z)
    T_palm = make_T(T_REST[:3, :3], [0.45, 0.4, 1.0])
    sign = -1.0 if points_down else 1.0
    # The tool's x axis (its 0.2 m length) along -z or +z, held 2 cm from one end.
    R = np.array([[0.0, 0.0, -sign], [0.0, 1.0, 0.0], [sign, 0.0, 0.0]])
    T_tool = make_T(R, T_palm[:3, 3] + np.array([0.0, 0.0, 0.08 * sign]))
    T_rest = p._rest_carrying(_sense(T_tool, T_palm), T_palm)
    at_plain_rest = _lowest_z(pts, make_T(T_palm[:3, :3], T_REST[:3, 3]) @ np.linalg.inv(T_palm) @ T_tool)
    z_low = _lowest_z(pts, T_rest @ np.linalg.inv(T_palm) @ T_tool)
    assert np.allclose(T_rest[:2, 3], T_REST[:2, 3]) and np.allclose(T_rest[:3, :3], T_palm[:3, :3])
    if points_down:
        assert at_plain_rest < TABLE_Z  # the plain rest would put the tool through the table top
        assert z_low == pytest.approx(TABLE_Z + TOOL_TABLE_CLEARANCE_M, abs=1e-9)
    else:
        assert at_plain_rest > TABLE_Z + TOOL_TABLE_CLEARANCE_M
        assert T_rest[2, 3] == pytest.approx(T_REST[2, 3])


def test_without_the_tool_seen_the_rest_is_the_rest():
    p = _person()
    T_palm = make_T(T_REST[:3, :3], [0.45, 0.4, 1.0])
    assert np.allclose(p._rest_carrying(_sense(np.eye(4), T_palm), T_palm)[:3, 3], T_REST[:3, 3])

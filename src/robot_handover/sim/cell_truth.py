"""The simulated cell's ground truth for evaluation (:mod:`robot_handover.sim.cell`): the
``truth_*`` methods (tool, TCP and palm poses, contacts, grip force, the receiver's load
and hold, a dropped tool) that a real robot does not have; episodes only use it through
the ground-truth tool locator and the monitor."""

from __future__ import annotations

import mujoco
import numpy as np
from numpy.typing import NDArray

from robot_handover.geometry import make_T, vec_norm
from robot_handover.sim import receiver as rx
from robot_handover.sim.person import proxy_grasp as pg
from robot_handover.sim.scene import HAND_BODY

Array = NDArray[np.float64]


class CellTruth:
    """Ground truth (methods of :class:`~robot_handover.sim.cell.SimCell`, which holds the
    model, the data and the geom sets)."""

    def truth_T_world_tool(self) -> Array:
        return make_T(self._R_tool, self._p_tool)  # views of data.xmat/xpos (SimCell._view_data)

    def truth_T_world_tcp(self) -> Array:
        return make_T(self._R_tcp, self._p_tcp)

    def truth_T_world_palm(self) -> Array:
        return make_T(self.R_world_palm, self.p_world_palm)

    def truth_handle_free_end_m(self, T_world_tool: Array | None = None) -> float:
        """Where the free part of the presented handle ends toward the functional end, as the
        receiver sees the robot now (``sim.person.proxy_grasp.free_end_m``: axis coordinate
        [m] from ``self.handle.seen.origin``, tool frame)."""
        T = self.truth_T_world_tool() if T_world_tool is None else T_world_tool
        return pg.free_end_m(self.handle, T, self.seen_giver_points())

    def truth_palm_grasp_target(self) -> Array:
        """Where the palm centre goes to hold the handle (3,) [m]: the receiver's own rule
        and style (``sim.person.proxy_grasp.palm_pose``) on the free part of the handle as
        it sees it (refreshed every ``FREE_END_EVERY`` ticks)."""
        T = self.truth_T_world_tool()
        return pg.palm_pose(T, self.handle, self.grasp_style, self.p_world_receiver_body, self._free_end_cached(T),
                            self._palm_orientation(T))[:3, 3]

    #: Ticks between the receiver's looks at the robot on the handle (50 ms): the free part's
    #: end is a tool-frame coordinate and the robot holds the tool, so it changes only as the
    #: tool turns in the pads - slowly against a reach.
    FREE_END_EVERY = 25

    def _free_end_cached(self, T_world_tool: Array) -> float:
        cached = self._free_end
        if cached is None or self.tick - cached[0] >= self.FREE_END_EVERY or cached[0] > self.tick:
            self._free_end = (self.tick, self.truth_handle_free_end_m(T_world_tool))
        return self._free_end[1]

    def tool_lift_m(self) -> float:
        """How far the tool's centre of mass is above where it came to rest on the table
        after the reset [m] (negative below it)."""
        z_table = self.config.scene.table_height_m
        return float(self.data.xipos[self._tool_body][2]) - z_table - self.tool_rest_com_height_m

    def _tool_lifted(self, holding: bool) -> bool:
        """The robot, ``holding`` the tool, has lifted it more than 5 cm off the table
        (its centre of mass 5 cm above its rest height)."""
        return holding and self.tool_lift_m() > 0.05

    def truth_presenting(self, holding: bool | None = None) -> bool:
        """The receiver sees the tool being offered: the robot holds it (``holding``, where
        the caller has just read :meth:`truth_robot_holding`), lifted at least 5 cm off the
        table, with the handle within ``reach_radius_m`` of the resting palm (people reach
        for an object coming toward them, not for one across the table)."""
        if not (self.truth_robot_holding() if holding is None else holding):
            return False
        if self.tool_lift_m() < 0.05:
            return False
        T = self.truth_T_world_tool()
        c = T[:3, :3] @ self.handle.center + T[:3, 3]
        return vec_norm(c - self.p_hand_rest) < self.config.reach_radius_m

    def truth_pad_tool_contacts(self) -> int:
        d, m = self.data, self.model
        n = 0
        pads = set(self._pad_geoms.tolist())
        for i in range(d.ncon):
            g1, g2 = d.contact[i].geom1, d.contact[i].geom2
            if (g1 in pads and g2 in self._tool_geoms) or (g2 in pads and g1 in self._tool_geoms):
                n += 1
        return n

    def truth_finger_tool_contacts(self) -> list[tuple[str, Array]]:
        """Contacts between any gripper geom and the tool: (tool geom name, world point)."""
        d, m = self.data, self.model
        out = []
        for i in range(d.ncon):
            con = d.contact[i]
            g1, g2 = con.geom1, con.geom2
            for a, b in ((g1, g2), (g2, g1)):
                if a in self._tool_geoms and m.geom_bodyid[b] in self._robot_bodies:
                    out.append((m.geom(a).name, con.pos.copy()))
        return out

    def _contact_geoms(self) -> list[list[int]]:
        """[geom1, geom2] of each contact of the current step (one array read, not one
        ``MjContact`` wrapper per contact)."""
        return self.data.contact.geom[: self.data.ncon].tolist()

    def truth_robot_holding(self) -> bool:
        """Both pads touch the tool."""
        tool, left, right = self._tool_geoms, self._left_pads, self._right_pads
        l = r = False
        for g1, g2 in self._contact_geoms():
            if g2 in tool:
                l |= g1 in left
                r |= g1 in right
            if g1 in tool:
                l |= g2 in left
                r |= g2 in right
        return l and r

    def truth_grip_force_n(self) -> float:
        """Sum of the normal forces between the pads and the tool [N] / 2 (squeeze force)."""
        d, m = self.data, self.model
        total = 0.0
        f6 = np.zeros(6)
        pads, tool = self._pads, self._tool_geoms
        for i, (g1, g2) in enumerate(self._contact_geoms()):
            if (g1 in pads and g2 in tool) or (g2 in pads and g1 in tool):
                mujoco.mj_contactForce(m, d, i, f6)
                total += abs(f6[0])
        return total / 2.0

    def truth_receiver_load_n(self) -> Array:
        """Force the receiver's hand exerts on the tool (3,) [N], world: the take force while
        the robot still holds it, the grasp constraint's force after."""
        d, m = self.data, self.model
        if not d.eq_active[self._weld]:
            return self._take_force.copy()
        rows = np.where((d.efc_type == mujoco.mjtConstraint.mjCNSTR_EQUALITY) & (d.efc_id == self._weld))[0]
        if len(rows) < 3:
            return np.zeros(3)
        return -d.efc_force[rows[:3]].copy()

    def truth_knock_force_n(self) -> Array:
        """The injected knock's force on the tool during the last step (3,) [N], world."""
        return self._knock_force.copy()

    def receiver_hand_geom_ids(self) -> frozenset[int]:
        """The geoms of the receiver's grasping hand (the proxy's palm and finger segments;
        not the torso): the one thing besides the gripper that may touch the tool in a
        handover without it being a bump."""
        m = self.model
        bodies = {m.body(HAND_BODY).id} | {m.body(f"receiver/{n}").id for n in rx.segment_lengths()}
        return frozenset(g for g in range(m.ngeom) if m.geom_bodyid[g] in bodies)

    def truth_receiver_taking(self) -> bool:
        """The receiver's hand has closed on the handle (taking the load, or holding)."""
        return self._take_t0 is not None or bool(self.data.eq_active[self._weld])

    def truth_receiver_holds(self) -> bool:
        """The receiver holds the tool on its own (grasp constraint active)."""
        return bool(self.data.eq_active[self._weld])

    def truth_tool_on_floor(self) -> bool:
        """The tool's centre of mass is 10 cm below the table top: it fell off the table."""
        return float(self.data.xipos[self._tool_body][2]) < self.config.scene.table_height_m - 0.1

    def truth_tool_dropped(self) -> bool:
        """The tool fell (here: it lies on the floor)."""
        return self.truth_tool_on_floor()

    def truth_tool_speed(self) -> float:
        return float(np.linalg.norm(self.data.qvel[self.model.jnt_dofadr[self.model.joint("tool_free").id]:][:3]))

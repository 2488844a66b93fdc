"""Ground truth of the simulated cell behind the episode's seams.

``GroundTruthLocator`` reports the tool's pose from the simulator (for when
perception is not used); ``SimMonitor`` feeds the record with what only the
simulator knows and flags robot-receiver contact.
"""

from __future__ import annotations

import mujoco
import numpy as np

from robot_handover.geometry import vec_norm
from robot_handover.perception.locator import RGBDToolLocator, ToolEstimate
from robot_handover.robot.description import GRIPPER_PREFIX
from robot_handover.sim.cell import SimCell
from robot_handover.sim.contact_limits import ContactTally, region_of_body
from robot_handover.sim.world.tool import part_of_geom
from robot_handover.tools.model import ToolModel


class GroundTruthLocator:
    """The tool's pose as the simulator knows it, optionally with Gaussian noise."""

    def __init__(self, noise_pos_m: float = 0.0, noise_rot_rad: float = 0.0, seed: int = 0) -> None:
        self.noise_pos_m = noise_pos_m
        self.noise_rot_rad = noise_rot_rad
        self.rng = np.random.default_rng(seed)

    def locate(self, cell: SimCell, tool: ToolModel) -> ToolEstimate:
        from robot_handover.geometry import so3_exp

        T = cell.truth_T_world_tool().copy()
        if self.noise_pos_m > 0:
            T[:3, 3] += self.rng.normal(0, self.noise_pos_m, 3)
        if self.noise_rot_rad > 0:
            T[:3, :3] = so3_exp(self.rng.normal(0, self.noise_rot_rad, 3)) @ T[:3, :3]
        return ToolEstimate(True, T, "", {"source": "ground_truth"})


#: How long the held tool must touch nothing but the gripper before it counts as lifted
#: clear and any contact of it with an obstacle as a bump [s].
CLEAR_S = 0.1


class SimMonitor:
    """Ground truth of one :class:`SimCell` for the episode record and its safety check.

    :meth:`sample` runs every control tick, so it walks the contact list once (read as
    one array, ``data.contact.geom``, with the geom id sets built once) instead of
    through the cell's ``truth_*`` loops; it returns the same values as those
    (``truth_robot_holding``, ``truth_grip_force_n``; checked tick by tick in the tests):
    24 us a tick against 31-74 us (4 contacts, this machine under load).

    The same pass finds the held tool's bumps (``tool_bump``): once the robot has lifted
    the tool clear (both pads on it and nothing else touching it or the gripper for
    :data:`CLEAR_S`; as the pads close, the tool leaves the table for a few ticks), a
    contact of the tool with anything but the gripper and the receiver's grasping hand
    (the table, the robot's arm, a prop, the receiver's body), or of the gripper with
    anything but the robot, the tool and that hand; an injected knock
    (``SimCell.truth_knock_force_n``) counts too. The robot never sees this channel: it
    is the instrument that judges the release (``released_on_bump``).
    """

    def __init__(self, cell: SimCell) -> None:
        self.cell = cell
        m = cell.model
        pads = [int(g) for g in cell._pad_geoms]
        self._left, self._right = set(pads[:2]), set(pads[2:])
        self._pads = self._left | self._right
        self._tool = set(cell._tool_geoms)
        self._robot = {g for g in range(m.ngeom) if m.geom_bodyid[g] in cell._robot_bodies}
        handles = {f"tool/{p.name}" for p in cell.tool.parts if p.role == "handle"}
        self._handle = {g for g in self._tool if part_of_geom(m.geom(g).name) in handles}
        self._gripper = {g for g in self._robot if m.body(int(m.geom_bodyid[g])).name.startswith(GRIPPER_PREFIX)}
        hand = set(cell.receiver_hand_geom_ids())
        # What may touch the tool, and the gripper, without a bump.
        self._tool_partners = self._tool | self._gripper | hand
        self._gripper_partners = self._tool | self._robot | hand
        self._lifted_clear = False
        self._clear_since: float | None = None
        self._f6 = np.zeros(6)
        # The receiver's geoms (hand and body) by ISO/TS 15066 body region, and the tally of
        # the robot's contacts with them.
        self._region = {g: region_of_body(m.body(int(m.geom_bodyid[g])).name) for g in range(m.ngeom)
                        if m.geom_bodyid[g] in cell._hand_bodies}
        self.contacts = ContactTally()

    def _obstacle(self, g1: int, g2: int, t1: bool, t2: bool) -> bool:
        """The contact (g1, g2) is one of the tool or the gripper with an obstacle."""
        if (t1 and g2 not in self._tool_partners) or (t2 and g1 not in self._tool_partners):
            return True
        return ((g1 in self._gripper and g2 not in self._gripper_partners)
                or (g2 in self._gripper and g1 not in self._gripper_partners))

    def _contacts(self) -> tuple[bool, float, int, bool, dict[str, float]]:
        """(both pads touch the tool, squeeze force [N], robot-handle contacts, the tool or
        the gripper touches an obstacle, the robot's contact force on the receiver per
        body region [N]) this tick, in one pass over the contact list read as one array."""
        d = self.cell.data
        tool, left, right, pads = self._tool, self._left, self._right, self._pads
        handle, robot, region = self._handle, self._robot, self._region
        l = r = False
        force, on_handle = 0.0, 0
        obstacle = False
        on_person: dict[str, float] = {}
        for i, (g1, g2) in enumerate(d.contact.geom[: d.ncon].tolist()):
            t1, t2 = g1 in tool, g2 in tool
            obstacle = obstacle or self._obstacle(g1, g2, t1, t2)
            touched = region.get(g2) if g1 in robot else region.get(g1) if g2 in robot else None
            if touched is not None:
                mujoco.mj_contactForce(self.cell.model, d, i, self._f6)
                on_person[touched] = on_person.get(touched, 0.0) + abs(float(self._f6[0]))
            if not (t1 or t2):
                continue
            if t2:
                l |= g1 in left
                r |= g1 in right
            if t1:
                l |= g2 in left
                r |= g2 in right
            if (g1 in pads and t2) or (g2 in pads and t1):
                mujoco.mj_contactForce(self.cell.model, d, i, self._f6)
                force += abs(self._f6[0])
            on_handle += (g1 in handle and g2 in robot) + (g2 in handle and g1 in robot)
        return l and r, force / 2.0, on_handle, obstacle, on_person

    def _tool_bump(self, holds: bool, obstacle: bool, knock_n: float) -> bool:
        """The held tool bumps this tick: an obstacle contact once it was lifted clear, or
        an injected knock (see the class docstring)."""
        if not self._lifted_clear:
            t = self.cell.time()
            if holds and not obstacle:
                self._clear_since = t if self._clear_since is None else self._clear_since
                self._lifted_clear = t - self._clear_since >= CLEAR_S - 1e-9
            else:
                self._clear_since = None
        return (self._lifted_clear and obstacle) or knock_n > 0.0

    def sample(self) -> dict[str, float]:
        c = self.cell
        load = c.truth_receiver_load_n()
        holds, grip, on_handle, obstacle, on_person = self._contacts()
        self.contacts.update(c.time(), c.control_dt, on_person)
        knock_n = vec_norm(c.truth_knock_force_n())
        return {
            "receiver_load_z_n": float(load[2]),
            "receiver_load_n": vec_norm(load),
            "robot_receiver_distance_m": float(c._last_distance_m),
            "receiver_holds": float(c.truth_receiver_holds()),
            "receiver_taking": float(c.truth_receiver_taking()),
            "robot_holds": float(holds),
            "grip_force_n": float(grip),
            # Robot geoms touching the tool's handle part(s) (the benchmark's affordance check).
            "finger_handle_contacts": float(on_handle),
            # 1 while the held tool (or its gripper) hits an obstacle or is knocked; the
            # knock's force magnitude [N].
            "tool_bump": float(self._tool_bump(holds, obstacle, knock_n)),
            "knock_force_n": knock_n,
        }

    def tool_pose(self) -> np.ndarray:
        return self.cell.truth_T_world_tool()

    def palm_pose(self) -> np.ndarray:
        return self.cell.truth_T_world_palm()

    def violation(self) -> tuple[str, str] | None:
        why = getattr(self.cell, "receiver_grasp_failure", None)
        if why:
            return "receiver_cannot_grasp", why
        if self.contacts.over_limit:
            return "contact_over_limit", self.contacts.over_limit
        t = self.cell.first_robot_receiver_contact
        if t is not None:
            a, b = self.cell.first_contact_geoms
            return "contact_with_receiver", f"{a} touched {b} at t = {t:.3f} s"
        return None

    def receiver_holds_tool(self) -> bool:
        return self.cell.truth_receiver_holds()

    def tool_dropped(self) -> bool:
        return self.cell.truth_tool_dropped()

    def summary(self) -> dict[str, float]:
        c = self.cell
        out = {"min_robot_receiver_distance_m": float(c.min_robot_receiver_distance_m), **self.contacts.summary()}
        receiver = getattr(c, "receiver_summary", None)
        return out if receiver is None else {**out, **receiver()}


def background_frame(cell: SimCell) -> "RGBDFrame":
    """A camera frame of the cell without the tool (the tool is moved out of view for one
    render and put back): the background a real set-up captures once before work."""
    import mujoco

    d = cell.data
    adr = cell.model.jnt_qposadr[cell.model.joint("tool_free").id]
    saved = d.qpos[adr:adr + 7].copy()
    d.qpos[adr:adr + 3] = [0.0, 0.0, -5.0]
    mujoco.mj_forward(cell.model, d)
    try:
        return cell.camera_frame()
    finally:
        d.qpos[adr:adr + 7] = saved
        mujoco.mj_forward(cell.model, d)


def cell_perception_config(cell_config) -> "PerceptionConfig":
    """Perception settings for the cell: the workspace box is the table region in front of
    the robot where tools lie (the robot base and the receiver are outside it)."""
    from dataclasses import replace

    from robot_handover.perception.registration import PerceptionConfig

    h = cell_config.scene.table_height_m
    base = PerceptionConfig()
    cloud = replace(base.cloud, workspace_lo_world=(0.22, -0.50, h - 0.05), workspace_hi_world=(0.85, 0.15, h + 0.30))
    return replace(base, cloud=cloud)


def rgbd_locator(cell_config) -> RGBDToolLocator:
    """The RGB-D locator for the cell, with the background captured from the cell (tool
    moved out of view) at the first call."""

    class _CellLocator(RGBDToolLocator):
        def locate(self, cell, tool):
            if self._background is None:
                self._background = background_frame(cell)
                self._background_model()
            return super().locate(cell, tool)

    return _CellLocator(None, cell_perception_config(cell_config))

"""The cell with the physical receiver: the person's articulated hand in place of the proxy
palm. Selected by ``CellConfig.hand = "physical"`` (``sim.cell.make_cell``).

The person is its own object, ``sim.person.physical_hand.PhysicalHand`` (its hand in the
scene, its rules, its load and its tick), and this cell steps it as :class:`SimCell` steps
the proxy receiver, ``receiver.step(cell)``; the cell builds the hand into the scene, resets
the person, and keeps the person's names (``person``, ``profile``, ``hand_load``, the
receiver's truths) over it.

The proxy's bodies stay in the model (so the robot side of :class:`SimCell` is unchanged)
but neither collide nor show. The person's hand holds the tool only by its contacts: no
weld to the tool, no force on it. What the cell reports about the receiver comes from those
contacts: its load (:meth:`truth_receiver_load_n`, the contact forces on the tool) and
whether it holds (:meth:`truth_receiver_holds`: opposing contacts carrying at least half the
tool's weight). The person gets what a person sees and feels
(``person.behaviour.PersonSense``): the tool's pose, whether the robot presents it, the
robot's geometry near the tool, its own hand pose and the load in its hand. When the hand
takes the tool the cell keeps the scene (``SimCell.receiver_grasp_moment``), against which
the eval layer measures where the robot's planner expected the hand.

The person is drawn once per cell, from its construction seed (``reset`` with another seed
keeps the same person and varies the rest).
"""

from __future__ import annotations

import mujoco
import numpy as np
from numpy.typing import NDArray

from robot_handover.sim.cell import CellConfig, SimCell
from robot_handover.sim.person import hand_model as hm
from robot_handover.sim.person.behaviour import Person
from robot_handover.sim.person.load import HandLoad
from robot_handover.sim.person.physical_hand import G, SEE_GIVER_EVERY, PhysicalHand, person_profile  # noqa: F401
from robot_handover.sim.person.population import PersonProfile
from robot_handover.tools.model import ToolModel

Array = NDArray[np.float64]


class PhysicalHandCell(SimCell):
    """:class:`SimCell` whose receiver is the person's articulated hand
    (``receiver``, a :class:`~robot_handover.sim.person.physical_hand.PhysicalHand`).

    Args:
        behaviour: the person: a :class:`PersonProfile`, a profile name
            (``person.population.PROFILES``), or None for "typical".
    """

    # ------------------------------------------------------------------ set-up
    def _new_receiver(self, behaviour, seed: int) -> PhysicalHand:
        """The person of ``behaviour`` (:func:`~robot_handover.sim.person.physical_hand.person_profile`)."""
        return PhysicalHand(person_profile(behaviour, seed))

    def _scene_spec(self, tool: ToolModel, config: CellConfig) -> mujoco.MjSpec:
        spec = super()._scene_spec(tool, config)
        for g in spec.geoms:
            if g.name.startswith("receiver/"):  # the proxy palm and finger segments
                g.contype, g.conaffinity, g.group = 0, 0, 5
                g.rgba = [0.0, 0.0, 0.0, 0.0]
        self.receiver.add_to(spec, config.hand_rest_m)
        return spec

    def reset(self, seed: int) -> None:
        """As :meth:`SimCell.reset` (the person's resting place drawn, the scene settled),
        then the person's hand at rest, open, and its rules (:meth:`PhysicalHand.rest`)."""
        super().reset(seed)
        self.receiver.rest(self)
        # The receiver the contact and distance records watch: the person's hand and torso.
        self._hand_bodies, self._hand_geoms = self.receiver.body_ids, self.receiver.geom_ids

    def _set_hand_mocap(self) -> None:
        """The proxy's mocap bodies do not move: nothing of them collides or shows."""

    # ------------------------------------------------------------------ the person's names
    @property
    def profile(self) -> PersonProfile:
        """Who the person is."""
        return self.receiver.profile

    @property
    def person(self) -> Person:
        """The person's rules and state."""
        return self.receiver.person

    @property
    def hand_spec(self) -> hm.HandSpec:
        """What the person's hand added to the scene."""
        return self.receiver.hand_spec

    @property
    def receiver_grasp_failure(self) -> str | None:
        """Why the person's hand could not hold, or None."""
        return self.receiver.grasp_failure

    def hand_load(self) -> HandLoad:
        """What the hand's contacts carry now (computed once per tick)."""
        return self.receiver.load(self.tick)

    def receiver_summary(self) -> dict:
        """The person, for the episode's metrics."""
        return self.receiver.summary()

    # ------------------------------------------------------------------ what the cell reports
    def truth_T_world_palm(self) -> Array:
        return self.receiver.palm_pose()

    def receiver_hand_geom_ids(self) -> frozenset[int]:
        """The person's hand's collision geoms (not the torso)."""
        return self.receiver.hand_geom_ids

    def truth_receiver_load_n(self) -> Array:
        """Force the hand's contacts exert on the tool (3,) [N], world."""
        return self.hand_load().force_world_n.copy()

    def truth_receiver_holds(self) -> bool:
        """Opposing hand contacts carry at least half of the tool's weight."""
        return self.receiver.holds(self.tick)

    def truth_receiver_taking(self) -> bool:
        return self.receiver.taking(self.tick)

    def truth_tool_dropped(self) -> bool:
        """The tool fell: it lies on the floor, or, once the robot has lifted it, nobody
        holds it and its centre of mass is within 5 cm of its rest height on the table
        (it fell from the handover onto the table)."""
        if self.truth_tool_on_floor():
            return True
        low = self.tool_lift_m() < 0.05
        return self.receiver.tool_offered and low and not self.truth_robot_holding() and not self.truth_receiver_holds()

    def truth_receiver_grasp_location(self) -> dict | None:
        """Where the person chose to hold (:meth:`PhysicalHand.grasp_location`)."""
        return self.receiver.grasp_location()

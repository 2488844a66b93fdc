"""The task-oriented grasp's settings (:class:`TaskGraspConfig`): the 2F-85's geometry, the
receiver's hand on the handle, the checks' margins, the fallback search's steps
(:mod:`robot_handover.planning.task_grasp`)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from robot_handover.planning.grasp_hold import HoldConfig
from robot_handover.planning.grasp_topdown import TopDownGraspConfig
from robot_handover.planning.receiver_hand import palm_centre_along_handle
from robot_handover.planning.squeeze import SqueezeConfig


#: The 2F-85 geometry the default top-down rule uses (``grasp_topdown``): the finger
#: links' lowest point below the TCP once closed, the pads' length along the approach and
#: the least height of the part's side the pads must touch. One source for both rules.
_TOPDOWN = TopDownGraspConfig()


@dataclass(frozen=True)
class TaskGraspConfig:
    """Attributes:
    pregrasp_height_m: height of the pre-grasp above the grasp [m].
    tip_clearance_m: clearance of the finger links' lowest point above the table [m].
    tcp_above_tip_m: the finger links' lowest point below the TCP once closed [m]
        (2F-85: 13 mm, ``TopDownGraspConfig.tcp_above_tip_m``).
    pad_length_m: the pads' extent along the approach [m] (2F-85: 37 mm, as in
        ``grasp_topdown``).
    min_contact_height_m: least height of the part's side between the pads [m] (4 mm, the
        ``grasp_topdown`` rule): a thinner side "lies too flat" and the closing pads slip
        over it (the metal spoon's neck and bowl rim in the cell).
    side_band_m: depth from the part's outermost points across the opening that counts
        as the side the pads touch [m] (the pads' rubber yields ~1-2 mm).
    width_margin_m: free opening required beyond the width between the pads [m].
    pad_half_length_m: half the pads' extent along the primary axis [m] (2F-85 pad box
        half size 11 mm, plus 1.5 mm of finger rim).
    handle_clearance_m: gap kept between the pads' band and the handle [m].
    release_slide_m: no part wider than the open gripper within this of the pads along the
        axis [m]: the receiver's pull (003: a slight pull starts the release) slides the tool
        through the opening fingers, and a hammer head 6 mm from the pads had caught them
        (96 mm head, 85 mm opening) so that the receiver dragged the arm at 90-180 N.
    body_half_depth_m: half the gripper body's extent along the primary axis [m]; the
        tool must stay below the body over this band.
    body_above_tcp_m: height of the gripper body's underside above the TCP [m].
    max_width_m: widest part grasped [m] (the 2F-85 tips ride 1.3 mm higher at 35 mm
        opening than at 16 mm, measured in this model: still within the tip clearance).
    max_width_change_m: largest change of the tool's width across the pads' band [m]: a
        steep outline (the tip of a spoon's bowl) is a wedge that the closing pads squeeze
        out along the axis (the pads' friction holds a flank slope up to ~0.3).
    receiver_palm_clear_of_end_m: the receiver's palm centre stays at least this far from
        the handle's functional-side end, toward the butt [m] (the cell's receiver model,
        ``sim.cell.PALM_CLEAR_OF_END_M`` = 45 mm; a test checks they agree).
    receiver_reach_along_handle_m: how far the receiver's hand reaches from the palm centre
        along the handle toward the functional end [m]: the larger of the palm's half
        breadth (42 mm, ``sim.receiver.PALM_HALF_EXTENTS``) and the farthest finger / thumb
        keypoint of ``sim.receiver.hand_chain`` plus the finger radius over the curl range
        (34.0 + 8.5 mm, open hand); a test recomputes it from the model.
    receiver_gap_m: gap kept between the receiver's hand and the gripper's fingers [m].
    receiver_gripper_gap_m: gap the receiver leaves along the handle between its hand and
        the gripper when it takes the handle's free part [m] (``receiver_hand``'s
        ``PALM_CLEAR_OF_GRIPPER_M``, 8 mm; a test checks they agree): see
        :meth:`receiver_front_m`.
    receiver_palm_half_breadth_m: the palm's half breadth along the handle [m]
        (``receiver_hand.PALM_HALF_EXTENTS[1]``, 42 mm): the palm never moves so far toward
        the butt that it would leave the handle.
    gripper_half_width_m: half the 2F-85 fingers' extent along the primary axis (TCP x)
        [m]: the spring links span +-19.5 mm (their mesh in this model, closed), wider
        than the pads' +-11 mm; the receiver's curled index finger touched them when only
        the pads were kept off the hand.
    max_primary_tilt_rad: largest angle of the primary axis above the table plane [rad]:
        a tool standing on end has no horizontal primary axis for 000's top-down grasp.
    search_step_m: step of the fallback search along the axis [m].
    search_tol_m: resolution [m] with which a feasible window narrower than the step is
        sought between two refusals of different checks, and the ends of a feasible interval
        are found for a grasp kept off them (``plan_task_grasps``' ``margin_m``): the stubby
        screwdriver's interval on the shaft, between the receiver's hand and the tip's end,
        is 0.5 mm long.
    profile_bin_m: bin length of the width profile [m].
    n_samples: surface samples for the profile.
    roll_tilt_rad: tilt of the gripper about the primary axis [rad] where the section
        between the pads sits at a maximum of its diameter function (a hexagonal shaft
        across its corners): the squeeze then turns the part toward the flats on the
        tilt's side, so the settled tool-in-gripper transform is known (10 deg; 0 leaves
        the grasp untilted and the roll's direction to chance).
    max_settle_turn_rad: largest squeeze turn taken as real [rad]: polygonal shafts turn
        by half a facet (a hexagon 30 deg, measured 30.0 deg in the cell); a slab whose
        nearest minimum is ~90 deg away (a spoon's bowl across its width) is held by the
        pads' friction and is not turned (45 deg).
    pad_depth_below_tcp_m: the pads' lower edge below the TCP [m] on a thin shaft (the
        2F-85 model's pad boxes, measured closed on 6-12 mm: 9.4-9.6 mm; the finger links
        stay above it), for the tilt's clearance.
    pad_depth_table: (opening, depth of the fingers' lowest point below the TCP) pairs [m],
        measured on the cell's 2F-85 (all its finger collision geoms, closed to each
        opening): the finger tips ride higher the wider they stand.
    pad_thickness_m: the pads' thickness across the opening [m] (pad box 8 mm).
    body_half_width_m: half the gripper body's extent across the opening [m] (base 42.4 mm):
        a tilted body's lower edge drops by this times the sine of the tilt.
    squeeze: the diameter-function descent (:mod:`robot_handover.planning.squeeze`).
    hold: what the pads' friction holds and the gripper squeezes
        (:mod:`robot_handover.planning.grasp_hold`): a grasp whose squeeze to hold the tool
        exceeds what the gripper gives at its width is refused (``would_turn``).
    along_axis: offer the along-axis fallback (closing along the primary axis over a
        block of the tool, see :func:`plan_along_axis_grasps`) when no grasp across the
        axis holds. Measured in the cell on the metal spoon's bowl (stir, seed 0): with the
        pads at condim 3 (no torsional friction) and the bowl's ends an 11 deg wedge, the
        spoon rolled about the line of the two contacts and crept down the pads until it
        dropped (18/18 episodes); with the pads' torsional friction (condim 4) and the
        pressed bowl widest at its rim it holds through the lift and the transport
        (rotation in the pads <= 5 deg, 8 mm slide along them). The receiver's palm then
        touched a follower link behind the neck-side pad, which the linkage check
        (``along_linkage_depth_m``) now refuses for this spoon and this receiver model.
    along_min_contact_height_m: least height of each end face of the block that the pads
        touch when closing along the axis [m] (3 mm): squeezed along its length, the block
        cannot pitch without pushing the pads apart (its extent along the closing
        direction, ``L cos t + h sin t``, is smallest at t = 0), so the end faces need not
        resist a slip over them as a thin side squeezed across does (the 4 mm rule).
    along_pass_clearance_m: gap kept between the fingers' lower edge and the material they
        pass over outside the block (a spoon's neck) [m].
    along_finger_depth_m: the fingers' extent behind the pad face along the closing
        direction over their lowest 10 mm [m] (2F-85 model: 12 mm, pad 8 mm plus the tip
        link; from the fingers' collision geometry closed on 11 mm).
    along_pad_half_width_m: half the pads' extent across the closing direction [m] (the
        pad box's 11 mm): the contact at each end must lie within it.
    along_linkage_depth_m: the whole finger linkage's extent behind the pad face along the
        closing direction [m]: the 2F-85 follower links reach 30-32 mm beyond the pads'
        inner faces at every opening (this model's collision geometry, open to closed), from
        about the TCP's height upward. Closing along the axis puts that linkage over the
        tool toward the handle, where the receiver's hand is; the pads alone (12 mm) missed
        it and the receiver's palm touched a follower link in the cell.
    """

    pregrasp_height_m: float = 0.10
    tip_clearance_m: float = _TOPDOWN.tip_clearance_m
    tcp_above_tip_m: float = _TOPDOWN.tcp_above_tip_m
    pad_length_m: float = _TOPDOWN.pad_length_m
    min_contact_height_m: float = _TOPDOWN.min_contact_height_m
    side_band_m: float = 0.0015
    width_margin_m: float = _TOPDOWN.width_margin_m
    pad_half_length_m: float = 0.0125
    handle_clearance_m: float = 0.004
    release_slide_m: float = 0.03
    body_half_depth_m: float = 0.03
    body_above_tcp_m: float = 0.045
    max_width_m: float = 0.060
    max_width_change_m: float = 0.0075
    receiver_palm_clear_of_end_m: float = 0.045
    receiver_reach_along_handle_m: float = 0.0425
    receiver_gap_m: float = 0.005
    receiver_gripper_gap_m: float = 0.008
    receiver_palm_half_breadth_m: float = 0.042
    gripper_half_width_m: float = 0.0195
    max_primary_tilt_rad: float = float(np.deg2rad(35.0))
    search_step_m: float = 0.001
    search_tol_m: float = 0.0001
    profile_bin_m: float = 0.004
    n_samples: int = 6000
    roll_tilt_rad: float = float(np.deg2rad(10.0))
    max_settle_turn_rad: float = float(np.deg2rad(45.0))
    pad_depth_below_tcp_m: float = 0.0095
    pad_thickness_m: float = 0.008
    body_half_width_m: float = 0.0424
    squeeze: SqueezeConfig = SqueezeConfig()
    hold: HoldConfig = HoldConfig()
    along_axis: bool = True
    along_min_contact_height_m: float = 0.003
    along_pass_clearance_m: float = 0.0003
    along_finger_depth_m: float = 0.012
    along_pad_half_width_m: float = 0.011
    along_linkage_depth_m: float = 0.032
    pad_depth_table: tuple[tuple[float, float], ...] = ((0.0111, 0.0096), (0.0158, 0.0095), (0.0252, 0.0091),
                                                        (0.0345, 0.0083), (0.0436, 0.0071), (0.0525, 0.0056),
                                                        (0.0611, 0.0037))

    def pad_depth_m(self, width_m: float) -> float:
        """Depth [m] of the 2F-85's lowest point (its pads' lower edge) below the TCP once
        closed on a part ``width_m`` wide: the fingers swing on their four-bar linkage, so
        the tips sit lower the narrower the part (``pad_depth_table``, measured on the
        cell's 2F-85 model: collision geometry of the fingers in the TCP frame)."""
        w, d = np.asarray(self.pad_depth_table, float).T
        return float(np.interp(width_m, w, d))

    def receiver_front_m(self, handle_interval_m: tuple[float, float], gripper_edge_m: float | None = None) -> float:
        """Axis coordinate [m] of the receiver's hand's functional-side edge when it holds a
        handle spanning ``handle_interval_m`` (lo, hi) along the axis (hi = functional
        side): the palm centre at the handle's middle, but at least
        ``receiver_palm_clear_of_end_m`` short of its end (the cell's rule), plus the hand's
        reach along the handle.

        ``gripper_edge_m``: where the gripper begins along the axis from the handle's side
        (the fingers' or the linkage's handle-side edge). The receiver then takes the
        handle's free part (the cell's rule, ``receiver_hand.palm_centre_along_handle``): its
        edge becomes min(default, ``gripper_edge_m - receiver_gripper_gap_m``), as long as
        the palm's half breadth stays on the handle (palm centre >= lo +
        ``receiver_palm_half_breadth_m``); on a free handle too short for the hand the
        default stays, and the checks against it refuse the grasp."""
        h0, h1 = handle_interval_m
        s_palm = palm_centre_along_handle(h0, h1, gripper_edge_m, self.receiver_palm_clear_of_end_m,
                                          self.receiver_reach_along_handle_m, self.receiver_gripper_gap_m,
                                          self.receiver_palm_half_breadth_m)
        return s_palm + self.receiver_reach_along_handle_m

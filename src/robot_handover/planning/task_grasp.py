"""Task-oriented grasp configuration (paper 000 §II-D).

1. **Adjusted tool frame.** x along the tool's primary axis (the longest edge of its
   minimum-volume bounding box) made horizontal, z against gravity, y = z x x; origin at
   the box centre ``p_tool.center``. The paper's tool lies on the desk, so its primary
   axis is horizontal up to the resting tilt; projecting it on the table plane keeps
   the frame right-handed with z exactly up. The x sign points from the handle toward
   the rest of the tool (the paper leaves it free; a fixed sign makes plans repeatable).
2. **Orientation.** Top-down, fingers perpendicular to the desk, the opening (TCP y)
   perpendicular to the primary axis: ``R_world_ee = R_world_adj R_adj_ee`` with
   ``R_adj_ee`` fixed (TCP x = ±x_adj, z = -z_adj; both signs are offered, the
   presentation planner keeps the one it can reach).
3. **Position.** The centre of the contact area's minimum bounding box (the part least
   likely to be the handle, §II-D2), projected on the primary axis through the box
   centre (the paper's equation); the height where the finger tips just clear the
   table (the paper: "where the gripper just touched the desktop"; here 3 mm above it).
   The robot holds the contact area until the transfer, the receiver takes the
   handle; the contact area is free again once the robot lets go.
4. **Checks.** The pads (their extent along the axis) must not touch the handle (with a
   clearance) nor the receiver's hand holding it (the cell's receiver model: palm centre
   at the handle's middle but >= 45 mm from its functional-side end, reaching 42.5 mm
   along the handle, moved toward the butt onto the handle's free part short of the
   gripper; :meth:`TaskGraspConfig.receiver_front_m`), the pads must touch at
   least 4 mm of the part's sides (``grasp_topdown``'s "lies too flat" rule and 2F-85
   constants, here on the outermost samples of each side), the tool's width between the
   pads plus a margin must fit the opening,
   the approach must be collision free (the open fingers pass beside the tool over the
   pads' band, the gripper body stays above the tool around it), and both the pre-grasp
   and the grasp must have an IK solution. A tool whose primary axis stands more than
   ``max_primary_tilt_rad`` off the table plane has no top-down grasp (refused, named).
5. **Fallback** (documented rule, the paper is silent): when the projected contact
   centre fails a check, the grasp slides along the primary axis in ``search_step_m``
   steps, nearest first, to the first position that passes every check and leaves the
   handle free. A grasp on the handle is never returned. When no step passes, a window
   narrower than the step is sought by bisection where one check's refusal gives way to
   another's (the receiver's hand below, the tool's end above).
6. **Located poses** (documented rule): a pose from perception misplaces the tool along
   its axis by up to its error bound (``margin_m``: ~2 mm in the cell's RGB-D frames, while
   the stubby screwdriver's feasible interval is 0.5 mm long), and a grasp at the edge of
   the interval found on it is then off the interval on the true pose. The first grasp
   keeps the error bound from the ends of its interval where the interval is long enough,
   else it takes the interval's middle.

Widths come from a width profile of the tool's surface samples along the primary axis
(:func:`robot_handover.geometry.bbox.width_profile`), so a check is a table look-up.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field
from typing import Callable

import numpy as np
from numpy.typing import NDArray

from robot_handover.kinematics.ik import DampedLeastSquaresIK
from robot_handover.geometry import R_from_axis_angle, make_T
from robot_handover.geometry.bbox import min_volume_obb
from robot_handover.planning.grasp_topdown import TopDownGraspConfig
from robot_handover.planning.plans import GraspPlan
from robot_handover.planning.receiver_hand import palm_centre_along_handle
from robot_handover.planning.squeeze import SqueezeConfig, SqueezeResult, squeeze
from robot_handover.tools.model import ToolModel
from robot_handover.tools.view import adjusted_tool_view  # noqa: F401  (re-exported: the planners' name for it)

Array = NDArray[np.float64]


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


@dataclass(frozen=True, eq=False)
class AdjustedFrame:
    """The adjusted tool frame of §II-D1 and the tool's profile in it.

    Attributes:
        T_world_adj: the frame (4, 4): x primary axis (horizontal), z up, origin at the
            bounding-box centre.
        bins_m: bin centres along x (B,) [m]; width_m (B,) across y; top_m / bottom_m (B,)
            highest / lowest z in the bin [m]; NaN where the bin is empty.
        handle_interval_m: (lo, hi) extent of the handle along x [m], or None.
        handle_centre_m: the handle's centre along x [m] (middle of its extent), or None.
        x_range_m: (lo, hi) extent of the tool along x [m].
        points_adj: the surface samples (N, 3) in the adjusted frame [m].
    """

    T_world_adj: Array
    bins_m: Array
    width_m: Array
    top_m: Array
    bottom_m: Array
    handle_interval_m: tuple[float, float] | None
    handle_centre_m: float | None
    x_range_m: tuple[float, float]
    points_adj: Array

    def side_contact_height(self, lo: float, hi: float, z_tip: float, pad_length_m: float, side_band_m: float) -> float:
        """Height [m] over which the pads touch the part's sides in the band [lo, hi] along
        x: on each side (+y, -y) the z range of the samples within ``side_band_m`` of the
        outermost one, clipped to the pads' span [z_tip, z_tip + pad_length_m] (adjusted
        frame heights); the smaller of the two sides (both pads must hold)."""
        Q = self.points_adj
        m = (Q[:, 0] >= lo) & (Q[:, 0] <= hi)
        if not np.any(m):
            return 0.0
        q = Q[m]
        out = []
        for side in (q[:, 1] >= q[:, 1].max() - side_band_m, q[:, 1] <= q[:, 1].min() + side_band_m):
            zs = q[side, 2]
            out.append(min(float(zs.max()), z_tip + pad_length_m) - max(float(zs.min()), z_tip))
        return max(0.0, min(out))

    def band_min_width(self, lo: float, hi: float) -> float:
        """Smallest width [m] over the filled bins in [lo, hi] (0 when none)."""
        half = 0.5 * (self.bins_m[1] - self.bins_m[0]) if len(self.bins_m) > 1 else 0.0
        m = (self.bins_m + half >= lo) & (self.bins_m - half <= hi) & np.isfinite(self.width_m)
        return float(self.width_m[m].min()) if np.any(m) else 0.0

    def band(self, lo: float, hi: float) -> tuple[float, float, float, int]:
        """Largest width, highest top, lowest bottom [m] and number of filled bins in [lo, hi]."""
        half = 0.5 * (self.bins_m[1] - self.bins_m[0]) if len(self.bins_m) > 1 else 0.0
        m = (self.bins_m + half >= lo) & (self.bins_m - half <= hi) & np.isfinite(self.width_m)
        if not np.any(m):
            return 0.0, -np.inf, np.inf, 0
        return float(self.width_m[m].max()), float(self.top_m[m].max()), float(self.bottom_m[m].min()), int(m.sum())


@functools.lru_cache(maxsize=64)
def _tool_samples(tool: ToolModel, n: int) -> tuple[Array, Array, Array]:
    """Surface samples (n, 3), their part index (n,) and the hull vertices of the tool, in
    the tool frame (cached per tool: a tool model is immutable)."""
    P, idx = tool.sample_surface(n, seed=0)
    V = np.asarray(tool.mesh().convex_hull.vertices, float)
    return P, idx, V


@functools.lru_cache(maxsize=64)
def _tool_obb(tool: ToolModel, n: int):
    """The minimum-volume bounding box of the tool's hull, in the tool frame (cached)."""
    return min_volume_obb(_tool_samples(tool, n)[2])


def handle_part_indices(tool: ToolModel) -> list[int]:
    return [i for i, p in enumerate(tool.parts) if p.role == "handle"]


def adjusted_frame(tool: ToolModel, T_world_tool: Array, config: TaskGraspConfig = TaskGraspConfig()) -> AdjustedFrame:
    """The adjusted tool frame and width profile of ``tool`` at ``T_world_tool`` (4, 4)."""
    P, idx, V = _tool_samples(tool, config.n_samples)
    R, t = T_world_tool[:3, :3], T_world_tool[:3, 3]
    # The minimum box is a property of the rigid shape: found once in the tool frame.
    box_tool = _tool_obb(tool, config.n_samples)
    box_axes = R @ box_tool.axes
    box_c = R @ box_tool.center_m + t
    box = type(box_tool)(make_T(box_axes, box_c), box_tool.extents_m)
    x = box.axes[:, 0].copy()
    tilt = float(np.arcsin(min(1.0, abs(x[2]))))
    if tilt > config.max_primary_tilt_rad:
        raise ValueError(f"tool {tool.name!r} stands: its primary axis (the minimum bounding box's longest edge, "
                         f"{box.extents_m[0] * 1000:.0f} mm) is {np.degrees(tilt):.0f} deg from the table plane (at most "
                         f"{np.degrees(config.max_primary_tilt_rad):.0f}); 000's top-down grasp needs the tool lying down")
    x[2] = 0.0
    x /= np.linalg.norm(x)
    Pw = P @ R.T + t
    hmask = np.isin(idx, handle_part_indices(tool))
    c = box.center_m
    if hmask.any() and (~hmask).any():
        if np.dot(Pw[~hmask].mean(axis=0) - Pw[hmask].mean(axis=0), x) < 0:
            x = -x
    z = np.array([0.0, 0.0, 1.0])
    y = np.cross(z, x)
    T_adj = make_T(np.column_stack([x, y, z]), c)
    Q = (Pw - c) @ T_adj[:3, :3]
    lo, hi = float(Q[:, 0].min()), float(Q[:, 0].max())
    nb = max(1, int(np.ceil((hi - lo) / config.profile_bin_m)))
    edges = np.linspace(lo, hi, nb + 1)
    k = np.clip(np.searchsorted(edges, Q[:, 0], side="right") - 1, 0, nb - 1)
    width = np.full(nb, np.nan)
    top = np.full(nb, np.nan)
    bot = np.full(nb, np.nan)
    for b in range(nb):
        q = Q[k == b]
        if len(q):
            width[b] = float(np.ptp(q[:, 1]))
            top[b] = float(q[:, 2].max())
            bot[b] = float(q[:, 2].min())
    h_int = None
    if hmask.any():
        h_int = (float(Q[hmask, 0].min()), float(Q[hmask, 0].max()))
    h_c = None if h_int is None else 0.5 * (h_int[0] + h_int[1])
    return AdjustedFrame(T_adj, 0.5 * (edges[:-1] + edges[1:]), width, top, bot, h_int, h_c, (lo, hi), Q)


def project_on_primary_axis(frame: AdjustedFrame, p_world: Array) -> float:
    """000 §II-D2: the coordinate [m] along the primary axis of the projection of
    ``p_world`` (3,) onto the axis through the bounding-box centre."""
    x = frame.T_world_adj[:3, 0]
    return float(np.dot(np.asarray(p_world, float) - frame.T_world_adj[:3, 3], x))


@dataclass(frozen=True)
class GraspCheck:
    """Outcome of the checks at one axis position ``s_m`` [m]: ``ok`` or the ``reason``;
    ``check`` names the check that refused ("handle", "receiver", "end", "material",
    "flat", "wide", "wedge", "opening", "slide", "body", "ik")."""

    s_m: float
    ok: bool
    reason: str = ""
    width_m: float = 0.0
    failure: str = "grasp_infeasible"
    plans: tuple = field(default_factory=tuple)
    check: str = ""


def _clip_z(P: Array, z_lo: float, z_hi: float) -> Array:
    """The convex polygon ``P`` (K, 2) in (y, z), ordered, clipped to z_lo <= z <= z_hi
    (Sutherland-Hodgman against the two lines)."""
    def clip(poly: Array, keep) -> Array:
        out = []
        n = len(poly)
        for i in range(n):
            a, b = poly[i], poly[(i + 1) % n]
            fa, fb = keep(a), keep(b)
            if fa >= 0:
                out.append(a)
            if (fa >= 0) != (fb >= 0):
                t = fa / (fa - fb)
                out.append(a + t * (b - a))
        return np.asarray(out, float).reshape(-1, 2)
    P = clip(P, lambda q: q[1] - z_lo)
    return clip(P, lambda q: z_hi - q[1]) if len(P) else P


def pad_section(tool: ToolModel, frame: AdjustedFrame, T_world_tool: Array, lo: float, hi: float, z_lo: float,
                z_hi: float) -> Array:
    """The part of the tool's cross-section the pads close on, as a convex polygon (K, 2)
    in the adjusted frame's (y, z) [m]: the hull of the mesh's sections across the primary
    axis at the pads' ends and middle (``lo``, ``hi`` along x, 1 mm inside), clipped to the
    pads' span ``z_lo``..``z_hi`` (adjusted-frame heights). Empty (0, 2) when no section."""
    from robot_handover.planning.squeeze import section_hull

    mesh = tool.mesh()
    T_tool_adj = np.linalg.inv(T_world_tool) @ frame.T_world_adj
    n_tool = T_tool_adj[:3, 0]
    pts = []
    for x in (lo + 0.001, 0.5 * (lo + hi), hi - 0.001):
        o = (T_tool_adj @ np.array([x, 0.0, 0.0, 1.0]))[:3]
        sl = mesh.section(plane_origin=o, plane_normal=n_tool)
        if sl is None:
            continue
        V = np.asarray(sl.vertices, float)
        Q = (V - T_tool_adj[:3, 3]) @ T_tool_adj[:3, :3]
        pts.append(Q[:, 1:3])
    if not pts:
        return np.zeros((0, 2))
    H = section_hull(np.vstack(pts))
    if len(H) >= 3:
        H = _clip_z(H, z_lo, z_hi)
    return H


def _settle(H: Array, tilt_rad: float, cfg: TaskGraspConfig) -> tuple[SqueezeResult, float]:
    """Squeeze of the pads' section ``H`` (K, 2): (result at the chosen tilt, the tilt [rad]).
    At a maximum of the diameter function the gripper is tilted by ``tilt_rad`` (the turn
    then goes toward the flats on that side)."""
    r0 = squeeze(H, 0.0, 1.0, cfg.squeeze)
    if abs(r0.turn_rad) > cfg.max_settle_turn_rad:
        # A flat slab whose minimum lies far away (a bowl squeezed across its width, where
        # the squeeze would stand it on edge): the pads' friction holds it in the cell.
        return SqueezeResult(0.0, 0.0, 0.0, r0.width0_m, r0.width0_m, False), 0.0
    if not r0.at_maximum or tilt_rad == 0.0:
        return r0, 0.0
    return squeeze(H, tilt_rad, 1.0, cfg.squeeze), tilt_rad


def _polygon_centroid(H: Array) -> Array:
    """Area centroid (2,) of the ordered polygon ``H`` (K, 2); the vertex mean when degenerate."""
    if len(H) < 3:
        return H.mean(axis=0)
    x, y = H[:, 0], H[:, 1]
    xs, ys = np.roll(x, -1), np.roll(y, -1)
    c = x * ys - xs * y
    A = 0.5 * c.sum()
    if abs(A) < 1e-12:
        return H.mean(axis=0)
    return np.array([((x + xs) * c).sum(), ((y + ys) * c).sum()]) / (6.0 * A)


def _check_position(tool: ToolModel, frame: AdjustedFrame, s: float, table_height_m: float, ik: DampedLeastSquaresIK,
                    max_opening_m: float, T_world_tool: Array, cfg: TaskGraspConfig, q_seed: Array | None,
                    solve_ik: bool = True) -> GraspCheck:
    """The checks of a grasp across the axis at ``s`` [m along the primary axis]; the plans
    at ``s`` when they pass. ``solve_ik`` False stops after the geometric checks (no plans:
    the extent of a feasible interval is sought with it)."""
    lo, hi = s - cfg.pad_half_length_m, s + cfg.pad_half_length_m
    if frame.handle_interval_m is not None:
        h0, h1 = frame.handle_interval_m
        if hi > h0 - cfg.handle_clearance_m and lo < h1 + cfg.handle_clearance_m:
            return GraspCheck(s, False, f"the pads at {s * 1000:+.0f} mm would touch the handle "
                                        f"[{h0 * 1000:+.0f}, {h1 * 1000:+.0f}] mm", check="handle")
        front = cfg.receiver_front_m(frame.handle_interval_m, s - cfg.gripper_half_width_m)
        if s - cfg.gripper_half_width_m < front + cfg.receiver_gap_m:
            return GraspCheck(s, False, f"the fingers at {s * 1000:+.0f} mm (+-{cfg.gripper_half_width_m * 1000:.1f} mm) would meet the receiver's hand on the handle "
                                        f"(its edge at {front * 1000:+.0f} mm, gap {cfg.receiver_gap_m * 1000:.0f} mm)",
                              check="receiver")
    if lo < frame.x_range_m[0] or hi > frame.x_range_m[1]:
        return GraspCheck(s, False, f"the pads at {s * 1000:+.0f} mm would overhang the tool's end", check="end")
    width, top, bottom, nfill = frame.band(lo, hi)
    if nfill == 0 or width < 1e-3:
        return GraspCheck(s, False, f"no material between the pads at {s * 1000:+.0f} mm", check="material")
    c_z = frame.T_world_adj[2, 3]
    # TCP height as in grasp_topdown: the section's mid height, but the finger links' lowest
    # point at least tip_clearance_m above the table.
    z_mid = c_z + 0.5 * (top + bottom)
    depth = cfg.pad_depth_m(width)
    z_tcp = max(z_mid, table_height_m + cfg.tip_clearance_m + depth)
    contact = frame.side_contact_height(lo, hi, z_tcp - depth - c_z, cfg.pad_length_m, cfg.side_band_m)
    if contact < cfg.min_contact_height_m:
        return GraspCheck(s, False, f"the tool lies too flat at {s * 1000:+.0f} mm for a top-down grasp: the pads would "
                                    f"touch {contact * 1000:.1f} mm of its sides (at least "
                                    f"{cfg.min_contact_height_m * 1000:.0f} mm)", width, "too_flat", check="flat")
    if width > cfg.max_width_m:
        return GraspCheck(s, False, f"the tool is {width * 1000:.0f} mm wide at {s * 1000:+.0f} mm, wider than the "
                                    f"{cfg.max_width_m * 1000:.0f} mm the finger-tip model allows", width, check="wide")
    w_min = frame.band_min_width(lo, hi)
    if width - w_min > cfg.max_width_change_m:
        return GraspCheck(s, False, f"the tool's width changes {1000 * (width - w_min):.0f} mm across the pads at "
                                    f"{s * 1000:+.0f} mm: the pads would squeeze it out", width,
                          check="wedge")
    if width + cfg.width_margin_m > max_opening_m:
        return GraspCheck(s, False, f"the tool is {width * 1000:.0f} mm wide at {s * 1000:+.0f} mm; the gripper opens "
                                    f"{max_opening_m * 1000:.0f} mm (margin {cfg.width_margin_m * 1000:.0f} mm)", width,
                          check="opening")
    for a, b in ((lo - cfg.release_slide_m, lo - 1e-4), (hi + 1e-4, hi + cfg.release_slide_m)):
        w_near, _, _, n_near = frame.band(a, b)
        if n_near and w_near + cfg.width_margin_m > max_opening_m:
            return GraspCheck(s, False, f"a part {w_near * 1000:.0f} mm wide within {cfg.release_slide_m * 1000:.0f} mm of "
                                        f"the pads at {s * 1000:+.0f} mm would catch the open fingers (opening "
                                        f"{max_opening_m * 1000:.0f} mm) as the receiver pulls the tool", width,
                              check="slide")
    # Collision-free approach: the gripper body passes above the tool around the grasp.
    _, top_body, _, _ = frame.band(s - cfg.body_half_depth_m, s + cfg.body_half_depth_m)
    if c_z + top_body > z_tcp + cfg.body_above_tcp_m:
        return GraspCheck(s, False, f"the tool rises {1000 * (c_z + top_body - table_height_m):.0f} mm above the table "
                                    f"near {s * 1000:+.0f} mm: the gripper body would hit it", width, check="body")
    if not solve_ik:
        return GraspCheck(s, True, "", width)
    x = frame.T_world_adj[:3, 0]
    p = frame.T_world_adj[:3, 3] + s * x
    p = np.array([p[0], p[1], z_tcp])
    # The squeeze (Goldberg's diameter function of the section between the pads): where the
    # section sits at a maximum of its width (a hexagon across its corners) the gripper is
    # tilted about the primary axis so that the part turns toward one known side; the plan's
    # T_tool_tcp is the settled transform, the one that holds during the transport.
    z_pad_lo = z_tcp - depth - c_z
    H = pad_section(tool, frame, T_world_tool, lo, hi, z_pad_lo, z_pad_lo + cfg.pad_length_m)
    tilt, sq = 0.0, None
    if len(H) >= 2:
        sq, tilt = _settle(H, cfg.roll_tilt_rad, cfg)
        if tilt != 0.0:
            # The tilted pads' and body's lowest edges must keep their clearances.
            w_half = 0.5 * width
            drop = depth * np.cos(tilt) + (w_half + cfg.pad_thickness_m) * np.sin(abs(tilt))
            body = cfg.body_above_tcp_m * np.cos(tilt) - cfg.body_half_width_m * np.sin(abs(tilt))
            # The TCP rises where the tilted pads would come too low (the pads are 37 mm
            # long: a thin shaft stays between them).
            z_tilt = max(z_tcp, table_height_m + cfg.tip_clearance_m + drop)
            if z_tilt - z_tcp > 0.25 * cfg.pad_length_m or c_z + top_body > z_tilt + body:
                sq, tilt = squeeze(H, 0.0, 1.0, cfg.squeeze), 0.0
            else:
                z_tcp = z_tilt
    R_tilt = R_from_axis_angle(x, tilt)
    p[2] = z_tcp
    T_world_tool_settled = np.asarray(T_world_tool, float)
    if sq is not None and sq.turn_rad != 0.0 and not (sq.at_maximum and tilt == 0.0):
        c_sec = _polygon_centroid(H)
        p_axis = frame.T_world_adj[:3, 3] + s * x + frame.T_world_adj[:3, :3] @ np.array([0.0, c_sec[0], c_sec[1]])
        R_turn = R_from_axis_angle(x, sq.turn_rad)
        T_turn = make_T(R_turn, p_axis - R_turn @ p_axis)
        T_world_tool_settled = T_turn @ T_world_tool_settled
    settle_info = {"closing": "across", "tilt_rad": tilt, "roll_turn_rad": 0.0 if sq is None else sq.turn_rad,
                   "roll_at_maximum": bool(sq is not None and sq.at_maximum),
                   "roll_predicted": not (sq is not None and sq.at_maximum and tilt == 0.0),
                   "width_settled_m": width if sq is None else sq.width_m}
    return _grasps_at(tool, T_world_tool, T_world_tool_settled, p, x, R_tilt, s, width, settle_info, "a top-down",
                      ik, cfg, q_seed)


def _grasps_at(tool: ToolModel, T_world_tool: Array, T_world_tool_settled: Array, p: Array, x_world: Array,
               R_tilt: Array, s: float, width: float, info: dict, kind: str, ik: DampedLeastSquaresIK,
               cfg: TaskGraspConfig, q_seed: Array | None) -> GraspCheck:
    """The grasp plans at TCP position ``p`` (3,) [m] with TCP x = +-``x_world`` (3,), the
    approach straight down turned by ``R_tilt`` (3, 3), both signs that have an IK solution
    for the pre-grasp and the grasp; ``T_tool_tcp`` relative to the tool as it will settle
    in the pads (``T_world_tool_settled``)."""
    plans = []
    for sign in (1.0, -1.0):
        x_tcp = sign * x_world
        z_ee = np.array([0.0, 0.0, -1.0])
        R = R_tilt @ np.column_stack([x_tcp, np.cross(z_ee, x_tcp), z_ee])
        T_grasp = make_T(R, p)
        T_pre = make_T(R, p + [0.0, 0.0, cfg.pregrasp_height_m])
        sol_pre = ik.solve(T_pre, None if q_seed is None else [q_seed])
        if not sol_pre.ok:
            continue
        sol = ik.solve(T_grasp, [sol_pre.q])
        if not sol.ok:
            continue
        part = _part_at(tool, T_world_tool, p, cfg.n_samples)
        plans.append(GraspPlan(True, "", "", T_world_tcp_grasp=T_grasp, T_world_tcp_pregrasp=T_pre,
                               T_tool_tcp=np.linalg.inv(T_world_tool_settled) @ T_grasp, width_m=width, part=part,
                               q_grasp=sol.q, info={"q_pregrasp": sol_pre.q, "s_m": s, "sign": sign, **info}))
    if not plans:
        return GraspCheck(s, False, f"no inverse-kinematics solution for {kind} grasp at "
                                    f"{np.round(p, 3).tolist()}", width, "ik_failed", check="ik")
    return GraspCheck(s, True, "", width, "", tuple(plans))


def _along_blocks(frame: AdjustedFrame, z_lo: float, cfg: TaskGraspConfig) -> list[tuple[float, float]]:
    """Blocks along the axis the pads can close on lengthwise: maximal runs of profile bins
    whose top reaches ``z_lo + along_min_contact_height_m`` (adjusted-frame heights [m]);
    each as the (lo, hi) extent [m] of its samples above ``z_lo`` (the pads touch only
    material above their lower edge)."""
    tall = np.isfinite(frame.top_m) & (frame.top_m >= z_lo + cfg.along_min_contact_height_m)
    half = 0.5 * (frame.bins_m[1] - frame.bins_m[0]) if len(frame.bins_m) > 1 else 0.5 * cfg.profile_bin_m
    Q = frame.points_adj
    above = Q[Q[:, 2] >= z_lo]
    out = []
    k = 0
    n = len(tall)
    while k < n:
        if not tall[k]:
            k += 1
            continue
        j = k
        while j + 1 < n and tall[j + 1]:
            j += 1
        x0, x1 = frame.bins_m[k] - 3 * half, frame.bins_m[j] + 3 * half
        q = above[(above[:, 0] >= x0) & (above[:, 0] <= x1)]
        if len(q):
            out.append((float(q[:, 0].min()), float(q[:, 0].max())))
        k = j + 1
    return out


def _check_along(tool: ToolModel, frame: AdjustedFrame, block: tuple[float, float], table_height_m: float,
                 ik: DampedLeastSquaresIK, max_opening_m: float, T_world_tool: Array, cfg: TaskGraspConfig,
                 q_seed: Array | None) -> GraspCheck:
    """The along-axis grasp over ``block`` (lo, hi) [m along the axis]: the opening (TCP y)
    along the primary axis, the pads on the block's two end faces, their lower edge
    ``tip_clearance_m`` above the table or ``along_pass_clearance_m`` above whatever lies
    under the fingers outside the block (a spoon's neck), whichever is higher.

    Checks: the block's length plus the margin against the opening (and the finger-tip
    model's ``max_width_m``); the contact height on both end faces; the contacts within
    the pads' band across the axis; the fingers off the handle and the receiver's hand;
    the open fingers and the gripper body clear of the tool on the approach; IK.
    """
    a, b = block
    Q = frame.points_adj
    c_z = frame.T_world_adj[2, 3]
    z_t = table_height_m - c_z
    f = cfg.along_finger_depth_m
    across = np.abs(Q[:, 1]) <= cfg.gripper_half_width_m
    s = 0.5 * (a + b)
    L = b - a
    if L + cfg.width_margin_m > max_opening_m:
        return GraspCheck(s, False, f"the block [{a * 1000:+.0f}, {b * 1000:+.0f}] mm is {L * 1000:.0f} mm long; the "
                                    f"gripper opens {max_opening_m * 1000:.0f} mm (margin {cfg.width_margin_m * 1000:.0f} mm)", L)
    if L > cfg.max_width_m:
        return GraspCheck(s, False, f"the block [{a * 1000:+.0f}, {b * 1000:+.0f}] mm is {L * 1000:.0f} mm long, more than "
                                    f"the {cfg.max_width_m * 1000:.0f} mm the finger-tip model allows", L)
    if frame.handle_interval_m is not None:
        h0, h1 = frame.handle_interval_m
        if b + f > h0 - cfg.handle_clearance_m and a - f < h1 + cfg.handle_clearance_m:
            return GraspCheck(s, False, f"the fingers on [{(a - f) * 1000:+.0f}, {(b + f) * 1000:+.0f}] mm would touch "
                                        f"the handle [{h0 * 1000:+.0f}, {h1 * 1000:+.0f}] mm", L)
        fl = cfg.along_linkage_depth_m
        front = cfg.receiver_front_m(frame.handle_interval_m, a - fl)
        if a - fl < front + cfg.receiver_gap_m:
            return GraspCheck(s, False, f"the finger linkage behind {a * 1000:+.0f} mm (to {(a - fl) * 1000:+.0f} mm) would "
                                        f"meet the receiver's hand on the handle (its edge at {front * 1000:+.0f} mm, gap "
                                        f"{cfg.receiver_gap_m * 1000:.0f} mm)", L)
    # The pads' lower edge: above the table, and above the material under the closed fingers
    # outside the block (they pass over it).
    outside = across & (((Q[:, 0] >= a - f) & (Q[:, 0] < a - 1e-4)) | ((Q[:, 0] > b + 1e-4) & (Q[:, 0] <= b + f)))
    under = float(Q[outside, 2].max()) if np.any(outside) else -np.inf
    z_lo = max(z_t + cfg.tip_clearance_m, under + cfg.along_pass_clearance_m)
    z_hi = z_lo + cfg.pad_length_m
    contact = []
    for end, sgn in ((a, 1.0), (b, -1.0)):
        band = (sgn * (Q[:, 0] - end) <= cfg.side_band_m) & (sgn * (Q[:, 0] - end) >= -1e-4) & (Q[:, 2] >= z_lo) \
               & (Q[:, 2] <= z_hi)
        q = Q[band]
        if len(q) == 0:
            contact.append((0.0, 0.0))
            continue
        contact.append((float(q[:, 2].max() - q[:, 2].min()), float(np.abs(q[:, 1]).min())))
    h_min = min(h for h, _ in contact)
    if h_min < cfg.along_min_contact_height_m:
        return GraspCheck(s, False, f"closing along the axis over [{a * 1000:+.0f}, {b * 1000:+.0f}] mm the pads (lower edge "
                                    f"{(z_lo - z_t) * 1000:.1f} mm above the table) would touch {h_min * 1000:.1f} mm of "
                                    f"its end faces (at least {cfg.along_min_contact_height_m * 1000:.0f} mm)", L, "too_flat")
    y_off = max(y for _, y in contact)
    if y_off > cfg.along_pad_half_width_m:
        return GraspCheck(s, False, f"the block's end faces lie {y_off * 1000:.0f} mm off the axis, beyond the pads' "
                                    f"+-{cfg.along_pad_half_width_m * 1000:.0f} mm", L)
    depth = cfg.pad_depth_m(L)
    z_tcp_adj = z_lo + depth
    # Approach: the open fingers (at +-max_opening/2 along the axis, their tips higher than
    # when closed; the table's narrowest entry bounds the rise) come down outside the block.
    z_open = z_tcp_adj - cfg.pad_depth_m(max_opening_m)
    o = 0.5 * max_opening_m
    fingers_open = across & (np.abs(Q[:, 0] - s) >= o) & (np.abs(Q[:, 0] - s) <= o + f)
    if np.any(fingers_open) and float(Q[fingers_open, 2].max()) > z_open - cfg.along_pass_clearance_m:
        return GraspCheck(s, False, f"the open fingers at +-{o * 1000:.0f} mm around {s * 1000:+.0f} mm would come down "
                                    f"on the tool", L)
    body = (np.abs(Q[:, 0] - s) <= cfg.body_half_width_m) & (np.abs(Q[:, 1]) <= cfg.body_half_depth_m)
    if np.any(body) and float(Q[body, 2].max()) > z_tcp_adj + cfg.body_above_tcp_m:
        return GraspCheck(s, False, f"the tool rises above the gripper body's underside around {s * 1000:+.0f} mm", L)
    x, y = frame.T_world_adj[:3, 0], frame.T_world_adj[:3, 1]
    p = frame.T_world_adj[:3, 3] + s * x
    p = np.array([p[0], p[1], c_z + z_tcp_adj])
    info = {"tilt_rad": 0.0, "roll_turn_rad": 0.0, "roll_at_maximum": False, "roll_predicted": True,
            "width_settled_m": L, "closing": "along", "block_m": (a, b), "pad_lower_edge_above_table_m": z_lo - z_t,
            "contact_height_m": h_min}
    return _grasps_at(tool, T_world_tool, T_world_tool, p, y, np.eye(3), s, L, info, "an along-axis", ik, cfg, q_seed)


def plan_along_axis_grasps(tool: ToolModel, frame: AdjustedFrame, s0: float, table_height_m: float,
                           ik: DampedLeastSquaresIK, max_opening_m: float, T_world_tool: Array,
                           config: TaskGraspConfig = TaskGraspConfig(), q_seed: Array | None = None
                           ) -> tuple[list[GraspPlan], str]:
    """The along-axis fallback (documented rule; 000 §II-D closes across the axis only).

    When no grasp across the primary axis holds (a flat tool: the spoon's bowl across its
    width touches each flat pad at one vertical strip and pitches out on lift), the
    gripper closes along the axis over a block of the tool shorter than the opening: the
    pads on the block's two end faces, the fingers passing over lower material beyond
    them (a spoon's neck). Squeezed along its length the block cannot pitch without
    pushing the pads apart (the diameter function ``L cos t + h sin t`` of its side
    section has its minimum at t = 0), and the pads' friction at the ends holds the
    moment of the part outside. Blocks are tried nearest ``s0`` first (their centre's
    distance); a block under or beside the handle is never taken.

    Returns (plans best first, both TCP x signs each, ``info["closing"] = "along"``;
    reason when empty).
    """
    c_z = frame.T_world_adj[2, 3]
    z_lo = table_height_m - c_z + config.tip_clearance_m
    blocks = _along_blocks(frame, z_lo, config)
    if not blocks:
        return [], (f"no block of {tool.name!r} reaches {config.along_min_contact_height_m * 1000:.0f} mm above the pads' "
                    f"lower edge for an along-axis grasp")
    blocks.sort(key=lambda ab: abs(0.5 * (ab[0] + ab[1]) - s0))
    reasons = []
    for blk in blocks:
        chk = _check_along(tool, frame, blk, table_height_m, ik, max_opening_m, T_world_tool, config, q_seed)
        if chk.ok:
            return [GraspPlan(True, "", "", g.T_world_tcp_grasp, g.T_world_tcp_pregrasp, g.T_tool_tcp, g.width_m, g.part,
                              g.q_grasp, dict(g.info, s_contact_m=s0, fallback_shift_m=g.info["s_m"] - s0))
                    for g in chk.plans], ""
        reasons.append(chk.reason)
    return [], "; ".join(reasons)


def _part_at(tool: ToolModel, T_world_tool: Array, p_world: Array, n: int) -> str:
    """The part whose surface samples lie nearest the grasp axis point."""
    P, idx, _ = _tool_samples(tool, n)
    pt = np.linalg.inv(T_world_tool) @ np.append(p_world, 1.0)
    d = np.linalg.norm(P[:, :2] - pt[:2], axis=1)
    return tool.parts[int(idx[int(np.argmin(d))])].name


def _window_between_refusals(check: Callable[..., GraspCheck], scanned: list[GraspCheck], s_pref_m: float,
                             step_m: float, tol_m: float) -> GraspCheck | None:
    """A passing position between two neighbouring positions of the search that two
    different checks refused (one check's refusal gives way to another's: a feasible
    window narrower than the step may lie between them), by bisection to ``tol_m`` [m];
    the pairs nearest ``s_pref_m`` [m] first. None when no such window is found."""
    pts = sorted(scanned, key=lambda c: c.s_m)
    pairs = [(c0, c1) for c0, c1 in zip(pts, pts[1:])
             if not c0.ok and not c1.ok and c0.check != c1.check and c1.s_m - c0.s_m <= 1.5 * step_m]
    pairs.sort(key=lambda pr: abs(0.5 * (pr[0].s_m + pr[1].s_m) - s_pref_m))
    for c0, c1 in pairs:
        lo, hi = c0.s_m, c1.s_m
        while hi - lo > tol_m:
            mid = 0.5 * (lo + hi)
            c = check(mid, solve_ik=False)
            if c.ok:
                full = check(mid)
                return full if full.ok else None
            if c.check == c0.check:
                lo = mid
            elif c.check == c1.check:
                hi = mid
            else:
                break
    return None


def _interval_end(passes: Callable[[float], bool], s_ok_m: float, direction: float, reach_m: float, step_m: float,
                  tol_m: float) -> float:
    """Where the feasible interval around the passing position ``s_ok_m`` [m] ends in
    ``direction`` (+1 or -1 along the axis): the last passing position, to within ``tol_m``
    [m] (steps of ``step_m``, then bisection), or ``s_ok_m + direction * reach_m`` when it
    reaches that far."""
    inside = 0.0
    while inside < reach_m:
        d = min(inside + step_m, reach_m)
        if not passes(s_ok_m + direction * d):
            out = d
            while out - inside > tol_m:
                mid = 0.5 * (inside + out)
                if passes(s_ok_m + direction * mid):
                    inside = mid
                else:
                    out = mid
            return s_ok_m + direction * inside
        inside = d
    return s_ok_m + direction * inside


def robust_position(interval_m: tuple[float, float], s_pref_m: float, margin_m: float) -> float:
    """The position [m] nearest ``s_pref_m`` that keeps ``margin_m`` [m] from both ends of the
    feasible ``interval_m`` (lo, hi) [m]; its middle when it is shorter than twice the margin."""
    a, b = interval_m
    if b - a < 2.0 * margin_m:
        return 0.5 * (a + b)
    return float(np.clip(s_pref_m, a + margin_m, b - margin_m))


def _with_margin(check: Callable[..., GraspCheck], chk: GraspCheck, s_pref_m: float, margin_m: float,
                 cfg: TaskGraspConfig) -> tuple[GraspCheck, tuple[float, float]]:
    """The passing grasp ``chk`` moved inside its feasible interval so that it keeps
    ``margin_m`` [m] from the interval's ends (:func:`robust_position`, the interval sought
    up to twice the margin on each side with the geometric checks); ``chk`` itself when the
    moved position fails (an interval with a gap). Returns (the grasp, the interval)."""
    passes = lambda s: check(s, solve_ik=False).ok  # noqa: E731
    reach = 2.0 * margin_m
    interval = (_interval_end(passes, chk.s_m, -1.0, reach, cfg.search_step_m, cfg.search_tol_m),
                _interval_end(passes, chk.s_m, 1.0, reach, cfg.search_step_m, cfg.search_tol_m))
    s = robust_position(interval, s_pref_m, margin_m)
    if abs(s - chk.s_m) <= cfg.search_tol_m:
        return chk, interval
    moved = check(s)
    return (moved if moved.ok else chk), interval


def _plans_of(passing: list[GraspCheck], s0_m: float, first_reason: str, interval_m: tuple[float, float] | None,
              margin_m: float) -> list[GraspPlan]:
    """The plans of the passing positions, in order, with where they lie relative to the
    contact centre ``s0_m`` [m] (``fallback_shift_m``) and why they moved; the first one
    with its feasible interval ``interval_m`` [m] when a margin was kept."""
    out: list[GraspPlan] = []
    for i, chk in enumerate(passing):
        shift = chk.s_m - s0_m
        extra = {"feasible_interval_m": interval_m, "margin_sought_m": margin_m} if i == 0 and interval_m else {}
        for g in chk.plans:
            info = dict(g.info, s_contact_m=s0_m, fallback_shift_m=shift,
                        fallback_reason=first_reason if shift != 0.0 else "", **extra)
            out.append(GraspPlan(True, "", "", g.T_world_tcp_grasp, g.T_world_tcp_pregrasp, g.T_tool_tcp, g.width_m,
                                 g.part, g.q_grasp, info))
    return out


def _moved_reason(shift_m: float, first_reason: str, interval_m: tuple[float, float] | None, margin_m: float) -> str:
    """What the search did to the contact centre's grasp: "" when it stayed, else how far it
    moved [mm] and why (the centre's refusal, the margin kept inside the feasible interval)."""
    if shift_m == 0.0:
        return ""
    why = [first_reason] if first_reason else []
    if interval_m is not None:
        a, b = interval_m
        why.append(f"{margin_m * 1000:.1f} mm kept from the ends of the feasible interval "
                   f"[{a * 1000:+.1f}, {b * 1000:+.1f}] mm where it is long enough")
    return f"moved {shift_m * 1000:+.1f} mm along the axis: " + "; ".join(why)


def _search_offsets(s0_m: float, x_range_m: tuple[float, float], step_m: float) -> list[float]:
    """Offsets [m] from ``s0_m`` in ``step_m`` steps, nearest first (0, +step, -step, ...),
    until both ends of ``x_range_m`` are passed."""
    lo, hi = x_range_m
    offsets = [0.0]
    k = 1
    while True:
        d = k * step_m
        if s0_m + d > hi and s0_m - d < lo:
            return offsets
        offsets += [d, -d]
        k += 1


def plan_task_grasps(tool: ToolModel, T_world_tool: Array, p_tool_contact: Array, table_height_m: float,
                     ik: DampedLeastSquaresIK, max_opening_m: float, config: TaskGraspConfig = TaskGraspConfig(),
                     max_positions: int = 2, q_seed: Array | None = None,
                     margin_m: float = 0.0) -> tuple[list[GraspPlan], str]:
    """Feasible grasps for the contact centre ``p_tool_contact`` (3,) [m, tool frame], best
    first (the projected contact centre, then the fallback positions nearest to it; both
    orientation signs at each). Returns (plans, reason): ``reason`` says why the list is
    empty, or what the fallback moved, else "".

    ``margin_m`` [m]: how far the pose ``T_world_tool`` may misplace the tool along its
    axis (a located pose's error bound; 0 for a known pose). The first grasp then keeps
    that far from the ends of its feasible interval along the axis where the interval is
    long enough, else it takes the interval's middle, so that the grasp planned on the
    located pose also holds on the true one as far as the interval allows.
    """
    try:
        frame = adjusted_frame(tool, T_world_tool, config)
    except ValueError as e:
        return [], str(e)
    p_world = T_world_tool[:3, :3] @ np.asarray(p_tool_contact, float) + T_world_tool[:3, 3]
    s0 = project_on_primary_axis(frame, p_world)

    def check(s: float, solve_ik: bool = True) -> GraspCheck:
        return _check_position(tool, frame, s, table_height_m, ik, max_opening_m, T_world_tool, config, q_seed,
                               solve_ik)

    scanned: list[GraspCheck] = []
    passing: list[GraspCheck] = []
    first_reason = ""
    for off in _search_offsets(s0, frame.x_range_m, config.search_step_m):
        chk = check(s0 + off)
        scanned.append(chk)
        if not chk.ok:
            if off == 0.0:
                first_reason = chk.reason
            continue
        passing.append(chk)
        if len(passing) >= max_positions:
            break
    if not passing:
        narrow = _window_between_refusals(check, scanned, s0, config.search_step_m, config.search_tol_m)
        passing = [] if narrow is None else [narrow]
    interval = None
    if passing and margin_m > 0.0:
        passing[0], interval = _with_margin(check, passing[0], s0, margin_m, config)
    out = _plans_of(passing, s0, first_reason, interval, margin_m)
    if out:
        return out, _moved_reason(out[0].info["fallback_shift_m"], first_reason, interval, margin_m)
    widths = [c.width_m for c in scanned if c.width_m > 0]
    ik_refusals = [c.reason for c in scanned if c.failure == "ik_failed"]
    last_ik = ik_refusals[-1] if ik_refusals else ""
    flat = [c.reason for c in scanned if c.failure == "too_flat"]
    across_why = first_reason
    if config.along_axis:
        along, along_why = plan_along_axis_grasps(tool, frame, s0, table_height_m, ik, max_opening_m, T_world_tool,
                                                  config, q_seed)
        if along:
            a, b = along[0].info["block_m"]
            return along, (f"no grasp across the primary axis holds (at the contact centre: {across_why}); closing "
                           f"along the axis over [{a * 1000:+.0f}, {b * 1000:+.0f}] mm ({along[0].part})")
    if widths and min(widths) + config.width_margin_m > max_opening_m:
        return [], (f"tool {tool.name!r} is wider than the gripper's opening ({max_opening_m * 1000:.0f} mm) everywhere "
                    f"off the handle (narrowest {min(widths) * 1000:.0f} mm)")
    if widths and min(widths) > config.max_width_m:
        return [], (f"tool {tool.name!r} is wider than {config.max_width_m * 1000:.0f} mm everywhere off the handle "
                    f"(narrowest {min(widths) * 1000:.0f} mm): no grasp the fingers can close on")
    if last_ik:
        return [], last_ik
    if flat:
        return [], (f"tool {tool.name!r} lies too flat for a top-down grasp wherever it fits the gripper off the "
                    f"handle (the pads would touch less than {config.min_contact_height_m * 1000:.0f} mm of its "
                    f"sides; e.g. {flat[0]})" + (f"; closing along the axis: {along_why}" if config.along_axis else ""))
    return [], f"no grasp of {tool.name!r} off the handle passes the checks (at the contact centre: {first_reason})"


def grasp_failure(reason: str) -> str:
    """Episode failure name for a grasp ``reason``."""
    return "ik_failed" if "inverse-kinematics" in reason else "grasp_infeasible"

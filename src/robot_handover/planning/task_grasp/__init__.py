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

The package, one concept a module:

- :mod:`~robot_handover.planning.task_grasp.config`: :class:`TaskGraspConfig`;
- :mod:`~robot_handover.planning.task_grasp.frame`: the adjusted frame and the width profile;
- :mod:`~robot_handover.planning.task_grasp.settle`: the pads' section of the tool and its squeeze;
- :mod:`~robot_handover.planning.task_grasp.grasp_check`: a position's outcome and its plans;
- :mod:`~robot_handover.planning.task_grasp.across`: the grasp across the axis at one position;
- :mod:`~robot_handover.planning.task_grasp.along`: the along-axis fallback;
- :mod:`~robot_handover.planning.task_grasp.search`: :func:`plan_task_grasps`, the search along the axis.
"""

# The package's names, and the private ones other modules use.
from robot_handover.planning.task_grasp.config import TaskGraspConfig
from robot_handover.planning.task_grasp.frame import (
    AdjustedFrame,
    _tool_samples,
    adjusted_frame,
    handle_part_indices,
    project_on_primary_axis,
)
from robot_handover.planning.task_grasp.settle import pad_section
from robot_handover.planning.task_grasp.grasp_check import GraspCheck
from robot_handover.planning.task_grasp.along import plan_along_axis_grasps
from robot_handover.planning.task_grasp.search import plan_task_grasps, robust_position, search_task_grasps
from robot_handover.tools.view import adjusted_tool_view  # the planners' name for it

__all__ = [
    "AdjustedFrame",
    "GraspCheck",
    "TaskGraspConfig",
    "adjusted_frame",
    "adjusted_tool_view",
    "handle_part_indices",
    "pad_section",
    "plan_along_axis_grasps",
    "plan_task_grasps",
    "project_on_primary_axis",
    "robust_position",
    "search_task_grasps",
]

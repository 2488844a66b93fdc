"""Values of the skills layer: demonstrations in, learned task skills out (layer 4).

Frames used throughout:

* ``world``: z up (the project's world frame).
* ``manip``: the manipulandum's body frame (pot, block, soft block, nail, screw),
  taken at the start of a demonstration.
* ``goal``: the frame in which a task's goal is defined (paper 000 §II-C: "the
  choice of the frames of reference is dependent on the type of tasks in the
  task taxonomy"). For a task whose goal is defined in the *manipulandum* frame
  (screw-driving follows the screw's axis; a cut follows the cut line) ``goal =
  manip``. For a task whose goal is defined in the *world* frame (stirring needs
  a vertical tool whatever the pot's pose; pushing moves the block in a world
  direction) ``goal`` has the world's orientation and the manipulandum's origin
  (a translation of ``world``), so positions stay relative to the manipulandum.
* ``tool``: the tool's own frame (see :mod:`robot_handover.tools.model`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from robot_handover.geometry.screw import swing_twist_angle
from robot_handover.geometry.transforms import R_from_axis_angle, angle_between_rotations

Array = NDArray[np.float64]

#: Skill file format version written by :mod:`robot_handover.skills.io`.
SKILL_FORMAT_VERSION = 2
#: Skill file versions this code reads (version 1 has no dense functional-part cloud).
READABLE_SKILL_VERSIONS = (1, 2)

#: Task categories of the taxonomy (TRI-STAR as used by paper 000 §II-C).
POSE_CHANGE_GENERAL = "pose_change_general"
POSE_CHANGE_SPECIFIC = "pose_change_specific"
OTHER = "other"
CATEGORIES = (POSE_CHANGE_GENERAL, POSE_CHANGE_SPECIFIC, OTHER)
GOAL_FRAMES = ("world", "manipulandum")


@dataclass(frozen=True, eq=False)
class Demonstration:
    """One recorded tool-use demonstration.

    Attributes:
        task: task name (see :mod:`robot_handover.skills.tasks`).
        tool_name: the source tool that was used.
        manipulandum_name: e.g. ``"pot"``, ``"screw_table"``.
        t_s: sample times (K,) [s], increasing.
        T_world_tool: tool poses (K, 4, 4).
        T_world_manip: manipulandum poses (K, 4, 4).
        contact_frame: sample index (M,) of each recorded tool-manipulandum contact.
        p_tool_contact: contact positions in the tool frame (M, 3) [m].
        is_container: True when the manipulandum holds the tool inside it (a pot).
        params: the variation drawn for this demonstration (for diagnostics), e.g.
            ``{"symmetry_angle_rad": 3.14, "speed_scale": 1.1}``.
    """

    task: str
    tool_name: str
    manipulandum_name: str
    t_s: Array
    T_world_tool: Array
    T_world_manip: Array
    contact_frame: NDArray[np.int64]
    p_tool_contact: Array
    is_container: bool = False
    params: dict[str, float] = field(default_factory=dict)

    @property
    def n_samples(self) -> int:
        """Number of pose samples K."""
        return int(self.t_s.shape[0])

    @property
    def has_contact(self) -> bool:
        """True when at least one tool-manipulandum contact was recorded."""
        return int(self.contact_frame.shape[0]) > 0


@dataclass(frozen=True)
class TaskType:
    """Where a task sits in the taxonomy.

    Attributes:
        category: ``pose_change_general`` (the manipulandum's pose changes, goal
            defined relative to the world, e.g. push), ``pose_change_specific`` (pose
            changes, goal defined relative to the manipulandum, e.g. screw-drive) or
            ``other`` (the goal is the contact/motion itself: stir, cut, knock).
        goal_frame: ``"world"`` or ``"manipulandum"``: the frame the goal is defined in.
        pose_change_fraction: fraction of demonstrations whose manipulandum moved
            (more than the pose-change thresholds) - the evidence for ``category``.
        frame_spread_world_rad: median spread of the start orientations in the world
            frame (modulo the contact-pose symmetry) [rad] - the evidence for ``goal_frame``.
        frame_spread_manip_rad: the same in the manipulandum frame [rad].
    """

    category: str
    goal_frame: str
    pose_change_fraction: float = 0.0
    frame_spread_world_rad: float = 0.0
    frame_spread_manip_rad: float = 0.0

    def __post_init__(self) -> None:
        if self.category not in CATEGORIES:
            raise ValueError(f"task category {self.category!r} is not one of {CATEGORIES}")
        if self.goal_frame not in GOAL_FRAMES:
            raise ValueError(f"goal frame {self.goal_frame!r} is not one of {GOAL_FRAMES}")


@dataclass(frozen=True, eq=False)
class ContactArea:
    """The part of the tool that touches the manipulandum during use.

    Attributes:
        indices: indices (M,) into the source tool's sampled cloud.
        points_tool: those points in the tool frame (M, 3) [m].
    """

    indices: NDArray[np.int64]
    points_tool: Array

    @property
    def center_tool(self) -> Array:
        """Centre of the axis-aligned bounding box of the points (3,) [m] (paper 000 §II-D2
        takes the contact centre as the centre of a bounding box, to reduce density bias)."""
        return 0.5 * (self.points_tool.min(axis=0) + self.points_tool.max(axis=0))


#: Kinds of contact-pose classes.
SYMMETRY_NONE = "none"
SYMMETRY_DISCRETE = "discrete"
SYMMETRY_CONTINUOUS = "continuous"


@dataclass(frozen=True, eq=False)
class ContactPoseClass:
    """A class of tool poses at the start of use: one start pose, and the poses obtained
    from it by rotating about an axis within the allowed angles (paper 000 §II-C).

    Attributes:
        T_goal_tool_start: the chosen start pose of the tool in the goal frame (4, 4).
        axis_goal: unit rotation axis (3,) in the goal frame.
        point_goal: a point on the rotation axis (3,) in the goal frame [m].
        kind: ``"none"`` (a single pose), ``"discrete"`` (the angles in ``angles_rad``:
            a slotted screwdriver meets a slot two ways), or ``"continuous"`` (any angle in
            ``angle_range_rad``: a hammer meets a nail from any direction about its axis).
        angles_rad: allowed angles [rad] about the axis (discrete kind; includes 0).
        angle_range_rad: (lo, hi) [rad] allowed interval (continuous kind; 2 pi wide for
            a full circle).
    """

    T_goal_tool_start: Array
    axis_goal: Array
    point_goal: Array
    kind: str = SYMMETRY_NONE
    angles_rad: tuple[float, ...] = (0.0,)
    angle_range_rad: tuple[float, float] = (0.0, 0.0)

    def __post_init__(self) -> None:
        if self.kind not in (SYMMETRY_NONE, SYMMETRY_DISCRETE, SYMMETRY_CONTINUOUS):
            raise ValueError(f"contact-pose class kind {self.kind!r} is not none/discrete/continuous")

    @property
    def R_goal_tool_start(self) -> Array:
        """Rotation (3, 3) of the start pose in the goal frame."""
        return self.T_goal_tool_start[:3, :3]

    @property
    def is_full_circle(self) -> bool:
        """True for a continuous class spanning 2 pi."""
        lo, hi = self.angle_range_rad
        return self.kind == SYMMETRY_CONTINUOUS and hi - lo >= 2 * np.pi - 1e-6

    def allowed_angles(self, step_rad: float = np.deg2rad(15.0)) -> Array:
        """Angles (K,) [rad] to enumerate: the discrete set, or the continuous range
        sampled every ``step_rad`` (a full circle without repeating its end)."""
        if self.kind == SYMMETRY_NONE:
            return np.zeros(1)
        if self.kind == SYMMETRY_DISCRETE:
            return np.asarray(self.angles_rad, dtype=float)
        lo, hi = self.angle_range_rad
        if self.is_full_circle:
            n = max(1, int(round(2 * np.pi / step_rad)))
            return lo + np.arange(n) * (2 * np.pi / n)
        n = max(1, int(np.ceil((hi - lo) / step_rad)))
        return np.linspace(lo, hi, n + 1)

    def rotation_about_axis(self, angle_rad: float) -> Array:
        """The rigid motion (4, 4) rotating by ``angle_rad`` about the class axis line (goal frame)."""
        R = R_from_axis_angle(self.axis_goal, angle_rad)
        T = np.eye(4)
        T[:3, :3] = R
        T[:3, 3] = self.point_goal - R @ self.point_goal
        return T

    def pose_candidates(self, step_rad: float = np.deg2rad(15.0)) -> Array:
        """Start poses of the tool in the goal frame (K, 4, 4) allowed by the class."""
        return np.stack([self.rotation_about_axis(a) @ self.T_goal_tool_start for a in self.allowed_angles(step_rad)])

    def angle_to(self, R_goal_tool: Array) -> float:
        """Angle [rad] between ``R_goal_tool`` (3, 3) and the nearest orientation of the class."""
        R0 = self.R_goal_tool_start
        if self.kind == SYMMETRY_CONTINUOUS:
            # Rotate the query back about the axis by its twist relative to the start pose,
            # clipped to the allowed range, then measure what is left.
            phi = swing_twist_angle(R_goal_tool @ R0.T, self.axis_goal)
            lo, hi = self.angle_range_rad
            if not self.is_full_circle:
                phi = float(np.clip(phi, lo, hi))
            return angle_between_rotations(R_from_axis_angle(self.axis_goal, phi) @ R0, R_goal_tool)
        return min(
            angle_between_rotations(R_from_axis_angle(self.axis_goal, a) @ R0, R_goal_tool)
            for a in self.allowed_angles()
        )


#: Phases of a trajectory segment.
PHASE_APPROACH = "approach"
PHASE_EFFECTIVE = "effective"
PHASE_WITHDRAWAL = "withdrawal"


@dataclass(frozen=True, eq=False)
class TrajectorySegment:
    """One key-point-to-key-point segment of a tool trajectory in exponential coordinates.

    The segment moves the tool from key pose ``T_k`` to ``T_k @ exp([S] theta)`` (body frame
    of the segment's start, see :mod:`robot_handover.geometry.screw`).

    Attributes:
        S: unit screw axis (6,) (omega, v).
        theta: angle [rad] (rotation) or distance [m] (translation).
        group: index of the group of segments with similar screw axes.
        phase: ``"approach"`` (hovering before contact), ``"effective"`` or ``"withdrawal"``.
        duration_s: time the demonstration took for the segment [s].
    """

    S: Array
    theta: float
    group: int
    phase: str
    duration_s: float


@dataclass(frozen=True, eq=False)
class TaskSkill:
    """What was learned about one task with one source tool (paper 000 §II-C).

    Attributes:
        task: task name.
        task_type: the taxonomy entry, with the evidence.
        source_tool: the name of the tool the demonstrations used.
        source_points_tool: the source tool's sampled cloud (N, 3) [m], tool frame.
        source_part_index: part index (N,) of each cloud point.
        source_part_names: name of each part of the source tool.
        source_part_roles: role of each part ("handle", "functional", "other").
        contact_area: the tool's contact area (indices into the source cloud).
        contact_pose_class: start pose in the goal frame, rotation axis and allowed angles.
        trajectory: key-point segments, approach + effective + withdrawal, starting from
            the contact-pose start pose (the first approach segment starts at the hover pose,
            ``T_goal_tool_hover``).
        T_goal_tool_hover: where the approach starts, in the goal frame (4, 4).
        goal_direction_world: for pose-change tasks, the mean unit displacement of the
            manipulandum in the goal frame (3,); zeros otherwise.
        n_demos: number of demonstrations learned from.
        stats: learning diagnostics (e.g. median start-orientation error [rad]).
        functional_points_tool: a dense sample (F, 3) [m, tool frame] of the source tool's
            functional part(s), for the local alignment of the substitution (the whole-tool
            cloud gives a small working end only a few dozen points: a screwdriver's tip 36 of
            2,000). None (skill files of version 1): the functional points of
            ``source_points_tool`` are used.
    """

    task: str
    task_type: TaskType
    source_tool: str
    source_points_tool: Array
    source_part_index: NDArray[np.int64]
    source_part_names: tuple[str, ...]
    source_part_roles: tuple[str, ...]
    contact_area: ContactArea
    contact_pose_class: ContactPoseClass
    trajectory: tuple[TrajectorySegment, ...]
    T_goal_tool_hover: Array
    goal_direction_world: Array
    n_demos: int
    stats: dict[str, float] = field(default_factory=dict)
    functional_points_tool: Array | None = None

    @property
    def R_goal_tool_start(self) -> Array:
        """The learned start orientation of use in the goal frame (3, 3)."""
        return self.contact_pose_class.R_goal_tool_start

    @property
    def functional_mask(self) -> NDArray[np.bool_]:
        """Which source cloud points (N,) lie on parts whose role is "functional"."""
        roles = np.asarray(self.source_part_roles, dtype=object)
        return roles[self.source_part_index] == "functional"

    @property
    def functional_cloud_tool(self) -> Array:
        """The source's functional part as points (F, 3) [m]: the dense sample when the skill
        has one, else the functional points of the whole-tool cloud."""
        if self.functional_points_tool is not None and len(self.functional_points_tool):
            return self.functional_points_tool
        return self.source_points_tool[self.functional_mask]

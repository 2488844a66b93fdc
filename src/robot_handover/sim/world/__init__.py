"""One world builder: MuJoCo scene fixtures that add to an :class:`mujoco.MjSpec`.

World frame (the convention of every fixture): z up, origin on the floor below the robot
base, lengths in metres, angles in radians unless a name says ``_deg``. The floor is the
plane z = 0; a table's top is at ``TableParams.top_z_m`` above it and its legs reach the
floor; the robot base stands at ``RobotMount.p_world_base`` (on the table top in the
handover cell). Each fixture takes a frozen dataclass of its parameters and adds named
elements to the spec's world body, in a fixed order (element order fixes the compiled
model's ids):

* :func:`robot_world` (:class:`RobotParams`): a new spec holding the mounted UR5e + 2F-85;
* :func:`add_floor` (:class:`FloorParams`), :func:`add_table` (:class:`TableParams`,
  :class:`TableLegs`), :func:`add_light` (:class:`LightParams`);
* :func:`add_camera` (:class:`CameraParams`), with the one look-at construction
  :func:`look_at_axes` / :func:`look_at_R_world_cam` / :func:`look_at_quat`;
* :func:`add_tool_body` (:class:`ToolBodyParams`, a free tool of convex collision parts),
  :func:`add_tool_mocap` (:class:`ToolMocapParams`, a posed visual tool);
* :func:`add_task_props` (:class:`PropsParams`).

Scenes built on it: :mod:`robot_handover.sim.scene` (the handover cell),
:mod:`robot_handover.sim.perception_scenes` and :mod:`robot_handover.sim.demonstrations.scenes`
are in this frame, their table tops at the cell's table height (``SceneConfig.table_height_m``);
:mod:`robot_handover.sim.tool_use.scene` keeps its origin on the table top (the frame above,
shifted up to the table top; its docstring says why) and places its table (and floor)
accordingly. :mod:`robot_handover.sim.bench_scene` (the planar 003 bench) stays MJCF (its
docstring says why).
"""

from robot_handover.sim.world.camera import (
    X_IF_VERTICAL,
    CameraParams,
    add_camera,
    look_at_axes,
    look_at_quat,
    look_at_R_world_cam,
)
from robot_handover.sim.world.props import PropsParams, add_task_props
from robot_handover.sim.world.robot import RobotParams, robot_world
from robot_handover.sim.world.surfaces import (
    DEFAULT_FRICTION,
    FloorParams,
    LightParams,
    TableLegs,
    TableParams,
    add_floor,
    add_light,
    add_table,
)
from robot_handover.sim.world.tool import (
    COLLISION_ONLY_GROUP,
    MIN_PART_THICKNESS_M,
    ROLE_RGBA,
    ToolBodyParams,
    ToolMocapParams,
    add_tool_body,
    add_tool_mocap,
    collision_hull,
)

__all__ = [
    "X_IF_VERTICAL", "CameraParams", "add_camera", "look_at_axes", "look_at_quat", "look_at_R_world_cam",
    "PropsParams", "add_task_props", "RobotParams", "robot_world", "DEFAULT_FRICTION", "FloorParams",
    "LightParams", "TableLegs", "TableParams", "add_floor", "add_light", "add_table", "COLLISION_ONLY_GROUP",
    "MIN_PART_THICKNESS_M", "ROLE_RGBA", "ToolBodyParams", "ToolMocapParams", "add_tool_body",
    "add_tool_mocap", "collision_hull",
]

"""The transfer bench's MuJoCo scene (:mod:`robot_handover.sim.transfer_bench`) as MJCF.

The scene: a planar three-joint arm (shoulder, elbow, wrist; hinges about world
y, PD position control with gravity compensation of the arm's own links and
Coulomb friction in the joints, like the HRP4R's) carries a parallel gripper
held parallel to the ground (003 §V-B); a wrist force/torque sensor and an
accelerometer sit on the gripper. Between the two finger pads hangs the object,
a free box with the tool's mass, held only by contact friction. In the bump
scenario a padded bar (a mocap capsule) waits under the tool's lower end.

Gripper modes: ``"force"`` (pads pushed by force actuators with a 20 ms lag,
the force-controlled gripper) or ``"compliant"`` (pads on stiff-ish position
servos, the position-commanded compliant gripper).

Units SI; world z up; the arm moves in the x–z plane, the pads close along y.

This scene is not built from the :mod:`robot_handover.sim.world` fixtures: it shares none of
their elements but a floor. Its robot is its own planar arm (not the UR5e of
:func:`~robot_handover.sim.world.robot_world`), it has no table, camera or tool mesh, and
its contact parameters (solref 4 ms, solimp) come from an MJCF default class that applies to
every geom, the floor included, which the fixtures (plain MjSpec elements) do not carry.
Its MJCF text (:func:`build_bench_xml`) is what the bench compiles.
"""

from __future__ import annotations

import math

from robot_handover.control.load_estimation import G
from robot_handover.geometry.transforms import min_jerk
from robot_handover.sim.bench_config import BenchConfig
from robot_handover.sim.bench_geometry import (
    FOREARM_M,
    OBJECT_HALF,
    OBJECT_TOP_ABOVE_TCP_M,
    P_TCP_TRANSPORT_START,
    PAD_HALF,
    Q_HANDOVER,
    RECEIVER_GRASP_OBJ,
    SHOULDER_POS,
    UPPER_ARM_M,
    WRIST_TO_TCP_M,
    fk_tcp,
)


def bump_geometry(cfg: BenchConfig) -> tuple[float, float, float, float]:
    """The obstacle's ``(x, z_park, z_hit, radius)`` [m]: under the tool's lower end mid-transport."""
    radius = 0.012
    p_goal = fk_tcp(Q_HANDOVER)
    x = P_TCP_TRANSPORT_START[0] + float(min_jerk(cfg.bump_at_phase)) * (p_goal[0] - P_TCP_TRANSPORT_START[0])
    z_bottom = p_goal[2] + OBJECT_TOP_ABOVE_TCP_M - 2 * OBJECT_HALF[2]
    return x, z_bottom - 0.015 - radius, z_bottom + cfg.bump_overlap_m - radius, radius


def _pad_actuators_xml(cfg: BenchConfig) -> str:
    """The two pads' actuators: force actuators with a first-order lag, or position servos."""
    if cfg.gripper == "force":
        pad_act = (
            f'<general name="pad_l_act" joint="pad_l" dyntype="filter" dynprm="{cfg.force_lag_s}" '
            f'gainprm="1" ctrlrange="-20 100" ctrllimited="true"/>'
            f'<general name="pad_r_act" joint="pad_r" dyntype="filter" dynprm="{cfg.force_lag_s}" '
            f'gainprm="1" ctrlrange="-20 100" ctrllimited="true"/>'
        )
    else:
        k = cfg.compliant_stiffness_n_per_m
        kv = 2 * 0.7 * math.sqrt(k * 0.03)
        pad_act = (
            f'<position name="pad_l_act" joint="pad_l" kp="{k}" kv="{kv:.4f}" ctrlrange="0 0.035" ctrllimited="true"/>'
            f'<position name="pad_r_act" joint="pad_r" kp="{k}" kv="{kv:.4f}" ctrlrange="0 0.035" ctrllimited="true"/>'
        )
    return pad_act


def _object_xml(cfg: BenchConfig) -> str:
    """The held object: a free box with the tool's mass at the handover pose, and the
    receiver's grasp site on it."""
    mu = cfg.friction_mu
    ox, oy, oz = OBJECT_HALF
    obj_z = fk_tcp(Q_HANDOVER)[2] + OBJECT_TOP_ABOVE_TCP_M - oz
    return f"""
    <body name="object" pos="{fk_tcp(Q_HANDOVER)[0]} 0 {obj_z}">
      <freejoint name="object_free"/>
      <geom name="object_geom" type="box" size="{ox} {oy} {oz}" mass="{cfg.tool_mass_kg}"
            friction="{mu} 0.005 0.0001" condim="4" rgba="0.9 0.5 0.1 1"/>
      <site name="receiver_grasp" pos="{RECEIVER_GRASP_OBJ[0]} {RECEIVER_GRASP_OBJ[1]} {RECEIVER_GRASP_OBJ[2]}" size="0.005"/>
    </body>"""


def _bump_bar_xml(cfg: BenchConfig) -> str:
    """The bump scenario's obstacle, parked below the tool's path (empty otherwise)."""
    bar = ""
    if cfg.scenario == "bump":
        x, z_park, _, r = bump_geometry(cfg)
        bar = (
            f'<body name="obstacle" mocap="true" pos="{x} 0 {z_park}">'
            f'<geom name="bump_bar" type="capsule" fromto="0 -0.1 0 0 0.1 0" size="{r}" '
            f'solref="0.01 1" friction="0.4 0.005 0.0001" rgba="0.3 0.3 0.8 1"/></body>'
        )
    return bar


def _arm_xml(cfg: BenchConfig) -> str:
    """The arm's body tree: shoulder, elbow and wrist hinges, the gripper with its sensor
    sites and the two sliding pads."""
    a = cfg.arm
    mu = cfg.friction_mu
    px, py, pz = PAD_HALF
    open_face = 0.0425  # pad inner face from the centre line, fully open [m]
    pad_y = open_face + py
    tcp_z_local = 0.0
    return f"""<body name="upper_arm" pos="{SHOULDER_POS[0]} {SHOULDER_POS[1]} {SHOULDER_POS[2]}" gravcomp="1">
      <joint name="shoulder" type="hinge" axis="0 1 0" damping="0" frictionloss="{a.frictionloss_nm[0]}" armature="{a.armature[0]}"/>
      <geom type="capsule" fromto="0 0 0 0 0 {-UPPER_ARM_M}" size="0.03" mass="2.0" contype="0" conaffinity="0"/>
      <body name="forearm" pos="0 0 {-UPPER_ARM_M}" gravcomp="1">
        <joint name="elbow" type="hinge" axis="0 1 0" frictionloss="{a.frictionloss_nm[1]}" armature="{a.armature[1]}"/>
        <geom type="capsule" fromto="0 0 0 {FOREARM_M} 0 0" size="0.025" mass="1.2" contype="0" conaffinity="0"/>
        <body name="wrist" pos="{FOREARM_M} 0 0" gravcomp="1">
          <joint name="wrist" type="hinge" axis="0 1 0" frictionloss="{a.frictionloss_nm[2]}" armature="{a.armature[2]}"/>
          <geom type="cylinder" fromto="0 0 0 0.04 0 0" size="0.02" mass="0.2" contype="0" conaffinity="0"/>
          <body name="gripper" pos="0.04 0 0" gravcomp="1">
            <site name="wrist_ft" pos="0 0 0" size="0.005"/>
            <site name="imu" pos="0.03 0 0" size="0.005"/>
            <site name="tcp" pos="{WRIST_TO_TCP_M - 0.04} 0 {tcp_z_local}" size="0.004"/>
            <geom name="palm" type="box" pos="0.03 0 0" size="0.03 0.05 0.02" mass="0.4" contype="0" conaffinity="0"/>
            <body name="pad_l" pos="{WRIST_TO_TCP_M - 0.04} {pad_y} 0" gravcomp="1">
              <joint name="pad_l" type="slide" axis="0 -1 0" range="0 0.035" damping="2"/>
              <geom name="pad_l_geom" type="box" size="{px} {py} {pz}" mass="0.03" friction="{mu} 0.005 0.0001" condim="4" rgba="0.2 0.2 0.2 1"/>
            </body>
            <body name="pad_r" pos="{WRIST_TO_TCP_M - 0.04} {-pad_y} 0" gravcomp="1">
              <joint name="pad_r" type="slide" axis="0 1 0" range="0 0.035" damping="2"/>
              <geom name="pad_r_geom" type="box" size="{px} {py} {pz}" mass="0.03" friction="{mu} 0.005 0.0001" condim="4" rgba="0.2 0.2 0.2 1"/>
            </body>
          </body>
        </body>
      </body>
    </body>"""


def build_bench_xml(cfg: BenchConfig, with_object: bool = True) -> str:
    """MJCF of the bench for ``cfg``."""
    a = cfg.arm
    pad_act = _pad_actuators_xml(cfg)
    obj = _object_xml(cfg) if with_object else ""
    bar = _bump_bar_xml(cfg)
    return f"""
<mujoco model="transfer_bench">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="{cfg.timestep_s}" integrator="implicitfast" cone="elliptic" impratio="10" gravity="0 0 {-G}"/>
  <default>
    <geom contype="1" conaffinity="1" solref="0.004 1" solimp="0.95 0.99 0.001"/>
  </default>
  <worldbody>
    <geom name="floor" type="plane" size="2 2 0.1" rgba="0.8 0.8 0.8 1"/>
    {bar}
    {_arm_xml(cfg)}
    {obj}
  </worldbody>
  <equality>
    {'<weld name="hold" body1="gripper" body2="object"/>' if with_object else ''}
  </equality>
  <actuator>
    <position name="shoulder_act" joint="shoulder" kp="{a.kp_nm_per_rad[0]}" kv="{a.kv_nms_per_rad[0]}"/>
    <position name="elbow_act" joint="elbow" kp="{a.kp_nm_per_rad[1]}" kv="{a.kv_nms_per_rad[1]}"/>
    <position name="wrist_act" joint="wrist" kp="{a.kp_nm_per_rad[2]}" kv="{a.kv_nms_per_rad[2]}"/>
    {pad_act}
  </actuator>
  <sensor>
    <force name="wrist_force" site="wrist_ft"/>
    <accelerometer name="imu_acc" site="imu"/>
  </sensor>
</mujoco>
"""

"""The receiver's articulated hand: the Shadow Dexterous Hand of ``gymnasium-robotics``,
rebuilt into the cell's MuJoCo spec at the person's size, as a right or a left hand.

Source: the Shadow Hand MJCF and meshes that ship in the ``gymnasium-robotics`` wheel
(``gymnasium_robotics/envs/assets/hand/``, MIT licence; optional extra ``person``). The
model is compiled once as published and rebuilt from the compiled arrays (all poses as
quaternions, meshes re-centred by the compiler), so scaling and mirroring are plain
arithmetic on positions, sizes, quaternions and joint axes:

- scale ``s = hand_length_m / SHADOW_HAND_LENGTH_M`` on every length, ``s**3`` on masses
  and ``s**5`` on inertias;
- a left hand is the right hand mirrored in the plane x = 0 of the Shadow palm frame
  (``M = diag(-1, 1, 1)``): positions ``M p``, rotations ``M R M`` (quaternion
  ``(w, x, -y, -z)``), hinge axes ``-M a`` (an axial vector), mesh vertices ``M v`` with
  their faces' winding reversed.

Deviations from the published model, each for the receiver's purpose: the forearm and the
two wrist joints are left out (the wrist follows the person's reaching arm through a soft
weld to a mocap body, ``WRIST_SOLREF``); the finger abduction joints (J3), the little
finger's metacarpal joint (LFJ4) and the thumb's hub joint (THJ2) are fixed at zero; the
tendons coupling J1 and J0 are replaced by one position actuator per joint, driven together
by the grasp synergy (:func:`synergy_targets`), each with the published force range
(``kp`` raised so that the force range, not the gain, limits the squeeze; the person scales
the range by its grip effort); the joints' damping and armature are lowered
(``FINGER_DAMPING``, ``FINGER_ARMATURE``) so that a light squeeze closes the hand; gravity is
compensated on the hand (the arm carries its own hand), so what the wrist weld carries
beyond the hand's inertia is what the hand's contacts carry.

Frames. ``root``: the Shadow palm body (``robot0:palm``): fingers along +z, the palm
facing -y, a right hand's thumb on +x. The person's palm frame ``palm``: origin at the
palm centre :data:`PALM_CENTRE_SHADOW_M` on the palm's skin, z out of the palm (the palm
normal, root -y), x from the wrist toward the finger tips (root +z), y = z × x (root -x):
toward the thumb for a left hand, away from it for a right hand.

Collision: the hand's geoms carry contype :data:`PERSON_BIT` and conaffinity 1, so they
touch the robot, the table and the tool (contype 1) but not each other or the person's
torso.
"""

from __future__ import annotations

import functools
import importlib.util
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]

#: Length of the published hand [m]: the wrist joint WRJ0 (the palm body's origin) to the
#: middle finger's tip site (0.099 + 0.045 + 0.025 + 0.026 m), as anthropometry measures
#: hand length (distal wrist crease to the middle finger's tip).
SHADOW_HAND_LENGTH_M = 0.195
#: The hand's extent along the palm's y axis from the palm centre, closed on a handle, at
#: the published size [m]: toward the thumb (its tip over the index finger) and toward the
#: little finger (its outer side).
HAND_EXTENT_THUMB_SIDE_M = 0.065
HAND_EXTENT_LITTLE_SIDE_M = 0.060
#: Contact bit of the person's hand geoms (the scene uses 1 for robot, table and tool, 2
#: for the proxy hand).
PERSON_BIT = 4
#: Prefix of every element the hand adds to the spec.
PREFIX = "person/"
ROOT_BODY = PREFIX + "hand"
WRIST_MOCAP = PREFIX + "wrist_target"
WRIST_WELD = PREFIX + "arm"
#: The arm's compliance: the weld from the wrist target to the hand (time constant 30 ms,
#: critically damped) [s, -].
WRIST_SOLREF = (0.03, 1.0)
#: Palm centre in the published root frame [m]: on the palm's skin (the palm box's face at
#: y = -0.0111), across the knuckle line's middle (x between the index and ring fingers),
#: 0.062 m from the wrist (where a power grasp puts a handle: over the distal palm).
PALM_CENTRE_SHADOW_M = (0.011, -0.0111, 0.075)
#: Skin friction against a tool handle (sliding, torsional, rolling) [-, m, m]: dry skin on
#: wood or plastic ~0.6-1.0 (Derler & Gerhardt 2012, Tribol. Lett. 45: 1-27).
SKIN_FRICTION = (0.9, 0.005, 0.0001)
SKIN_RGBA = (0.87, 0.70, 0.58, 1.0)

FLEX_FINGERS = ("ff", "mf", "rf", "lf")
#: Joints kept (all others of the published hand are fixed at zero).
KEPT_JOINTS = tuple(f"{f.upper()}J{k}" for f in FLEX_FINGERS for k in (2, 1, 0)) + ("THJ4", "THJ3", "THJ1", "THJ0")
#: Each kept joint's target with the hand open and closed [rad] (the synergy moves all
#: between them in proportion). Fingers flex fully (contact stops them on a handle); the
#: thumb turns into opposition (THJ4), flexes toward the palm (THJ3) and curls over the
#: fingers (THJ1, THJ0).
SYNERGY_OPEN = {**{f"{f.upper()}J{k}": 0.0 for f in FLEX_FINGERS for k in (2, 1, 0)},
                "THJ4": 0.0, "THJ3": 0.0, "THJ1": 0.0, "THJ0": 0.0}
SYNERGY_CLOSED = {**{f"{f.upper()}J{k}": v for f in FLEX_FINGERS for k, v in ((2, 1.5), (1, 1.5), (0, 1.2))},
                  "THJ4": 1.0, "THJ3": 1.2, "THJ1": 0.35, "THJ0": -0.6}
#: Position gain of the finger actuators at the published size [N m / rad]; their force
#: range is the published one, scaled by s**3 (muscle force ~ cross-section s**2, lever s).
ACTUATOR_KP = 3.0
#: Joint damping of the fingers [N m s / rad] at the published size (scaled by s**3):
#: chosen, not measured, so that a light squeeze (``behaviour.CLOSE_EFFORT``) still closes
#: the hand within its closing time; the published servo's 0.1 would keep it open.
FINGER_DAMPING = 0.002
#: Reflected inertia added to each finger joint [kg m^2] at the published size (scaled by
#: s**5): a fifth of the published servo's, so a light squeeze still closes the hand within
#: the closing time, but enough for the 2 ms step to stay stable.
FINGER_ARMATURE = 0.0002


@dataclass(frozen=True)
class HandSpec:
    """What :func:`add_hand` added: names in the spec, the scale and the side.

    Attributes:
        side: "right" or "left". scale: s [-]. hand_length_m: [m].
        bodies: the hand's body names; collision_geoms: its collision geom names;
        actuators: actuator names in ``KEPT_JOINTS`` order; tip_sites: finger tip sites
        (thumb, index, middle, ring, little).
        T_root_palm: the person's palm frame in the root body's frame (4, 4) [m].
    """

    side: str
    scale: float
    hand_length_m: float
    bodies: tuple[str, ...]
    collision_geoms: tuple[str, ...]
    actuators: tuple[str, ...]
    tip_sites: tuple[str, ...]
    T_root_palm: Array


def shadow_assets_dir() -> Path:
    """The folder of the published hand's assets (``envs/assets``) in the installed
    ``gymnasium-robotics``; found without importing it (that would import gymnasium)."""
    spec = importlib.util.find_spec("gymnasium_robotics")
    if spec is None or spec.origin is None:
        raise ImportError("the physical receiver hand needs the Shadow Hand model of gymnasium-robotics: "
                          "pip install 'robot-handover[person]' (gymnasium-robotics==1.4.2)")
    d = Path(spec.origin).parent / "envs" / "assets"
    if not (d / "hand" / "robot.xml").is_file():
        raise FileNotFoundError(f"{d / 'hand' / 'robot.xml'} is missing from the installed gymnasium-robotics")
    return d


@functools.lru_cache(maxsize=1)
def shadow_model() -> mujoco.MjModel:
    """The published Shadow Hand, compiled as it ships (cached)."""
    d = shadow_assets_dir()
    h = d / "hand"
    xml = (f'<mujoco><compiler angle="radian" meshdir="{d / "stls" / "hand"}"/>'
           f'<include file="{h / "shared.xml"}"/><asset><include file="{h / "shared_asset.xml"}"/></asset>'
           f'<worldbody><include file="{h / "robot.xml"}"/></worldbody></mujoco>')
    return mujoco.MjModel.from_xml_string(xml)


def _mirror_quat(q: Array, left: bool) -> list[float]:
    q = np.asarray(q, float)
    return (np.array([q[0], q[1], -q[2], -q[3]]) if left else q).tolist()


def _mirror_vec(v: Array, left: bool, s: float) -> list[float]:
    v = np.asarray(v, float) * s
    return (v * np.array([-1.0, 1.0, 1.0]) if left else v).tolist()


def palm_frame_in_root(side: str, scale: float) -> Array:
    """T_root_palm (4, 4): the person's palm frame in the hand's root body [m]."""
    T = np.eye(4)
    T[:3, :3] = np.column_stack([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])
    T[:3, 3] = _mirror_vec(PALM_CENTRE_SHADOW_M, side == "left", scale)
    return T


def add_hand(spec: mujoco.MjSpec, side: str, hand_length_m: float, pos_world: Array) -> HandSpec:
    """Add the person's hand to ``spec``: a free root body (the palm) at ``pos_world`` (3,)
    [m], welded softly to a mocap wrist target, its fingers with synergy actuators.

    Args:
        side: "right" or "left". hand_length_m: wrist crease to middle finger tip [m] (> 0).
    """
    if side not in ("right", "left"):
        raise ValueError(f"hand side must be 'right' or 'left', got {side!r}")
    if not np.isfinite(hand_length_m) or hand_length_m <= 0:
        raise ValueError(f"hand length must be a positive length [m], got {hand_length_m!r}")
    src = shadow_model()
    s = float(hand_length_m) / SHADOW_HAND_LENGTH_M
    left = side == "left"
    palm_id = src.body("robot0:palm").id
    target = spec.worldbody.add_body(name=WRIST_MOCAP, mocap=True, pos=list(map(float, pos_world)))
    root = spec.worldbody.add_body(name=ROOT_BODY, pos=list(map(float, pos_world)))
    root.add_freejoint(name=PREFIX + "free")
    made = {palm_id: root}
    bodies, geoms, acts, tips = [ROOT_BODY], [], [], []
    mesh_made: dict[int, str] = {}
    for b in range(palm_id, src.nbody):
        if b != palm_id and int(src.body_parentid[b]) not in made:
            continue
        short = src.body(b).name.removeprefix("robot0:")
        if b == palm_id:
            body = root
        else:
            body = made[int(src.body_parentid[b])].add_body(
                name=PREFIX + short, pos=_mirror_vec(src.body_pos[b], left, s), quat=_mirror_quat(src.body_quat[b], left))
            bodies.append(PREFIX + short)
        made[b] = body
        body.gravcomp = 1.0
        body.explicitinertial = True
        body.mass = float(src.body_mass[b]) * s ** 3
        body.ipos = _mirror_vec(src.body_ipos[b], left, s)
        body.iquat = _mirror_quat(src.body_iquat[b], left)
        body.inertia = (np.asarray(src.body_inertia[b], float) * s ** 5).tolist()
        _add_joints(src, b, body, left, acts, spec, s)
        for g in np.where(src.geom_bodyid == b)[0]:
            name = _add_geom(src, int(g), body, left, s, spec, mesh_made)
            if name is not None:
                geoms.append(name)
        for site in np.where(src.site_bodyid == b)[0]:
            n = src.site(int(site)).name.removeprefix("robot0:")
            if n.startswith("S_") and n.endswith("tip"):
                body.add_site(name=PREFIX + n, pos=_mirror_vec(src.site_pos[site], left, s), size=[0.004 * s] * 3, group=4)
                tips.append(PREFIX + n)
    weld = spec.add_equality(name=WRIST_WELD, type=mujoco.mjtEq.mjEQ_WELD, objtype=mujoco.mjtObj.mjOBJ_BODY,
                             name1=WRIST_MOCAP, name2=ROOT_BODY)
    weld.data = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0])
    weld.solref = list(WRIST_SOLREF)
    order = {n: i for i, n in enumerate(("thtip", "fftip", "mftip", "rftip", "lftip"))}
    tips.sort(key=lambda n: order[n.removeprefix(PREFIX + "S_")])
    acts.sort(key=lambda n: KEPT_JOINTS.index(n.removeprefix(PREFIX + "A_")))
    return HandSpec(side, s, float(hand_length_m), tuple(bodies), tuple(geoms), tuple(acts), tuple(tips),
                    palm_frame_in_root(side, s))


def _add_joints(src: mujoco.MjModel, b: int, body, left: bool, acts: list[str], spec: mujoco.MjSpec, s: float) -> None:
    for j in np.where(src.jnt_bodyid == b)[0]:
        short = src.joint(int(j)).name.removeprefix("robot0:")
        if short not in KEPT_JOINTS:
            continue
        a = np.asarray(src.jnt_axis[j], float)
        axis = (np.array([a[0], -a[1], -a[2]]) if left else a).tolist()
        dof = int(src.jnt_dofadr[j])
        # The spec's compiler reads joint ranges in its angle unit (degrees unless set).
        rng = np.degrees(src.jnt_range[j]) if spec.compiler.degree else src.jnt_range[j]
        body.add_joint(name=PREFIX + short, type=mujoco.mjtJoint.mjJNT_HINGE, axis=axis,
                       pos=_mirror_vec(src.jnt_pos[j], left, s), range=np.asarray(rng, float).tolist(),
                       damping=FINGER_DAMPING * s ** 3, armature=FINGER_ARMATURE * s ** 5)
        # The published force range of this joint's actuator (for J1 and J0 the coupled
        # tendon's actuator A_xxJ1).
        a_src = _source_actuator(src, short)
        f = float(src.actuator_forcerange[a_src, 1]) * s ** 3
        act = spec.add_actuator(name=PREFIX + "A_" + short, target=PREFIX + short,
                                trntype=mujoco.mjtTrn.mjTRN_JOINT)
        act.set_to_position(kp=ACTUATOR_KP * s ** 3)
        act.ctrlrange = src.jnt_range[j].tolist()
        act.forcerange = [-f, f]
        act.forcelimited = True
        acts.append(PREFIX + "A_" + short)


def _source_actuator(src: mujoco.MjModel, joint_short: str) -> int:
    name = "robot0:A_" + (joint_short[:-1] + "1" if joint_short.endswith("J0") and not joint_short.startswith("TH") else joint_short)
    return src.actuator(name).id


def _add_geom(src: mujoco.MjModel, g: int, body, left: bool, s: float, spec: mujoco.MjSpec,
              mesh_made: dict[int, str]) -> str | None:
    """Copy geom ``g``: collision geoms (published contype 1) collide with the cell, mesh
    geoms are visual only; the published tiny marker boxes are dropped. Returns the name of
    a collision geom, else None."""
    name = src.geom(g).name.removeprefix("robot0:")
    kind = int(src.geom_type[g])
    pos, quat = _mirror_vec(src.geom_pos[g], left, s), _mirror_quat(src.geom_quat[g], left)
    if name.startswith("C_") and kind != mujoco.mjtGeom.mjGEOM_MESH:
        body.add_geom(name=PREFIX + name, type=kind, size=(np.asarray(src.geom_size[g], float) * s).tolist(),
                      pos=pos, quat=quat, contype=PERSON_BIT, conaffinity=1, condim=4,
                      friction=list(SKIN_FRICTION), rgba=list(SKIN_RGBA[:3]) + [0.0], group=3, density=0.0)
        return PREFIX + name
    if kind == mujoco.mjtGeom.mjGEOM_MESH and name.startswith("V_"):
        k = int(src.geom_dataid[g])
        if k not in mesh_made:
            V = np.asarray(src.mesh_vert[src.mesh_vertadr[k]:src.mesh_vertadr[k] + src.mesh_vertnum[k]], float) * s
            F = np.asarray(src.mesh_face[src.mesh_faceadr[k]:src.mesh_faceadr[k] + src.mesh_facenum[k]], int)
            if left:
                V, F = V * np.array([-1.0, 1.0, 1.0]), F[:, ::-1]
            mesh_made[k] = f"{PREFIX}mesh_{src.mesh(k).name.removeprefix('robot0:')}"
            spec.add_mesh(name=mesh_made[k], uservert=V.ravel().tolist(), userface=F.ravel().tolist())
        body.add_geom(name=PREFIX + name, type=mujoco.mjtGeom.mjGEOM_MESH, meshname=mesh_made[k], pos=pos, quat=quat,
                      contype=0, conaffinity=0, group=1, rgba=list(SKIN_RGBA), density=0.0)
    return None


#: Share of the closure over which each joint moves: (start, end) in [0, 1] of the one
#: synergy command. The knuckles (J2) and the thumb's opposition lead, the middle and
#: distal joints follow, so a finger wraps a handle rather than pushing it with its tip.
SYNERGY_PHASE = {**{f"{f.upper()}J{k}": ph for f in FLEX_FINGERS for k, ph in ((2, (0.0, 0.6)), (1, (0.3, 1.0)), (0, (0.3, 1.0)))},
                 "THJ4": (0.5, 0.8), "THJ3": (0.6, 1.0), "THJ1": (0.7, 1.0), "THJ0": (0.7, 1.0)}


def synergy_targets(closure: float) -> Array:
    """Actuator targets (len(KEPT_JOINTS),) [rad] for a grasp closure in [0, 1] (0 open,
    1 closed): every joint from its open to its closed target over its share of the
    closure (``SYNERGY_PHASE``), linearly."""
    return np.array(_synergy_targets(float(closure)))


@functools.lru_cache(maxsize=64)
def _synergy_targets(closure: float) -> tuple[float, ...]:
    """:func:`synergy_targets` as a tuple, kept per closure value (the closure holds its
    value, or moves in steps, over many ticks). Scalar min/max for np.clip: the same values."""
    c = float(min(max(closure, 0.0), 1.0))
    out = []
    for j in KEPT_JOINTS:
        a, b = SYNERGY_PHASE[j]
        u = float(min(max((c - a) / (b - a), 0.0), 1.0))
        out.append(SYNERGY_OPEN[j] + u * (SYNERGY_CLOSED[j] - SYNERGY_OPEN[j]))
    return tuple(out)

"""Tool fixtures: the tool as a free body of convex collision parts (the handover cell), or as
a mocap body of visual meshes (perception scenes)."""

from __future__ import annotations

from dataclasses import dataclass, field

import mujoco
import numpy as np
import trimesh

from robot_handover.tools.model import ToolModel

#: Thinnest collision shape of a tool part [m]: a flatter part (coplanar vertices, whose
#: hull MuJoCo cannot compute) collides as a box this thick around it.
MIN_PART_THICKNESS_M = 0.001
#: Geom group of collision shapes that the cameras do not see (MuJoCo renders groups 0-2 by
#: default; the robot's collision geoms are in this group too).
COLLISION_ONLY_GROUP = 3
#: Colour of a part by role when the tool names none (perception scenes).
ROLE_RGBA: dict[str, tuple[float, float, float, float]] = {
    "handle": (0.80, 0.15, 0.12, 1.0),
    "functional": (0.70, 0.72, 0.75, 1.0),
    "other": (0.25, 0.35, 0.70, 1.0),
}


def collision_hull(mesh: trimesh.Trimesh) -> trimesh.Trimesh:
    """The convex collision shape of one tool part: its convex hull, or, when the part is
    flat or degenerate (hull thinner than :data:`MIN_PART_THICKNESS_M`, or none), its
    minimum-volume box grown to that thickness (so a cut face or a sheet builds)."""
    from robot_handover.geometry.bbox import min_volume_obb

    try:
        hull = mesh.convex_hull
        # A slab of thickness t has volume ~ t x area / 2: the hull's mean thickness.
        if len(hull.faces) >= 4 and hull.area > 0 and 2.0 * hull.volume / hull.area >= 0.5 * MIN_PART_THICKNESS_M:
            return hull
    except Exception:  # qhull on a degenerate point set: the box below
        pass
    box = min_volume_obb(np.asarray(mesh.vertices, float))
    ext = np.maximum(np.asarray(box.extents_m, float), MIN_PART_THICKNESS_M)
    return trimesh.creation.box(extents=ext, transform=box.T_world_box)


#: Separates a part's name from its piece number in the names of a decomposed part's geoms
#: and meshes (``tool/frame``, ``tool/frame~1``, ...).
PIECE_MARK = "~"


def part_of_geom(geom_name: str) -> str:
    """The part's geom name of one of its collision pieces' geoms (``tool/frame~2`` ->
    ``tool/frame``)."""
    return geom_name.split(PIECE_MARK, 1)[0]


def _collision_pieces(tool: ToolModel, part, decompose: bool) -> tuple[trimesh.Trimesh, ...]:
    """The convex meshes that collide for ``part``: the part as one hull, or, with
    ``decompose`` and a part far from convex (a hacksaw's C-frame, whose hull is a solid
    slab the fingers stand on), its approximate convex decomposition
    (:func:`robot_handover.tools.collision.convex_pieces`, CoACD, cached on disk)."""
    if not decompose or part.mesh.is_convex:
        return (part.mesh,)
    from robot_handover.tools.collision import convex_pieces

    return convex_pieces(part, within=tool.mesh())


def _add_mesh(spec: mujoco.MjSpec, name: str, mesh: trimesh.Trimesh, shell: bool) -> None:
    """A mesh asset from ``mesh``'s vertices (N, 3) [m] and faces (M, 3); shell inertia if asked."""
    kw = {"inertia": mujoco.mjtMeshInertia.mjMESH_INERTIA_SHELL} if shell else {}
    spec.add_mesh(name=name, uservert=np.asarray(mesh.vertices, float).ravel().tolist(),
                  userface=np.asarray(mesh.faces, int).ravel().tolist(), **kw)


def _part_is_convex(mesh: trimesh.Trimesh) -> bool:
    """True when a part's collision hull is its own surface (a convex, watertight part), so
    the hull is what a camera sees."""
    try:
        return bool(mesh.is_watertight and mesh.is_convex)
    except Exception:  # a degenerate mesh: rendered as it is, beside its collision box
        return False


def _add_visual_part(spec: mujoco.MjSpec, body: mujoco.MjsBody, mesh: trimesh.Trimesh, mesh_name: str,
                     geom_name: str, rgba) -> None:
    """A non-colliding geom with the part's own surface, so that the camera sees the tool's
    shape rather than its convex collision hull (a non-convex scanned part's hull is up to
    2.4x its volume: the Workshop hammer's head). Shell inertia: a scan need not be closed;
    the body's inertia is given explicitly anyway."""
    _add_mesh(spec, mesh_name, mesh, shell=True)
    body.add_geom(name=geom_name, type=mujoco.mjtGeom.mjGEOM_MESH, meshname=mesh_name, rgba=list(rgba),
                  contype=0, conaffinity=0, density=0.0, group=0)


@dataclass(frozen=True)
class ToolBodyParams:
    """The tool as a free rigid body with the tool model's mass and inertia.

    Attributes:
        p_world_m: initial position of the body (3,) [m] (the scene sets its pose at reset).
        friction: sliding, torsional, rolling friction of the collision parts.
        condim: contact dimensionality of the parts; contype, conaffinity: their collision bits.
        name, joint_name, site_name: the body, its free joint and the site at its origin.
        decompose: a part far from convex collides as its convex decomposition, not its hull.
    Bodies, geoms and meshes: ``<name>``; per part i ``<name>/<part>`` on mesh
    ``tool_part<i>_<part>`` (a decomposed part's further pieces ``<name>/<part>~<k>``) and,
    for a non-convex part, ``tool_visual/<part>``.
    """

    p_world_m: tuple[float, float, float]
    friction: tuple[float, float, float] = (1.0, 0.02, 0.0001)
    condim: int = 4
    contype: int = 1
    conaffinity: int = 1
    name: str = "tool"
    joint_name: str = "tool_free"
    site_name: str = "tool_origin"
    decompose: bool = True


def add_tool_body(spec: mujoco.MjSpec, tool: ToolModel, params: ToolBodyParams) -> mujoco.MjsBody:
    """Add ``tool`` as a free body: convex collision geoms per part (its hull, or its convex
    pieces when it is far from convex; shown unless the part is not convex, when its own
    surface is shown beside them without colliding)."""
    body = spec.worldbody.add_body(name=params.name, pos=list(params.p_world_m))
    body.add_freejoint(name=params.joint_name)
    body.explicitinertial = True
    body.mass = float(tool.mass_kg)
    body.ipos = np.asarray(tool.com_tool_m, float).tolist()
    I = np.asarray(tool.inertia_com_kgm2, float)
    body.fullinertia = [I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2]]
    for i, part in enumerate(tool.parts):
        rgba = tool.rgba.get(part.name, (0.8, 0.2, 0.2, 1.0) if part.hazardous else (0.55, 0.45, 0.35, 1.0))
        shown = _part_is_convex(part.mesh)
        for k, piece in enumerate(_collision_pieces(tool, part, params.decompose)):
            mesh_name = f"tool_part{i}_{part.name}" + (f"{PIECE_MARK}{k}" if k else "")
            _add_mesh(spec, mesh_name, collision_hull(piece), shell=False)
            body.add_geom(name=f"{params.name}/{part.name}" + (f"{PIECE_MARK}{k}" if k else ""),
                          type=mujoco.mjtGeom.mjGEOM_MESH, meshname=mesh_name,
                          rgba=list(rgba), friction=list(params.friction), condim=params.condim,
                          contype=params.contype, conaffinity=params.conaffinity,
                          density=0.0, group=0 if shown else COLLISION_ONLY_GROUP)
        if not shown:
            _add_visual_part(spec, body, part.mesh, f"tool_part{i}_{part.name}_visual", f"tool_visual/{part.name}", rgba)
    body.add_site(name=params.site_name, size=[0.004] * 3, group=4)
    return body


@dataclass(frozen=True)
class ToolMocapParams:
    """The tool as a mocap body of visual meshes (posed by the scene, never colliding).

    Attributes:
        name: body name; part k: mesh ``tool_part<k>``, geom ``tool_geom<k>``.
        role_rgba: colour by part role where the tool names none.
        p_world_m: position (3,) [m] of the body in the model (the scene poses it at run time).
    """

    name: str = "tool"
    role_rgba: dict[str, tuple[float, float, float, float]] = field(default_factory=lambda: dict(ROLE_RGBA))
    p_world_m: tuple[float, float, float] = (0.0, 0.0, 0.0)


def add_tool_mocap(spec: mujoco.MjSpec, tool: ToolModel, params: ToolMocapParams = ToolMocapParams()) -> mujoco.MjsBody:
    """Add ``tool`` as a mocap body, one shell-inertia mesh geom per part."""
    body = spec.worldbody.add_body(name=params.name, mocap=True, pos=list(params.p_world_m))
    for k, part in enumerate(tool.parts):
        mname = f"tool_part{k}"
        _add_mesh(spec, mname, part.mesh, shell=True)
        rgba = tool.rgba.get(part.name, params.role_rgba.get(part.role, params.role_rgba["other"]))
        body.add_geom(name=f"tool_geom{k}", type=mujoco.mjtGeom.mjGEOM_MESH, meshname=mname, rgba=list(rgba),
                      contype=0, conaffinity=0)
    return body

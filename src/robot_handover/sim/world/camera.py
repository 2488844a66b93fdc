"""Camera fixture: a named MuJoCo camera placed by a look-at target or an explicit orientation.

MuJoCo cameras look along their own -z axis with y up in the image. :func:`look_at_R_world_cam`
(:func:`look_at_axes`) is the one look-at construction of the project: the camera's x axis is
horizontal, y completes the right-handed frame, so world "up" stays up in the image.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
from numpy.typing import ArrayLike, NDArray

from robot_handover.geometry.transforms import R_to_quat

Array = NDArray[np.float64]

#: The camera's x axis when it looks straight up or down (its default: world +x).
X_IF_VERTICAL = (1.0, 0.0, 0.0)


def look_at_axes(p_world_eye: ArrayLike, p_world_target: ArrayLike,
                 x_if_vertical: tuple[float, float, float] = X_IF_VERTICAL) -> tuple[Array, Array]:
    """The viewing direction and the horizontal image axis of a camera at ``p_world_eye`` (3,)
    [m] looking at ``p_world_target`` (3,) [m]: (forward (3,), x (3,)), unit vectors in the world.

    x is world up x backward (horizontal, to the right in the image), or ``x_if_vertical`` when
    the view is vertical. A MuJoCo camera frame is (x, -forward x x, -forward)
    (:func:`look_at_R_world_cam`); an OpenCV one (x, forward x x, forward).
    """
    fwd = np.asarray(p_world_target, float) - np.asarray(p_world_eye, float)
    fwd /= np.linalg.norm(fwd)
    x = np.cross(np.array([0.0, 0.0, 1.0]), -fwd)
    if np.linalg.norm(x) < 1e-6:
        x = np.array(x_if_vertical, float)
    x /= np.linalg.norm(x)
    return fwd, x


def look_at_R_world_cam(p_world_eye: ArrayLike, p_world_target: ArrayLike,
                        x_if_vertical: tuple[float, float, float] = X_IF_VERTICAL) -> Array:
    """Orientation (3, 3) of a MuJoCo camera (looks along -z, y up) at ``p_world_eye`` (3,) [m]
    whose optical axis passes through ``p_world_target`` (3,) [m] (see :func:`look_at_axes`)."""
    fwd, x = look_at_axes(p_world_eye, p_world_target, x_if_vertical)
    z = -fwd
    return np.column_stack([x, np.cross(z, x), z])


def look_at_quat(p_world_eye: ArrayLike, p_world_target: ArrayLike,
                 x_if_vertical: tuple[float, float, float] = X_IF_VERTICAL) -> list[float]:
    """MuJoCo camera quaternion (w, x, y, z) of :func:`look_at_R_world_cam`."""
    return R_to_quat(look_at_R_world_cam(p_world_eye, p_world_target, x_if_vertical)).tolist()


@dataclass(frozen=True)
class CameraParams:
    """A camera in the world.

    Attributes:
        name: camera name.
        p_world_m: position (3,) [m].
        p_world_target_m: the point (3,) [m] it looks at; or None with ``quat_world_cam`` given.
        quat_world_cam: explicit orientation (w, x, y, z) of the MuJoCo camera frame; used when
            there is no target.
        fovy_deg: vertical field of view [deg] (MuJoCo's default 45).
    """

    name: str
    p_world_m: tuple[float, float, float]
    p_world_target_m: tuple[float, float, float] | None = None
    quat_world_cam: tuple[float, float, float, float] | None = None
    fovy_deg: float = 45.0


def add_camera(spec: mujoco.MjSpec, params: CameraParams) -> mujoco.MjsCamera:
    """Add the camera ``params.name`` to the world body of ``spec``; returns it."""
    pos = np.asarray(params.p_world_m, float)
    if params.p_world_target_m is not None:
        quat = look_at_quat(pos, np.asarray(params.p_world_target_m, float))
    elif params.quat_world_cam is not None:
        quat = [float(q) for q in params.quat_world_cam]
    else:
        raise ValueError(f"camera {params.name!r} needs a target or an orientation")
    return spec.worldbody.add_camera(name=params.name, pos=pos.tolist(), quat=quat, fovy=params.fovy_deg)

"""What the robot sees of a tool-use task in one RGB-D frame (paper 004 §III-C).

The paper's pipeline, on the robot's camera over the table:

* the table top is the dominant plane (RANSAC) and "points above the plane were likely to
  belong to objects": clustering them gives the candidate regions, "assuming no object
  occlusion" (:func:`~robot_handover.perception.segmentation.segment_objects`, after the
  robot's own arm and base are removed by :class:`~robot_handover.perception.self_filter.RobotSelfFilter`);
* "the object was localized by computing the centroid of a neighboring cluster of points
  about the highest point of the object above the table top": the cluster of the object's
  colour, and the centroid of its points within ``object_top_band_m`` of its highest point
  (the top face, seen from above) gives the object's centre in the plane;
* "the goal was localized as the centroid of a black circular cluster of neighboring points
  on the table surface": dark pixels on the plane, clustered, the one of the goal disc's size;
* Task B's two boxes are the clusters of their colour; the channel's width is the gap
  between their inner faces and its mouth their near faces;
* every other cluster is a candidate object, handed to planning as an
  :class:`~robot_handover.planning.tool_use.clouds.ObjectCloud` (its name ``cluster<k>``
  says nothing of what it is).

What the robot is told, not shown: the object's colour and size (the task names the
object), the boxes' colour and the goal disc's size. Colours are compared as
chromaticity (r, g, b) / (r + g + b), which the light's intensity and the shadows change
little. A view that finds no table, no object or no goal is refused with the reason.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import ConvexHull, QhullError, cKDTree

from robot_handover.perception.cloud import CloudConfig, pixels_to_cloud, valid_depth_mask
from robot_handover.perception.results import PointCloud
from robot_handover.perception.segmentation import SegmentationConfig, chromaticity, cluster_points, segment_objects
from robot_handover.perception.self_filter import RobotSelfFilter
from robot_handover.planning.tool_use.clouds import ObjectCloud
from robot_handover.signals import RGBDFrame

Array = NDArray[np.float64]


def _default_cloud() -> CloudConfig:
    return CloudConfig(workspace_lo_world=(-1.3, -1.3, -0.05), workspace_hi_world=(2.0, 1.3, 0.45), max_depth_m=3.0)


def _default_segmentation() -> SegmentationConfig:
    # 12 mm above the plane: 3 sigma of the depth noise 1.5 m away (the bodies are 30 mm
    # high); no image-adjacency merge here (a tool's handle post, seen from above, is its
    # own cluster and is joined to its body by the footprint rule of :func:`_join_posts`).
    return SegmentationConfig(min_height_m=0.012, max_height_m=0.30, plane_distance_m=0.008, min_cluster_points=40,
                              merge_occluded_px=0, background_chroma=0.0)


@dataclass(frozen=True)
class SceneViewConfig:
    """How a frame of the tool-use cell becomes the task's view.

    Attributes:
        cloud: the workspace crop of the camera's cloud (world frame).
        segmentation: table plane and clustering.
        self_filter_margin_m: growth of the robot's hulls in the self-filter [m].
        object_chroma: the object's chromaticity as this camera sees it under the cell's
            lamp with the arm out of the view (the yellow cylinder; a colour sample taken
            once: the lamp's white light and the ambient light wash out the paint's
            (0.51, 0.43, 0.05)).
        wall_chroma: Task B's boxes' chromaticity, seen the same way (orange cardboard;
            in the arm's shadow they read (0.43, 0.39, 0.18), nearly the object's colour:
            the view is taken with the arm folded away).
        colour_tol: largest chromaticity L1 distance of a point of that colour (the object
            and the boxes differ by 0.19).
        colour_fraction: a cluster is of a colour when this share of its points is.
        object_top_band_m: the object's top: its points within this of its highest [m].
        rim_erosion_m: how far inside the circle the top face's rim reads on its side away
            from the camera [m], where it meets the table behind it in a depth edge (the
            sensor drops a pixel either side of the edge and the lateral noise blurs it:
            about two pixels, 2 x 2.4 mm). Measured on study seed 0's views (20 trials): 4.5 mm
            leaves no mean offset toward or away from the camera (2 mm all round had left
            2.4 mm toward it).
        rim_inside_m: rim points farther than this inside the fitted circle are another
            object's occlusion edge, not the rim [m].
        goal_max_rgb: a goal pixel is darker than this in every channel.
        goal_max_height_m: a goal point lies within this of the table plane [m].
        goal_diameter_m: (min, max) extent of the goal disc's cluster [m].
        post_rise_m: a cluster whose median height is this much above another's top lies
            above it [m] (a post's top is 10 cm over its body; some points of its sides
            are seen down to the body).
        post_join_m: a cluster that lies above another and whose centre, in the
            table plane, is within this of that one's points is the same object's upright
            part [m] (the body under a post and in the post's shadow is hidden from the
            camera: 13 cm high, 15-30° off the optical axis, that is 3.5-7.5 cm).
        min_candidate_points: a candidate cluster has at least this many points.
    """

    cloud: CloudConfig = field(default_factory=_default_cloud)
    segmentation: SegmentationConfig = field(default_factory=_default_segmentation)
    self_filter_margin_m: float = 0.02
    object_chroma: tuple[float, float, float] = (0.475, 0.457, 0.068)
    wall_chroma: tuple[float, float, float] = (0.476, 0.360, 0.164)
    colour_tol: float = 0.08
    colour_fraction: float = 0.5
    object_top_band_m: float = 0.006
    rim_erosion_m: float = 0.0045
    rim_inside_m: float = 0.004
    goal_max_rgb: int = 80
    goal_max_height_m: float = 0.01
    goal_diameter_m: tuple[float, float] = (0.03, 0.08)
    post_rise_m: float = 0.02
    post_join_m: float = 0.08
    min_candidate_points: int = 150


@dataclass(frozen=True, eq=False)
class ChannelView:
    """Task B's boxes as seen: ``mouth_x_m`` their near faces, ``width_m`` the gap [m]."""

    mouth_x_m: float
    center_y_m: float
    width_m: float


@dataclass(frozen=True, eq=False)
class TaskView:
    """The task as the robot sees it.

    Attributes:
        ok: the table, the object and the goal were found.
        reason: why not, when not ok.
        z_table: the table plane's height in the world [m].
        p_world_object: the object's centre (3,) [m] (its size is known: the centre sits
            half its height above the table).
        p_goal_xy: the goal (2,) [m].
        candidates: the candidate objects' clouds, ordered by their centroid's bearing.
        channel: Task B's boxes, when two were seen.
        timings: seconds spent on "segmentation" and "interpretation".
    """

    ok: bool
    reason: str = ""
    z_table: float = float("nan")
    p_world_object: Array = field(default_factory=lambda: np.full(3, np.nan))
    p_goal_xy: Array = field(default_factory=lambda: np.full(2, np.nan))
    candidates: tuple[ObjectCloud, ...] = ()
    channel: ChannelView | None = None
    timings: dict = field(default_factory=dict)


def _of_colour(colors: NDArray, ref: tuple[float, float, float], config: SceneViewConfig) -> bool:
    d = np.abs(chromaticity(colors) - np.asarray(ref, float)).sum(axis=1)
    return bool(np.mean(d <= config.colour_tol) >= config.colour_fraction)


def _join_posts(clouds: list[PointCloud], config: SceneViewConfig) -> list[PointCloud]:
    """Join each cluster lying above another's footprint to it (a handle post seen from
    above shows little of its sides: its top is a cluster of its own, 10 cm over its body)."""
    out = list(clouds)
    merged = True
    while merged:
        merged = False
        for a in range(len(out)):
            for b in range(len(out)):
                if a == b:
                    continue
                A, B = out[a].points_world, out[b].points_world
                if np.median(A[:, 2]) <= B[:, 2].max() + config.post_rise_m:
                    continue
                d, _ = cKDTree(B[:, :2]).query(A[:, :2].mean(axis=0), k=1)
                if d <= config.post_join_m:
                    out[b] = PointCloud(np.vstack([B, A]), np.vstack([out[b].pixels, out[a].pixels]),
                                        np.vstack([out[b].colors, out[a].colors]))
                    del out[a]
                    merged = True
                    break
            if merged:
                break
    return out


def _goal(frame: RGBDFrame, plane: Array, config: SceneViewConfig) -> Array | None:
    """The goal disc's centre (2,) [m]: the dark cluster on the plane of the disc's size."""
    depth = np.asarray(frame.depth, np.float32)
    dark = np.all(np.asarray(frame.rgb) < config.goal_max_rgb, axis=2) & valid_depth_mask(depth, config.cloud)
    v, u = np.nonzero(dark)
    if len(v) == 0:
        return None
    pc = pixels_to_cloud(frame, v, u)
    h = pc.points_world @ plane[:3] + plane[3]
    pts = pc.points_world[np.abs(h) <= config.goal_max_height_m]
    if len(pts) == 0:
        return None
    lab = cluster_points(pts, config.segmentation)
    best = None
    for k in np.unique(lab[lab >= 0]):
        P = pts[lab == k]
        ext = float(np.max(P[:, :2].max(axis=0) - P[:, :2].min(axis=0)))
        if config.goal_diameter_m[0] <= ext <= config.goal_diameter_m[1] and (best is None or len(P) > len(best)):
            best = P
    return None if best is None else best[:, :2].mean(axis=0)


def _channel(walls: list[PointCloud], frame: RGBDFrame, plane: Array, config: SceneViewConfig) -> ChannelView | None:
    """Task B's channel from its two boxes: the mouth at their near faces, the width as the
    mean of two estimates with opposite errors: the gap between the boxes' inner edges (the
    sensor drops pixels along a depth edge, which narrows each box: the gap reads wide) and
    the extent across the channel of the table seen between them (narrowed the same way)."""
    if len(walls) != 2:
        return None
    lo, hi = sorted(walls, key=lambda w: float(w.points_world[:, 1].mean()))
    y_lo = float(np.percentile(lo.points_world[:, 1], 99))
    y_hi = float(np.percentile(hi.points_world[:, 1], 1))
    mouth = float(min(np.percentile(w.points_world[:, 0], 1) for w in walls))
    end = float(min(np.percentile(w.points_world[:, 0], 99) for w in walls))
    gap_walls = y_hi - y_lo
    depth = np.asarray(frame.depth, np.float32)
    v, u = np.nonzero(valid_depth_mask(depth, config.cloud))
    P = pixels_to_cloud(frame, v, u).points_world
    x_lo, x_hi = mouth + 0.25 * (end - mouth), end - 0.25 * (end - mouth)
    floor = P[(np.abs(P @ plane[:3] + plane[3]) < config.goal_max_height_m) & (P[:, 0] > x_lo) & (P[:, 0] < x_hi)
              & (P[:, 1] > y_lo - 0.01) & (P[:, 1] < y_hi + 0.01)]
    width = gap_walls
    if len(floor) >= 20:
        width = 0.5 * (gap_walls + float(np.percentile(floor[:, 1], 99) - np.percentile(floor[:, 1], 1)))
    return ChannelView(mouth, 0.5 * (y_lo + y_hi), width)


def _object_centre_xy(P: Array, radius_m: float, config: SceneViewConfig, p_camera_xy: Array | None = None) -> Array:
    """The object's centre (2,) [m] from its points (N, 3): a circle of the object's radius
    fitted to the rim of its top face (the outline of the points within ``object_top_band_m``
    of the highest); rim points well inside the circle (where another object hides part of
    the top from the camera) are left out of the fit. The top face's centroid would move
    toward the part seen.

    The sensor drops the pixels along a depth edge, and the top face has one only where it
    meets the table behind it, on its side away from the camera (``p_camera_xy`` (2,) [m],
    the camera above the table): there the rim reads ``rim_erosion_m`` inside the circle;
    on the side toward the camera the top runs on into the visible wall and reads whole.
    (With one radius all round, the fit sat 2.4 mm toward the camera on average.)"""
    top = P[P[:, 2] >= P[:, 2].max() - config.object_top_band_m][:, :2]
    c = top.mean(axis=0)
    try:
        rim = top[ConvexHull(top).vertices]
    except (QhullError, ValueError):
        return c
    away = None
    if p_camera_xy is not None and np.linalg.norm(c - p_camera_xy) > 1e-6:
        away = (c - np.asarray(p_camera_xy, float)) / np.linalg.norm(c - p_camera_xy)
    for _ in range(20):
        d = rim - c
        n = np.linalg.norm(d, axis=1)
        u = d / np.maximum(n, 1e-9)[:, None]
        r = radius_m - config.rim_erosion_m * (np.clip(u @ away, 0.0, 1.0) if away is not None else 1.0)
        on = n - r > -config.rim_inside_m
        if int(on.sum()) < 3:
            break
        step = ((n - r)[on][:, None] * u[on]).mean(axis=0)
        c = c + step
        if np.linalg.norm(step) < 1e-5:
            break
    return c


def view_task_scene(
    frame: RGBDFrame, self_filter: RobotSelfFilter | None, q: Array, object_height_m: float, object_radius_m: float,
    config: SceneViewConfig = SceneViewConfig(),
) -> TaskView:
    """The task's view of ``frame`` (never raises for what the frame shows; a not-ok view
    says why). ``q`` (6,) [rad] are the measured joints for the self-filter; the object's
    size [m] is what the task says of it."""
    t0 = time.perf_counter()
    seg = segment_objects(frame, None, config.cloud, config.segmentation)
    if seg.plane_world is None:
        return TaskView(False, f"no table plane: {seg.reason}")
    plane = np.asarray(seg.plane_world, float)
    z_table = float(-plane[3] / plane[2])
    clouds = [c.cloud for c in seg.candidates]
    if self_filter is not None:
        clouds = [c.subset(~self_filter.mask(c.points_world, q)) for c in clouds]
    clouds = _join_posts([c for c in clouds if len(c) >= config.segmentation.min_cluster_points], config)
    t1 = time.perf_counter()
    objects = [c for c in clouds if _of_colour(c.colors, config.object_chroma, config)]
    walls = [c for c in clouds if _of_colour(c.colors, config.wall_chroma, config)]
    others = [c for c in clouds if not any(c is x for x in (*objects, *walls)) and len(c) >= config.min_candidate_points]
    timings = {"segmentation": t1 - t0}
    if not objects:
        return TaskView(False, "the object was not seen", z_table, timings=timings)
    P = max(objects, key=len).points_world
    p_cam = np.asarray(frame.T_world_camera, float)[:2, 3]
    p_obj = np.r_[_object_centre_xy(P, object_radius_m, config, p_cam), z_table + object_height_m / 2]
    goal = _goal(frame, plane, config)
    timings["interpretation"] = time.perf_counter() - t1
    if goal is None:
        return TaskView(False, "the goal was not seen", z_table, p_obj, timings=timings)
    others.sort(key=lambda c: float(np.arctan2(*c.points_world[:, 1::-1].mean(axis=0))))
    cands = tuple(ObjectCloud(f"cluster{k}", c.points_world, z_table) for k, c in enumerate(others))
    return TaskView(True, "", z_table, p_obj, goal, cands, _channel(walls, frame, plane, config), timings)

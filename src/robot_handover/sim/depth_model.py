"""A depth-sensor model applied to a perfect rendered depth image.

Follows the Kinect noise model of Nguyen, Izadi and Lovell, "Modeling Kinect
Sensor Noise for Improved 3D Reconstruction and Tracking" (3DIMPVT 2012):

* axial noise  σ_z(z, θ) = a + b (z − z0)² + c / √z · θ² / (π/2 − θ)²  [m]
  (a = 1.2 mm, b = 1.9 mm/m², z0 = 0.4 m, c = 0.1 mm·√m: grows with distance
  quadratically and with the incidence angle θ between the ray and the surface normal);
* lateral noise σ_L(θ) = 0.8 + 0.035 θ / (π/2 − θ)  [px], applied as a random pixel shift;

and adds what structured-light and stereo sensors also do: missing pixels at
grazing incidence (θ above a limit), missing pixels along depth discontinuities
(occlusion shadows / flying pixels removed by the sensor's filter), random
dropouts, a valid range, and quantisation (RealSense z16 units are 1 mm).
Missing pixels are 0, as a real driver reports them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy import ndimage

from robot_handover.signals import CameraIntrinsics

Array = NDArray[np.float64]


@dataclass(frozen=True)
class DepthNoiseConfig:
    """Parameters of :func:`apply_depth_model` (defaults: Nguyen et al. 2012, Kinect).

    Attributes:
        axial_a_m: constant axial noise term a [m].
        axial_b_m_per_m2: quadratic axial term b [m / m²] (σ grows ∝ (z − z0)²).
        axial_z0_m: distance of minimum axial noise z0 [m].
        axial_c_m_sqrt_m: incidence-angle term c [m √m].
        lateral_px: lateral noise at normal incidence [px] (0.8 px in the paper).
        lateral_angle_px: incidence-angle lateral term [px] (0.035 px in the paper).
        grazing_limit_rad: pixels seen at an incidence angle above this are missing
            (the paper's model is fitted up to 60–70°; beyond ~75° sensors return nothing).
        edge_jump_m: a depth jump larger than this between neighbours is a depth edge [m].
        edge_dropout: probability that a pixel on a depth edge (both sides, 1 px) is missing.
        dropout: probability that any pixel is missing (speckle / IR interference).
        min_range_m, max_range_m: valid range [m] (D435: ~0.2 m to ~3 m usable).
        quantization_m: depth unit [m]; 0 disables quantisation.
        enabled: False returns the perfect depth with only the range limits applied.
    """

    axial_a_m: float = 0.0012
    axial_b_m_per_m2: float = 0.0019
    axial_z0_m: float = 0.4
    axial_c_m_sqrt_m: float = 0.0001
    lateral_px: float = 0.8
    lateral_angle_px: float = 0.035
    grazing_limit_rad: float = np.deg2rad(78.0)
    edge_jump_m: float = 0.02
    edge_dropout: float = 0.7
    dropout: float = 0.005
    min_range_m: float = 0.2
    max_range_m: float = 3.0
    quantization_m: float = 0.001
    enabled: bool = True

    def __post_init__(self) -> None:
        for name in ("edge_dropout", "dropout"):
            p = getattr(self, name)
            if not 0.0 <= p <= 1.0:
                raise ValueError(f"{name} must be a probability in [0, 1], got {p}")
        if not 0 < self.grazing_limit_rad < np.pi / 2:
            raise ValueError(f"grazing_limit_rad must be in (0, pi/2), got {self.grazing_limit_rad}")
        if not 0 <= self.min_range_m < self.max_range_m:
            raise ValueError(f"need 0 <= min_range_m < max_range_m, got {self.min_range_m}, {self.max_range_m}")


def incidence_angle(depth: Array, intrinsics: CameraIntrinsics) -> Array:
    """Angle θ [rad] between each pixel's viewing ray and its surface normal, (H, W).

    Normals from the cross product of the back-projected neighbours' differences; NaN where
    the depth or a neighbour is missing.
    """
    h, w = depth.shape
    vv, uu = np.indices((h, w), dtype=float)
    z = np.where(depth > 0, depth, np.nan)
    P = np.stack([(uu - intrinsics.cx) * z / intrinsics.fx, (vv - intrinsics.cy) * z / intrinsics.fy, z], -1)
    du = np.zeros_like(P)
    dv = np.zeros_like(P)
    du[:, 1:-1] = P[:, 2:] - P[:, :-2]
    dv[1:-1] = P[2:] - P[:-2]
    n = np.cross(du, dv)
    nn = np.linalg.norm(n, axis=-1)
    ray = P / np.linalg.norm(P, axis=-1, keepdims=True)
    with np.errstate(invalid="ignore", divide="ignore"):
        cos = np.abs(np.sum(n * ray, axis=-1)) / nn
    theta = np.arccos(np.clip(cos, 0.0, 1.0))
    theta[:, [0, -1]] = np.nan
    theta[[0, -1], :] = np.nan
    return theta


def axial_sigma(z: Array, theta: Array, config: DepthNoiseConfig) -> Array:
    """Axial noise σ_z [m] at depth z [m] and incidence θ [rad] (Nguyen et al. 2012, eq. 5)."""
    th = np.minimum(np.nan_to_num(theta, nan=0.0), np.deg2rad(89.0))
    return (
        config.axial_a_m
        + config.axial_b_m_per_m2 * (z - config.axial_z0_m) ** 2
        + config.axial_c_m_sqrt_m / np.sqrt(np.maximum(z, 1e-3)) * th**2 / (np.pi / 2 - th) ** 2
    )


def _lateral_noise(d: Array, valid: NDArray[np.bool_], theta: Array, config: DepthNoiseConfig,
                   rng: np.random.Generator) -> tuple[Array, NDArray[np.bool_], Array]:
    """Lateral noise: each pixel reads the depth (H, W) [m], validity and incidence angle [rad]
    of a randomly displaced pixel (σ_L(θ) [px]; the u shifts are drawn first, then the v)."""
    h, w = d.shape
    th0 = np.nan_to_num(theta, nan=0.0)
    sig_l = config.lateral_px + config.lateral_angle_px * th0 / np.maximum(np.pi / 2 - th0, 1e-3)
    vv, uu = np.indices((h, w))
    su = np.clip(np.rint(uu + rng.normal(size=(h, w)) * sig_l), 0, w - 1).astype(int)
    sv = np.clip(np.rint(vv + rng.normal(size=(h, w)) * sig_l), 0, h - 1).astype(int)
    return d[sv, su], valid[sv, su], theta[sv, su]


def _depth_edges(d: Array, valid: NDArray[np.bool_], config: DepthNoiseConfig) -> NDArray[np.bool_]:
    """Valid pixels (H, W) on a depth edge: a jump above ``edge_jump_m`` to a neighbour (a valid
    pixel next to a missing one counts), both sides, grown by one pixel."""
    h, w = d.shape
    jump = np.zeros((h, w), dtype=bool)
    d_inf = np.where(valid, d, np.inf)
    with np.errstate(invalid="ignore"):
        dz_u = np.abs(np.diff(d_inf, axis=1))
        dz_v = np.abs(np.diff(d_inf, axis=0))
    e_u = np.nan_to_num(dz_u, nan=np.inf) > config.edge_jump_m  # valid next to missing counts as an edge
    e_v = np.nan_to_num(dz_v, nan=np.inf) > config.edge_jump_m
    jump[:, 1:] |= e_u
    jump[:, :-1] |= e_u
    jump[1:] |= e_v
    jump[:-1] |= e_v
    jump &= valid
    return ndimage.binary_dilation(jump, iterations=1) & valid


def _dropped(d: Array, valid: NDArray[np.bool_], valid_l: NDArray[np.bool_], theta_l: Array,
             config: DepthNoiseConfig, rng: np.random.Generator) -> NDArray[np.bool_]:
    """Missing pixels (H, W) before the range check: invalid after the lateral shift, grazing
    incidence, depth edges (with ``edge_dropout``), random dropouts (drawn in that order)."""
    h, w = d.shape
    missing = ~valid_l
    with np.errstate(invalid="ignore"):
        missing |= theta_l > config.grazing_limit_rad
    jump = _depth_edges(d, valid, config)
    missing |= jump & (rng.random((h, w)) < config.edge_dropout)
    missing |= rng.random((h, w)) < config.dropout
    return missing


def apply_depth_model(
    depth: Array, intrinsics: CameraIntrinsics, config: DepthNoiseConfig = DepthNoiseConfig(), seed: int = 0
) -> Array:
    """A realistic depth image from a perfect one.

    Args:
        depth: (H, W) perfect depth along the optical axis [m]; 0 or NaN where nothing was hit.
        intrinsics: the camera's pinhole intrinsics.
        config: noise parameters.
        seed: seed of the random generator (same seed, same image).
    Returns:
        (H, W) float depth [m]; 0 where missing.
    """
    depth = np.asarray(depth, dtype=float)
    if depth.shape != (intrinsics.height, intrinsics.width):
        raise ValueError(f"depth shape {depth.shape} does not match intrinsics {intrinsics.height}x{intrinsics.width}")
    d = np.where(np.isfinite(depth), depth, 0.0)
    valid = (d >= config.min_range_m) & (d <= config.max_range_m)
    if not config.enabled:
        return np.where(valid, d, 0.0)
    rng = np.random.default_rng(seed)
    theta = incidence_angle(np.where(valid, d, 0.0), intrinsics)
    d_l, valid_l, theta_l = _lateral_noise(d, valid, theta, config, rng)
    # Axial noise.
    sigma = axial_sigma(d_l, theta_l, config)
    out = d_l + rng.normal(size=d.shape) * sigma
    # Missing pixels: grazing incidence, depth edges, random dropouts, range.
    missing = _dropped(d, valid, valid_l, theta_l, config, rng)
    if config.quantization_m > 0:
        out = np.round(out / config.quantization_m) * config.quantization_m
    missing |= (out < config.min_range_m) | (out > config.max_range_m)
    return np.where(missing, 0.0, out)

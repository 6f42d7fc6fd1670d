"""Lens and pinhole optics as plain functions.

Pixel convention, used by every function of this package: a pixel's *index*
``(col, row)`` is the position of its centre; ``u`` grows to the right and
``v`` downwards. The principal point of a ``W x H`` sensor is its centre,
``((W - 1) / 2, (H - 1) / 2)`` in that convention. Formulas of the method take
coordinates *relative to the principal point*; convert once with
:func:`centred_from_pixel`.
"""

from __future__ import annotations

import numpy as np


def principal_point_px(width_px: int, height_px: int) -> np.ndarray:
    """The image centre in pixel-centre coordinates, ``(cx, cy)``."""
    return np.array([(width_px - 1) / 2.0, (height_px - 1) / 2.0])


def focal_length_px(focal_length_mm: float, pixel_pitch_mm: float) -> float:
    """The focal length in pixels along a pixel side of the given pitch."""
    if focal_length_mm <= 0 or pixel_pitch_mm <= 0:
        raise ValueError(
            f"focal length {focal_length_mm} mm and pixel pitch "
            f"{pixel_pitch_mm} mm must be positive")
    return focal_length_mm / pixel_pitch_mm


def intrinsics_matrix(focal_length_mm: float, pixel_pitch_mm: float,
                      width_px: int, height_px: int,
                      pixel_height_mm: float | None = None) -> np.ndarray:
    """The 3x3 pinhole matrix K of a lens of this focal length on this sensor,
    principal point at the sensor's centre (pixel-centre convention): f / w
    on u and f / h on v, for pixels ``pixel_pitch_mm`` wide and
    ``pixel_height_mm`` tall (None: square)."""
    fx = focal_length_px(focal_length_mm, pixel_pitch_mm)
    fy = focal_length_px(focal_length_mm, pixel_pitch_mm if pixel_height_mm is None
                         else pixel_height_mm)
    cx, cy = principal_point_px(width_px, height_px)
    return np.array([[fx, 0.0, cx], [0.0, fy, cy], [0.0, 0.0, 1.0]])


def step_focal_length(current_mm: float, command_mm: float, rate_mm_per_s: float,
                      dt_s: float, min_mm: float, max_mm: float) -> float:
    """One step of the zoom motor: the focal length moves towards the command
    (clamped to the lens's range) by at most ``rate * dt``."""
    goal = min(max(command_mm, min_mm), max_mm)
    max_step = rate_mm_per_s * dt_s
    return current_mm + float(np.clip(goal - current_mm, -max_step, max_step))


def project_points(K: np.ndarray, X_WC: np.ndarray, p_W: np.ndarray) -> np.ndarray:
    """Pinhole projection of world points into a camera.

    Args:
        K: 3x3 intrinsics (pixel-centre convention).
        X_WC: 4x4 pose of the camera frame C in the world (C: +z along the
            optical axis, +x image right, +y image down).
        p_W: (N, 3) or (3,) points in the world frame, m.
    Returns:
        (N, 2) or (2,) pixel coordinates ``(u, v)``; points behind the camera
        give NaN.
    """
    p = np.atleast_2d(np.asarray(p_W, dtype=float))
    R_WC, p_WC = X_WC[:3, :3], X_WC[:3, 3]
    p_C = (p - p_WC) @ R_WC  # rows: R_CW (p_W - p_WC)
    uvw = p_C @ K.T
    with np.errstate(divide="ignore", invalid="ignore"):
        uv = uvw[:, :2] / uvw[:, 2:3]
    uv[p_C[:, 2] <= 0] = np.nan
    return uv[0] if np.ndim(p_W) == 1 else uv


def centred_from_pixel(uv_px: np.ndarray, width_px: int, height_px: int) -> np.ndarray:
    """Pixel coordinates to coordinates relative to the principal point."""
    return np.asarray(uv_px, dtype=float) - principal_point_px(width_px, height_px)


def pixel_from_centred(uv_c: np.ndarray, width_px: int, height_px: int) -> np.ndarray:
    """Coordinates relative to the principal point back to pixel coordinates."""
    return np.asarray(uv_c, dtype=float) + principal_point_px(width_px, height_px)


def pan_tilt_towards(p_U: np.ndarray, tilt_axis_height_m: float) -> tuple[float, float]:
    """Pan and tilt (rad) that point a pan-tilt unit's optical axis at a point.

    ``p_U`` is the point in the unit's base frame (+x forward, +z up, pan about
    +z through the origin, tilt about the pan link's +y at the given height,
    positive tilt looking down, optical centre on both axes).
    """
    x, y, z = np.asarray(p_U, dtype=float)
    pan = float(np.arctan2(y, x))
    tilt = float(np.arctan2(tilt_axis_height_m - z, np.hypot(x, y)))
    return pan, tilt

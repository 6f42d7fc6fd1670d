"""The paper's geometry and figures, as the analysis compares against them."""

from __future__ import annotations

import numpy as np

# Section 4: "a baseline of 940 mm and the maximum depth of the target point
# from the baseline at 2050 mm"; the camera: 1/2-inch sensor, 10 um pixels.
BASELINE_MM = 940.0
DEPTH_MM = 2050.0
PIXEL_PITCH_MM = 0.010


def one_pixel_error_mm(focal_length_mm: float, pixel_pitch_mm: float = PIXEL_PITCH_MM,
                       depth_mm: float = DEPTH_MM, baseline_mm: float = BASELINE_MM,
                       pixel_height_mm: float | None = None) -> np.ndarray:
    """The positioning error one pixel causes, per robot axis (X depth, Y
    horizontal, Z vertical), mm: a pixel spans Z w / f horizontally and
    Z h / f vertically (w, h its width and height; h = w when
    ``pixel_height_mm`` is None), and one pixel of disparity, a horizontal
    measure, spans Z^2 w / (f B) in depth."""
    height_mm = pixel_pitch_mm if pixel_height_mm is None else pixel_height_mm
    horizontal = depth_mm * pixel_pitch_mm / focal_length_mm
    vertical = depth_mm * height_mm / focal_length_mm
    depth = depth_mm ** 2 * pixel_pitch_mm / (focal_length_mm * baseline_mm)
    return np.array([depth, horizontal, vertical])


def sensor_one_pixel_error_mm(focal_length_mm: float, sensor) -> np.ndarray:
    """:func:`one_pixel_error_mm` for a scenario's sensor (its pixels' width
    and height), at the paper's depth and baseline."""
    width_mm, height_mm = sensor.pixel_size_mm()
    return one_pixel_error_mm(focal_length_mm, width_mm, pixel_height_mm=height_mm)


# The one-pixel bound in the images: after the final move, a pseudo-image
# component (u, v or the relative stereo disparity) beyond one pixel says the
# corners are apart by more than the error the bound allows on that axis.
ONE_PIXEL_PX = 1.0
PSEUDO_IMAGE_AXES = ("u", "v", "rsd")


def final_check(final_u) -> dict:
    """What the look after a trial's final move says, as records keep it:
    ``seen`` (both corners found in both views, so a pseudo-image was
    measured), its ``image_error_px`` ([u_t - u_f, v_t - v_f, rsd], px, or
    None), ``limit_px`` (one pixel) and ``apart``, the axes beyond it (empty:
    the look agrees with a trial inside the bound)."""
    if final_u is None:
        return dict(seen=False, image_error_px=None, limit_px=ONE_PIXEL_PX, apart=[])
    u = np.asarray(final_u, float).reshape(3)
    apart = [axis for axis, x in zip(PSEUDO_IMAGE_AXES, u) if not abs(x) <= ONE_PIXEL_PX]
    return dict(seen=True, image_error_px=u.tolist(), limit_px=ONE_PIXEL_PX, apart=apart)

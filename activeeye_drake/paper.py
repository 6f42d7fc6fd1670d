"""The paper's geometry and figures, as the analysis compares against them."""

from __future__ import annotations

import numpy as np

# Section 4: "a baseline of 940 mm and the maximum depth of the target point
# from the baseline at 2050 mm"; the camera: 1/2-inch sensor, 10 um pixels.
BASELINE_MM = 940.0
DEPTH_MM = 2050.0
PIXEL_PITCH_MM = 0.010


def one_pixel_error_mm(focal_length_mm: float, pixel_pitch_mm: float = PIXEL_PITCH_MM,
                       depth_mm: float = DEPTH_MM, baseline_mm: float = BASELINE_MM) -> np.ndarray:
    """The positioning error one pixel causes, per robot axis (X depth, Y
    lateral, Z vertical), mm: a pixel spans Z p / f laterally and vertically,
    and one pixel of disparity spans Z^2 p / (f B) in depth."""
    lateral = depth_mm * pixel_pitch_mm / focal_length_mm
    depth = depth_mm ** 2 * pixel_pitch_mm / (focal_length_mm * baseline_mm)
    return np.array([depth, lateral, lateral])

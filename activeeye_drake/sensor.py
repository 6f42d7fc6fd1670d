"""The image sensor: how a point-sampling renderer becomes an integrating sensor.

Drake's VTK renderer samples each pixel at a single point, so edges are
aliased. A real sensor integrates the light falling on each pixel's area; we
approximate that by rendering ``s`` times finer on each axis and averaging each
``s x s`` block (box filter), then quantising to 8 bits as the sensor's ADC does.

The renderer's pixel convention differs from ours by half a pixel (measured on
drake 1.51, and pinned down by ``tests/test_pixel_convention.py``): the
optical axis lands at ``CameraInfo.center - 0.5`` in pixel-centre coordinates.
:func:`render_camera_info` corrects for that here, and nowhere else.
"""

from __future__ import annotations

import cv2
import numpy as np
from pydrake.systems.sensors import CameraInfo

# Where the renderer puts the optical axis, relative to CameraInfo's principal
# point, in pixel-centre coordinates of the rendered image.
RENDERER_PRINCIPAL_POINT_SHIFT_PX = -0.5


def render_camera_info(K: np.ndarray, width_px: int, height_px: int,
                       oversampling: int) -> CameraInfo:
    """The CameraInfo to hand the renderer so that, after averaging each
    ``oversampling`` x ``oversampling`` block, the image obeys the pinhole K
    (pixel-centre convention) of a ``width_px x height_px`` sensor."""
    s = int(oversampling)
    # A sensor pixel (i) covers fine pixels s*i .. s*i + s - 1, whose centres
    # average to s*i + (s - 1)/2; the renderer then needs a further +0.5.
    cx = s * K[0, 2] + (s - 1) / 2.0 - RENDERER_PRINCIPAL_POINT_SHIFT_PX
    cy = s * K[1, 2] + (s - 1) / 2.0 - RENDERER_PRINCIPAL_POINT_SHIFT_PX
    return CameraInfo(width=s * width_px, height=s * height_px,
                      focal_x=s * K[0, 0], focal_y=s * K[1, 1],
                      center_x=cx, center_y=cy)


def integrate_pixels(fine_image: np.ndarray, oversampling: int) -> np.ndarray:
    """Box-filters an (s*H, s*W, C) uint8 image down to (H, W, C) uint8: each
    output pixel is the rounded mean of its s x s block (OpenCV's INTER_AREA
    is exactly that for an integer factor)."""
    s = int(oversampling)
    image = np.ascontiguousarray(fine_image)
    if s == 1:
        return image
    h, w = image.shape[0] // s, image.shape[1] // s
    return cv2.resize(image[: h * s, : w * s], (w, h), interpolation=cv2.INTER_AREA)

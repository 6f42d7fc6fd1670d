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

import dataclasses as dc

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


@dc.dataclass(frozen=True)
class PixelWindow:
    """A rectangle of sensor pixels: columns x0 .. x0 + width - 1, rows
    y0 .. y0 + height - 1 (pixel indices)."""

    x0: int
    y0: int
    width: int
    height: int

    def clipped(self, width_px: int, height_px: int) -> "PixelWindow | None":
        """This window cut to a ``width_px x height_px`` image (None if empty)."""
        x0, y0 = max(self.x0, 0), max(self.y0, 0)
        x1 = min(self.x0 + self.width, width_px)
        y1 = min(self.y0 + self.height, height_px)
        if x1 <= x0 or y1 <= y0:
            return None
        return PixelWindow(x0, y0, x1 - x0, y1 - y0)


@dc.dataclass(frozen=True)
class WindowCamera:
    """A pinhole camera V that shares the sensor camera C's optical centre, is
    turned so that its axis passes through a window's centre, and is
    ``oversampling`` times finer: its image covers the window, and CameraInfo
    accepts its principal point (at V's image centre) wherever the window is."""

    K: np.ndarray        # V's intrinsics, pixel-centre convention
    width_px: int
    height_px: int
    R_CV: np.ndarray     # V's axes in C (columns)


def window_camera(K: np.ndarray, window: PixelWindow, oversampling: int,
                  margin_px: float = 2.0) -> WindowCamera:
    """The turned, finer camera whose image covers ``window`` of C's image."""
    s = int(oversampling)
    centre = np.array([window.x0 + (window.width - 1) / 2.0,
                       window.y0 + (window.height - 1) / 2.0, 1.0])
    z = np.linalg.solve(K, centre)
    z /= np.linalg.norm(z)
    x = np.cross([0.0, 1.0, 0.0], z)
    x /= np.linalg.norm(x)
    R_CV = np.column_stack([x, np.cross(z, x), z])
    f = s * K[0, 0]
    # Where the window's outline lands in V (principal point at 0 for now).
    outline = np.array([[window.x0 - 0.5, window.y0 - 0.5],
                        [window.x0 + window.width - 0.5, window.y0 - 0.5],
                        [window.x0 - 0.5, window.y0 + window.height - 0.5],
                        [window.x0 + window.width - 0.5, window.y0 + window.height - 0.5]])
    rays_V = np.linalg.solve(K, np.column_stack([outline, np.ones(4)]).T).T @ R_CV
    extent = np.abs(f * rays_V[:, :2] / rays_V[:, 2:3]).max(axis=0) + s * margin_px
    width, height = (2 * np.ceil(extent)).astype(int)
    K_V = np.array([[f, 0.0, (width - 1) / 2.0], [0.0, f, (height - 1) / 2.0],
                    [0.0, 0.0, 1.0]])
    return WindowCamera(K=K_V, width_px=int(width), height_px=int(height), R_CV=R_CV)


def window_sample_map(K: np.ndarray, camera: WindowCamera, window: PixelWindow,
                      oversampling: int) -> tuple[np.ndarray, np.ndarray]:
    """For each of the ``s x s`` sample points inside each window pixel (rows
    of an (s*h, s*w) grid), the position in V's image where that point's ray
    lands: the homography K_V R_VC K^-1 of the pure rotation between them."""
    s = int(oversampling)
    offsets = (np.arange(s) + 0.5) / s - 0.5
    u = (window.x0 + np.arange(window.width)[:, None] + offsets[None, :]).ravel()
    v = (window.y0 + np.arange(window.height)[:, None] + offsets[None, :]).ravel()
    uu, vv = np.meshgrid(u, v)
    rays_C = np.stack([uu, vv, np.ones_like(uu)], axis=-1) @ np.linalg.inv(K).T
    image_V = rays_C @ camera.R_CV @ camera.K.T  # rows: K_V R_VC r_C
    map_x = (image_V[..., 0] / image_V[..., 2]).astype(np.float32)
    map_y = (image_V[..., 1] / image_V[..., 2]).astype(np.float32)
    return map_x, map_y


def integrate_window(rendered_V: np.ndarray, map_x: np.ndarray, map_y: np.ndarray,
                     oversampling: int) -> np.ndarray:
    """The window's sensor pixels: V's image sampled at the map's points
    (bilinear, at V's fine pitch) and box-averaged per sensor pixel."""
    fine = cv2.remap(np.ascontiguousarray(rendered_V), map_x, map_y,
                     interpolation=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
    return integrate_pixels(fine, oversampling)

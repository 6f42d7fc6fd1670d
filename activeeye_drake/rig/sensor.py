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
import functools
import math

import cv2
import numpy as np
from pydrake.systems.sensors import CameraInfo

from activeeye_drake.rig.optics import project_points
from activeeye_drake.values import SharedOnCopy, frozen_array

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
class ImageLine:
    """A straight line in an image: a point on it and its unit direction, px
    (pixel-centre coordinates)."""

    point_px: tuple[float, float]
    direction: tuple[float, float]

    def distance_px(self, u: np.ndarray, v: np.ndarray) -> np.ndarray:
        """How far the points (u, v) lie from the line, px."""
        (a, b), (du, dv) = self.point_px, self.direction
        return np.abs((np.asarray(u) - a) * dv - (np.asarray(v) - b) * du)


@dc.dataclass(frozen=True)
class PixelWindow(SharedOnCopy):
    """A rectangle of sensor pixels: columns x0 .. x0 + width - 1, rows
    y0 .. y0 + height - 1 (pixel indices)."""

    x0: int
    y0: int
    width: int
    height: int
    # The straight edge a fine window is placed on (None: no one edge).
    edge: ImageLine | None = None

    def grown(self, margin_px: int) -> "PixelWindow":
        """The window with ``margin_px`` more whole pixels on every side."""
        m = int(margin_px)
        return dc.replace(self, x0=self.x0 - m, y0=self.y0 - m, width=self.width + 2 * m,
                          height=self.height + 2 * m)

    def clipped(self, width_px: int, height_px: int) -> "PixelWindow | None":
        """This window cut to a ``width_px x height_px`` image (None if empty;
        a window cut short keeps no edge: its centre leaves the edge)."""
        x0, y0 = max(self.x0, 0), max(self.y0, 0)
        x1 = min(self.x0 + self.width, width_px)
        y1 = min(self.y0 + self.height, height_px)
        if x1 <= x0 or y1 <= y0:
            return None
        if (x0, y0, x1 - x0, y1 - y0) == (self.x0, self.y0, self.width, self.height):
            return self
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


def window_sampling(window: PixelWindow, oversampling: int,
                    along_edge_oversampling: int | None) -> tuple[int, int]:
    """Samples per sensor pixel along x and y for a window's fine render.

    ``oversampling`` on both axes, except where the window is placed on an
    edge (``window.edge``) and ``along_edge_oversampling`` is less: along the
    pixel axis nearest the edge's direction the picture barely changes, and
    that axis takes ``max(along_edge_oversampling, ceil(oversampling |t|))``
    samples, t the tangent of the edge's angle to it. Between two samples
    along that axis the edge then moves across it by no more than the
    spacing of the samples across it."""
    s = int(oversampling)
    if window.edge is None or along_edge_oversampling is None or along_edge_oversampling >= s:
        return s, s
    du, dv = (abs(c) for c in window.edge.direction)
    tangent = min(du, dv) / max(du, dv)
    along = min(s, max(int(along_edge_oversampling), math.ceil(s * tangent - 1e-9)))
    return (along, s) if du >= dv else (s, along)


def window_camera(K: np.ndarray, window: PixelWindow, oversampling: int,
                  along_edge_oversampling: int | None = None,
                  margin_px: float = 1.0) -> WindowCamera:
    """The turned, finer camera whose image covers ``window`` of C's image,
    as many times finer on each axis as :func:`window_sampling` says."""
    centre = np.array([window.x0 + (window.width - 1) / 2.0,
                       window.y0 + (window.height - 1) / 2.0, 1.0])
    z = np.linalg.solve(K, centre)
    z /= np.linalg.norm(z)
    x = np.cross([0.0, 1.0, 0.0], z)
    x /= np.linalg.norm(x)
    R_CV = np.column_stack([x, np.cross(z, x), z])
    sampling = np.array(window_sampling(window, oversampling, along_edge_oversampling))
    f = sampling * np.array([K[0, 0], K[1, 1]])
    # Where the window's outline lands in V (principal point at 0 for now).
    outline = np.array([[window.x0 - 0.5, window.y0 - 0.5],
                        [window.x0 + window.width - 0.5, window.y0 - 0.5],
                        [window.x0 - 0.5, window.y0 + window.height - 0.5],
                        [window.x0 + window.width - 0.5, window.y0 + window.height - 0.5]])
    rays_V = np.linalg.solve(K, np.column_stack([outline, np.ones(4)]).T).T @ R_CV
    extent = np.abs(f * rays_V[:, :2] / rays_V[:, 2:3]).max(axis=0) + sampling * margin_px
    width, height = (2 * np.ceil(extent)).astype(int)
    K_V = np.array([[f[0], 0.0, (width - 1) / 2.0], [0.0, f[1], (height - 1) / 2.0],
                    [0.0, 0.0, 1.0]])
    return WindowCamera(K=K_V, width_px=int(width), height_px=int(height), R_CV=R_CV)


def composite_windows(image: np.ndarray, windows: list[PixelWindow], pixels: list[np.ndarray],
                      oversampling: int, along_edge_oversampling: int | None) -> None:
    """Writes each window's integrated pixels into ``image`` (in place).
    Where windows overlap, a pixel takes its value from the window that
    integrates it finest across the edge nearest it: a window sampled
    ``oversampling`` times on both axes counts as at distance 0, one sampled
    more coarsely along its edge (:func:`window_sampling`) at the pixel's
    distance from that edge (it is coarse across any other); ties go to the
    later window."""
    coarse = [min(window_sampling(w, oversampling, along_edge_oversampling)) < oversampling
              for w in windows]
    # Every window at distance 0 everywhere: each is pasted over the earlier.
    nearest = np.full(image.shape[:2], np.inf) if any(coarse) else None
    for window, values, coarse_along in zip(windows, pixels, coarse):
        at = (slice(window.y0, window.y0 + window.height),
              slice(window.x0, window.x0 + window.width))
        if nearest is None:
            image[at] = values
            continue
        if coarse_along:
            u, v = np.meshgrid(np.arange(window.x0, window.x0 + window.width),
                               np.arange(window.y0, window.y0 + window.height))
            d = window.edge.distance_px(u, v)
        else:
            d = np.zeros((window.height, window.width))
        taken = d <= nearest[at]
        image[at][taken] = values[taken]
        nearest[at][taken] = d[taken]


def window_homography(K: np.ndarray, camera: WindowCamera, window: PixelWindow,
                      oversampling: int) -> np.ndarray:
    """The 3x3 map from the fine sample grid of a window (``s x s`` samples
    per sensor pixel: sample (row i, column j) at ``u = x0 - 0.5 + (j + 0.5)/s``)
    to pixel coordinates of V's image: ``K_V R_VC K^-1`` (the pure rotation
    between C and V) after the grid's scale and shift."""
    s = int(oversampling)
    grid_to_C = np.array([[1.0 / s, 0.0, window.x0 - 0.5 + 0.5 / s],
                          [0.0, 1.0 / s, window.y0 - 0.5 + 0.5 / s],
                          [0.0, 0.0, 1.0]])
    return camera.K @ camera.R_CV.T @ np.linalg.inv(K) @ grid_to_C


def window_sample_map(K: np.ndarray, camera: WindowCamera, window: PixelWindow,
                      oversampling: int) -> tuple[np.ndarray, np.ndarray]:
    """For each of the ``s x s`` sample points inside each window pixel (rows
    of an (s*h, s*w) grid), the position in V's image where that point's ray
    lands (:func:`window_homography` applied to the grid)."""
    s = int(oversampling)
    jj, ii = np.meshgrid(np.arange(s * window.width), np.arange(s * window.height))
    grid = np.stack([jj, ii, np.ones_like(jj)], axis=-1).astype(float)
    image_V = grid @ window_homography(K, camera, window, s).T
    map_x = (image_V[..., 0] / image_V[..., 2]).astype(np.float32)
    map_y = (image_V[..., 1] / image_V[..., 2]).astype(np.float32)
    return map_x, map_y


def integrate_window(rendered_V: np.ndarray, homography: np.ndarray, window: PixelWindow,
                     oversampling: int) -> np.ndarray:
    """The window's sensor pixels: V's image sampled at the window's fine
    grid through ``homography`` (:func:`window_homography`; bilinear, at V's
    fine pitch) and box-averaged per sensor pixel."""
    s = int(oversampling)
    fine = cv2.warpPerspective(np.ascontiguousarray(rendered_V), homography,
                               (s * window.width, s * window.height),
                               flags=cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP,
                               borderMode=cv2.BORDER_REPLICATE)
    return integrate_pixels(fine, oversampling)


@dc.dataclass(frozen=True)
class TrackedFace(SharedOnCopy):
    """A rigid face whose corner a tracker measures, in its body's frame B
    (m): the camera renders the body and integrates the corner's two edges
    finely. The simulator's own knowledge, used to spend rendering where the
    measured pixels are; the method never sees it."""

    p_B_corner: np.ndarray       # (3,) the tracked corner
    p_B_neighbours: np.ndarray   # (2, 3) the face's vertices next to it, along its two edges
    p_B_outline: np.ndarray      # (N, 3) points whose projections bound the body as seen

    @functools.cached_property
    def p_B_face_and_outline(self) -> np.ndarray:
        """(4 + N, 3): the face's vertices (corner, neighbour, opposite,
        neighbour), then the outline."""
        a, b = self.p_B_neighbours
        return frozen_array(np.vstack([self.p_B_corner, a, a + b - self.p_B_corner, b,
                                       self.p_B_outline]))


@dc.dataclass(frozen=True)
class ProjectedFace(SharedOnCopy):
    """Where a tracked face lies in one image, from the true poses and
    intrinsics (pixel-centre coordinates): ground truth, for the projected
    fidelity level, scoring and tests."""

    corner_px: np.ndarray        # (2,) the tracked corner
    # (4, 2) the face's vertices: corner, neighbour, opposite, neighbour
    face_px: np.ndarray
    outline_px: np.ndarray       # (N, 2) the body's outline points
    depth_m: float               # mean depth of the face's vertices along the optical axis


def project_tracked_face(K: np.ndarray, X_WC: np.ndarray, X_WB: np.ndarray,
                         face: TrackedFace) -> ProjectedFace:
    """Where a tracked face of body B lies in camera C's image: its corner,
    its four vertices (the fourth opposite the corner, the face being a
    parallelogram), its body's outline, and the face's mean depth (m).
    ``K`` the intrinsics, ``X_WC`` and ``X_WB`` 4x4 poses in the world."""
    # The face's four vertices and the outline in one projection (a call per
    # camera, body and frame).
    p_W = face.p_B_face_and_outline @ X_WB[:3, :3].T + X_WB[:3, 3]
    px = project_points(K, X_WC, p_W)
    depth = (p_W[:4] - X_WC[:3, 3]) @ X_WC[:3, 2]
    return ProjectedFace(corner_px=frozen_array(px[0]), face_px=frozen_array(px[:4]),
                         outline_px=frozen_array(px[4:]),
                         depth_m=float(depth.sum() / 4.0))


# ---- which pixels a frame renders -------------------------------------------
# A render costs about 100 ns a pixel plus a fixed cost of about this many
# pixels' worth (measured with Mesa's llvmpipe: analysis/benchmarks/trial_timing.py).
RENDER_FIXED_COST_PX = 8000


def bounding_window(points_px: np.ndarray, margin_px: float) -> PixelWindow | None:
    """The smallest window of whole pixels holding every (finite) point grown
    by ``margin_px``; None when no point is finite."""
    p = np.asarray(points_px, float).reshape(-1, 2)
    p = p[np.all(np.isfinite(p), axis=1)]
    if len(p) == 0:
        return None
    x0, y0 = np.floor(p.min(axis=0) - margin_px).astype(int)
    x1, y1 = np.ceil(p.max(axis=0) + margin_px).astype(int)
    return PixelWindow(int(x0), int(y0), int(x1 - x0 + 1), int(y1 - y0 + 1))


def edge_windows(corner_px: np.ndarray, neighbours_px: np.ndarray, start_fraction: float,
                 reach_px: float, margin_px: float) -> list[PixelWindow]:
    """A window for each of a corner's two edges (towards the two neighbouring
    vertices), holding the edge from ``start_fraction`` of its length (clear of
    the rounded tip) out to ``reach_px`` from the corner, grown by
    ``margin_px``: where a corner tracker samples its edge profiles."""
    corner = np.asarray(corner_px, float)
    windows = []
    for neighbour in np.asarray(neighbours_px, float).reshape(-1, 2):
        length = float(np.linalg.norm(neighbour - corner))
        if not (np.isfinite(length) and length > 0):
            continue
        direction = (neighbour - corner) / length
        start = max(start_fraction * length - 1.0, 0.0)
        end = min(reach_px + 1.0, length)
        window = bounding_window(np.array([corner + start * direction,
                                           corner + max(end, start) * direction]), margin_px)
        if window is not None:
            windows.append(dc.replace(window, edge=ImageLine(
                (float(corner[0]), float(corner[1])),
                (float(direction[0]), float(direction[1])))))
    return windows


def _cover(a: PixelWindow, b: PixelWindow) -> PixelWindow:
    x0, y0 = min(a.x0, b.x0), min(a.y0, b.y0)
    x1 = max(a.x0 + a.width, b.x0 + b.width)
    y1 = max(a.y0 + a.height, b.y0 + b.height)
    return PixelWindow(x0, y0, x1 - x0, y1 - y0)


def render_regions(boxes: list[PixelWindow | None], principal_point_px: np.ndarray,
                   width_px: int, height_px: int) -> list[PixelWindow]:
    """The rectangles to render so that every box is covered, each clipped to
    the image and grown to hold the principal point (Drake's CameraInfo
    refuses a principal point outside the image it describes), merged into
    one when that renders fewer pixels (counting a render's fixed cost)."""
    c = np.floor(np.asarray(principal_point_px, float)).astype(int)
    centre = PixelWindow(int(c[0]) - 1, int(c[1]) - 1, 3, 3)
    regions = []
    for box in boxes:
        box = None if box is None else box.clipped(width_px, height_px)
        if box is not None:
            regions.append(_cover(box, centre).clipped(width_px, height_px))
    merged = True
    while merged and len(regions) > 1:
        merged = False
        for i in range(len(regions)):
            for j in range(i + 1, len(regions)):
                a, b = regions[i], regions[j]
                union = _cover(a, b)
                if union.width * union.height <= (a.width * a.height + b.width * b.height
                                                  + RENDER_FIXED_COST_PX):
                    regions = [r for k, r in enumerate(regions) if k not in (i, j)] + [union]
                    merged = True
                    break
            if merged:
                break
    return regions

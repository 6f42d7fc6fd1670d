"""The projected fidelity level: a tracker's observation from the true
projection of the disks, plus the rendered tracker's measured error model.

Nothing is rendered. Each disk's corner is where its corner frame projects,
displaced by a bias and Gaussian noise per image axis (the statistics that
``analysis/benchmarks/tracking_accuracy.py`` measures of the rendered tracker); its
apparent size (what the zoom factor k is measured from) and its right edge's
height (the common vertical scale) are the true ones times ``1 + noise``. A
disk is reported missing for the reasons the rendered tracker gives where a
projection can tell them: ``not_found`` (nothing of its face in the image),
``out_of_view`` (its corner too close to the border to measure), ``too_small``
and ``occluded`` (the other disk, nearer the camera, hides its corner or more
than the rendered tracker tolerates of its face).
"""

from __future__ import annotations

import functools

import cv2
import numpy as np

from activeeye_drake.rig.corner_tracking import (BOTTOM_RIGHT, TOP_RIGHT, CameraObservation,
                                                 DiskObservation, TrackerConfig, order_quad)
from activeeye_drake.scenario import DiskErrorModel, TrackerErrorModel
from activeeye_drake.rig.sensor import ProjectedFace
from activeeye_drake.values import frozen_array

# The rendered tracker calls a face occluded when its outline covers less
# than this fraction of its convex outline (corner_tracking.detect_face).
VISIBLE_FRACTION = 0.93


def _area(polygon: np.ndarray) -> float:
    return float(abs(cv2.contourArea(np.asarray(polygon, np.float32))))


def _overlap_area(a: np.ndarray, b: np.ndarray) -> float:
    """Area shared by two convex polygons, px^2."""
    area, _ = cv2.intersectConvexConvex(np.asarray(a, np.float32), np.asarray(b, np.float32))
    return float(area)


@functools.lru_cache(maxsize=8)
def _image_rectangle(width_px: int, height_px: int) -> np.ndarray:
    # Pixel-centre coordinates: the image covers -0.5 .. W - 0.5.
    return frozen_array(np.array([[-0.5, -0.5], [width_px - 0.5, -0.5],
                                  [width_px - 0.5, height_px - 0.5], [-0.5, height_px - 0.5]],
                                 np.float32))


def _apart(a: np.ndarray, b: np.ndarray) -> bool:
    """Whether two point sets' bounding boxes are disjoint (so their convex
    hulls share no point)."""
    a_min, a_max, b_min, b_max = a.min(axis=0), a.max(axis=0), b.min(axis=0), b.max(axis=0)
    return bool(a_max[0] < b_min[0] or b_max[0] < a_min[0]
                or a_max[1] < b_min[1] or b_max[1] < a_min[1])


def project_disk(face: ProjectedFace, other: ProjectedFace | None, width_px: int,
                 height_px: int, config: TrackerConfig, model: DiskErrorModel,
                 rng: np.random.Generator) -> DiskObservation:
    """One disk in one image as the rendered tracker would report it, with
    its error drawn from ``model``."""
    face_px = np.asarray(face.face_px, float)
    if not np.isfinite(face_px).all():
        return DiskObservation(found=False, reason="not_found")
    visible = cv2.convexHull(face_px.astype(np.float32)).reshape(-1, 2)
    visible_area = _overlap_area(visible, _image_rectangle(width_px, height_px))
    if visible_area <= 0.0:
        return DiskObservation(found=False, reason="not_found")
    corner = np.asarray(face.corner_px, float)
    margin = config.profile_half_width_px + 2
    u, v = float(corner[0]), float(corner[1])
    if not (margin <= u <= width_px - 1 - margin and margin <= v <= height_px - 1 - margin):
        return DiskObservation(found=False, reason="out_of_view")
    if visible_area < config.min_area_px:
        return DiskObservation(found=False, reason="too_small")
    if other is not None and other.depth_m < face.depth_m:
        outline = np.asarray(other.outline_px, float)
        if np.isfinite(outline).all():
            outline = outline.astype(np.float32)
            # A nearer disk whose outline lies clear of this face hides nothing.
            if not _apart(visible, outline):
                hull = cv2.convexHull(outline)
                hidden = _overlap_area(visible, hull.reshape(-1, 2))
                corner_hidden = cv2.pointPolygonTest(hull, (u, v), False) >= 0
                if corner_hidden or hidden > (1.0 - VISIBLE_FRACTION) * _area(visible):
                    return DiskObservation(found=False, reason="occluded")
    quad = order_quad(face_px)
    low, high = face_px.min(axis=0), face_px.max(axis=0)
    inside = bool(low[0] >= 0 and low[1] >= 0 and high[0] <= width_px - 1
                  and high[1] <= height_px - 1)
    x0, y0 = np.floor(visible.min(axis=0)).astype(int)
    x1, y1 = np.ceil(visible.max(axis=0)).astype(int)
    noise = np.asarray(model.bias_px, float) + np.asarray(model.sigma_px, float) * \
        rng.standard_normal(2)
    size_noise, height_noise = 1.0 + model.size_sigma_fraction * rng.standard_normal(2)
    return DiskObservation(
        found=True, corner_px=corner + noise,
        quad_px=quad if inside else np.full((4, 2), np.nan),
        bbox_px=(int(max(x0, 0)), int(max(y0, 0)), int(min(x1, width_px - 1)),
                 int(min(y1, height_px - 1))),
        size_px=float(np.sqrt(_area(quad)) * size_noise) if inside else float("nan"),
        right_edge_height_px=float((quad[BOTTOM_RIGHT, 1] - quad[TOP_RIGHT, 1])
                                   * height_noise) if inside else float("nan"),
        edge_fit_rms_px=float("nan"))


def project_observation(target: ProjectedFace, reference: ProjectedFace, time_s: float,
                        principal_point_px: np.ndarray, width_px: int, height_px: int,
                        config: TrackerConfig, model: TrackerErrorModel,
                        rng: np.random.Generator) -> CameraObservation:
    """Both disks in one camera's frame, as the projected fidelity level sees them."""
    return CameraObservation(
        time_s=time_s, principal_point_px=principal_point_px,
        target=project_disk(target, reference, width_px, height_px, config, model.target, rng),
        reference=project_disk(reference, target, width_px, height_px, config,
                               model.reference, rng))

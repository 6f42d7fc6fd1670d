"""Sub-pixel tracking of the two disks' corners in a colour image (OpenCV).

Each disk is found by its colour; its *face* is what the tracker measures: the
3.3 mm side strips that show when a disk turns are lit at a grazing angle and
come out several times darker than the face, so a face-ness image (the disk's
dominant colour channel minus the larger of the other two) separates them.
A corner is the intersection of the two straight edges that meet there, each
a line fitted to sub-pixel edge points sampled away from the rounded tip, so
the rounding does not bias it.

Coordinates are pixel-centre pixel indices ``(u, v)`` (u right, v down) unless
a name says ``centred`` (relative to the principal point).
"""

from __future__ import annotations

import dataclasses as dc

import cv2
import numpy as np

from activeeye_drake.rig.sensor import PixelWindow
from activeeye_drake.values import SharedOnCopy

# Quad vertex order used throughout.
TOP_LEFT, TOP_RIGHT, BOTTOM_RIGHT, BOTTOM_LEFT = range(4)
CORNER_INDEX = {"top_left": TOP_LEFT, "top_right": TOP_RIGHT,
                "bottom_right": BOTTOM_RIGHT, "bottom_left": BOTTOM_LEFT}


@dc.dataclass(frozen=True)
class DiskAppearance:
    """How a disk looks and which of its corners is tracked."""

    name: str
    # Index (0 R, 1 G, 2 B) of the face colour's dominant channel.
    channel: int
    corner: str
    # Face-ness (0-255) above which a pixel counts as the face for detection.
    threshold: float = 60.0


TARGET = DiskAppearance(name="target", channel=2, corner="top_right")
REFERENCE = DiskAppearance(name="reference", channel=0, corner="bottom_left")


@dc.dataclass(frozen=True)
class TrackerConfig:
    """Tuning of the corner tracker."""

    # A face smaller than this (pixels of area) is refused as too small.
    min_area_px: float = 400.0
    # Edge points are sampled from this fraction of the edge's length away
    # from the corner (clear of the rounded tip: a 2.5 mm radius is 2.8 % of
    # a 90 mm edge)...
    edge_start_fraction: float = 0.06
    # ...out to this fraction, or this many pixels, whichever is less.
    edge_end_fraction: float = 0.45
    edge_max_length_px: float = 30.0
    # Half-width of each perpendicular edge profile, px.
    profile_half_width_px: float = 3.0
    # Least face-ness step across an edge for its point to count.
    min_edge_contrast: float = 25.0
    # A tracked face is searched for within its last bounding box grown by
    # this margin (px) before a full-image search.
    search_margin_px: int = 40


@dc.dataclass(frozen=True)
class DiskObservation(SharedOnCopy):
    """One disk in one image: its tracked corner, or why it was not found."""

    found: bool
    reason: str = ""
    # The tracked corner, pixel coordinates.
    corner_px: np.ndarray = dc.field(default_factory=lambda: np.full(2, np.nan))
    # The face's four corners from four fitted edges (TL, TR, BR, BL), px.
    quad_px: np.ndarray = dc.field(default_factory=lambda: np.full((4, 2), np.nan))
    # Bounding box of the face's blob (x0, y0, x1, y1), px.
    bbox_px: tuple = (0, 0, 0, 0)
    # Square root of the face's apparent area, px: the zoom-factor measure.
    size_px: float = float("nan")
    # Vertical extent of the face's right edge, px (a rigid edge seen by both
    # cameras: the common vertical scale of the rsd).
    right_edge_height_px: float = float("nan")
    # RMS distance of the corner's edge points from their fitted lines, px.
    edge_fit_rms_px: float = float("nan")


def face_ness(rgb: np.ndarray, channel: int) -> np.ndarray:
    """The dominant channel minus the larger of the other two, clipped at 0
    (float32, 0-255)."""
    others = [i for i in range(3) if i != channel]
    rgb = np.ascontiguousarray(rgb)
    dominant = np.ascontiguousarray(rgb[:, :, channel])
    rest = cv2.max(np.ascontiguousarray(rgb[:, :, others[0]]),
                   np.ascontiguousarray(rgb[:, :, others[1]]))
    return cv2.subtract(dominant, rest).astype(np.float32)  # saturates at 0


def order_quad(points: np.ndarray) -> np.ndarray:
    """Four points as (TL, TR, BR, BL) of a roughly upright quadrilateral."""
    p = np.asarray(points, float).reshape(-1, 2)
    s, d = p.sum(axis=1), p[:, 0] - p[:, 1]
    return p[[s.argmin(), d.argmax(), s.argmax(), d.argmin()]]


@dc.dataclass(frozen=True)
class FaceBlob:
    """A disk face found in an image: its outline polygon (convex, image
    order) and whether the image border cuts it."""

    polygon: np.ndarray
    cut_by_border: bool
    area_px: float
    # Bounding box (x0, y0, x1, y1) in image pixels, inclusive.
    bbox_px: tuple = (0, 0, 0, 0)


def detect_face(face: np.ndarray, appearance: DiskAppearance, config: TrackerConfig,
                region: PixelWindow | None = None,
                image_size: tuple[int, int] | None = None) -> tuple[FaceBlob | None, str]:
    """The largest blob of face pixels, or None and the reason: not_found,
    too_small, ambiguous (two similar blobs), occluded (the outline is not a
    convex quadrilateral, border cuts aside) or outside_search_region.

    ``face`` is the face-ness of the whole image, or of ``region`` of an image
    of ``image_size = (width, height)``; the polygon is in image pixels.
    """
    crop_h, crop_w = face.shape
    x0, y0 = (region.x0, region.y0) if region is not None else (0, 0)
    width, height = image_size if image_size is not None else (crop_w, crop_h)
    mask = (face > appearance.threshold).astype(np.uint8)
    count, labels, stats, _ = cv2.connectedComponentsWithStats(mask, connectivity=8)
    if count <= 1:
        return None, "not_found"
    areas = stats[1:, cv2.CC_STAT_AREA]
    order = np.argsort(areas)[::-1]
    best = order[0] + 1
    if areas[order[0]] < config.min_area_px:
        return None, "too_small"
    if len(order) > 1 and areas[order[1]] > 0.3 * areas[order[0]]:
        return None, "ambiguous"
    left, top = stats[best, cv2.CC_STAT_LEFT], stats[best, cv2.CC_STAT_TOP]
    right = left + stats[best, cv2.CC_STAT_WIDTH] - 1
    bottom = top + stats[best, cv2.CC_STAT_HEIGHT] - 1
    cut = bool(left + x0 <= 0 or top + y0 <= 0 or right + x0 >= width - 1
               or bottom + y0 >= height - 1)
    if not cut and (left <= 0 or top <= 0 or right >= crop_w - 1 or bottom >= crop_h - 1):
        # Cut by the search region, not by the image: search the whole image.
        return None, "outside_search_region"
    contours, _ = cv2.findContours((labels == best).astype(np.uint8), cv2.RETR_EXTERNAL,
                                   cv2.CHAIN_APPROX_NONE)
    contour = max(contours, key=cv2.contourArea)
    hull = cv2.convexHull(contour)
    polygon = cv2.approxPolyDP(hull, 0.03 * cv2.arcLength(hull, True), True).reshape(-1, 2)
    polygon = polygon.astype(float) + np.array([x0, y0])
    if not cut:
        if len(polygon) != 4:
            return None, "occluded"
        # A face cut by something in front of it is not the full quadrilateral.
        if cv2.contourArea(contour) < 0.93 * cv2.contourArea(polygon.astype(np.float32)):
            return None, "occluded"
    return FaceBlob(polygon=polygon, cut_by_border=cut, area_px=float(cv2.contourArea(contour)),
                    bbox_px=(int(left + x0), int(top + y0), int(right + x0),
                             int(bottom + y0))), ""


def corner_and_neighbours(polygon: np.ndarray, corner: str) -> tuple[np.ndarray, np.ndarray,
                                                                     np.ndarray]:
    """The polygon vertex that is the named corner of an upright face, and
    the vertices before and after it (along its two edges)."""
    direction = {"top_left": (-1, -1), "top_right": (1, -1), "bottom_right": (1, 1),
                 "bottom_left": (-1, 1)}[corner]
    i = int(np.argmax(polygon @ np.array(direction, float)))
    n = len(polygon)
    return polygon[i], polygon[(i - 1) % n], polygon[(i + 1) % n]


def _bilinear(image: np.ndarray, u: np.ndarray, v: np.ndarray) -> np.ndarray:
    return cv2.remap(image, u.astype(np.float32), v.astype(np.float32),
                     interpolation=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)


def edge_points(face: np.ndarray, start: np.ndarray, direction: np.ndarray,
                outward: np.ndarray, distances: np.ndarray, config: TrackerConfig) -> np.ndarray:
    """Sub-pixel points of a straight face edge.

    At each distance along ``direction`` from ``start`` a profile is taken
    along ``outward`` (unit normal pointing off the face). With the face-ness
    levels inside (a) and outside (b) read off the profile's ends, the edge's
    offset is the integral of the coverage (f - b) / (a - b) across the
    profile, exact for an area-integrated step edge. Returns (N, 2) points.
    """
    half = config.profile_half_width_px
    step = 0.125
    # Samples at the centres of equal cells, so the coverage sum over the
    # core (-half, half) is a midpoint-rule integral with no end bias.
    k = -half - 1.0 + (np.arange(int(round((2 * half + 2.0) / step))) + 0.5) * step
    centres = start[None, :] + distances[:, None] * direction[None, :]
    u = centres[:, 0:1] + k[None, :] * outward[0]
    v = centres[:, 1:2] + k[None, :] * outward[1]
    profile = _bilinear(face, u, v)
    inside = profile[:, k < -half].mean(axis=1)
    outside = profile[:, k > half].mean(axis=1)
    contrast = inside - outside
    core = (k > -half) & (k < half)
    with np.errstate(divide="ignore", invalid="ignore"):
        coverage = np.clip((profile[:, core] - outside[:, None]) / contrast[:, None], 0.0, 1.0)
    offset = -half + coverage.sum(axis=1) * step
    good = contrast > config.min_edge_contrast
    return centres[good] + offset[good, None] * outward[None, :]


def fit_line(points: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """Robust line through 2D points: (point on it, unit direction, RMS
    distance of the points from it)."""
    vx, vy, x, y = cv2.fitLine(points.astype(np.float32), cv2.DIST_HUBER, 0, 0.01, 0.01).ravel()
    direction = np.array([vx, vy], float)
    origin = np.array([x, y], float)
    normal = np.array([-direction[1], direction[0]])
    rms = float(np.sqrt(np.mean(((points - origin) @ normal) ** 2)))
    return origin, direction, rms


def intersect_lines(a: tuple, b: tuple) -> np.ndarray:
    (pa, da), (pb, db) = a[:2], b[:2]
    t = np.linalg.solve(np.column_stack([da, -db]), pb - pa)
    return pa + t[0] * da


def _outward(edge_dir: np.ndarray, towards_face: np.ndarray) -> np.ndarray:
    normal = np.array([-edge_dir[1], edge_dir[0]])
    return -normal if normal @ towards_face > 0 else normal


def fit_corner(face: np.ndarray, corner: np.ndarray, neighbours: tuple[np.ndarray, np.ndarray],
               inside: np.ndarray, config: TrackerConfig) -> tuple[np.ndarray, float]:
    """Refines a corner as the intersection of the two straight edges that
    leave it towards ``neighbours`` (points along each edge), each fitted to
    edge points sampled from ``edge_start_fraction`` of the edge's length out
    to ``edge_end_fraction`` of it or ``edge_max_length_px``. ``inside`` is a
    point on the face. Returns the corner and the RMS line-fit residual."""
    lines, residuals = [], []
    for neighbour in neighbours:
        length = np.linalg.norm(neighbour - corner)
        direction = (neighbour - corner) / length
        d0 = config.edge_start_fraction * length
        d1 = min(config.edge_end_fraction * length, config.edge_max_length_px)
        if d1 - d0 < 4.0:
            raise ValueError("edge too short between the rounded tip and the window's end")
        outward = _outward(direction, inside - corner)
        points = edge_points(face, corner, direction, outward, np.arange(d0, d1, 0.5), config)
        if len(points) < 6:
            raise ValueError("too few edge points")
        line = fit_line(points)
        lines.append(line)
        residuals.append(line[2])
    return intersect_lines(lines[0], lines[1]), float(np.sqrt(np.mean(np.square(residuals))))


def fit_quad(face: np.ndarray, quad: np.ndarray, config: TrackerConfig) -> np.ndarray:
    """The face's four corners from four edge lines fitted over the middle
    of each edge (15-85 %)."""
    lines = []
    centre = quad.mean(axis=0)
    for i in range(4):
        a, b = quad[i], quad[(i + 1) % 4]
        length = np.linalg.norm(b - a)
        direction = (b - a) / length
        outward = _outward(direction, centre - a)
        points = edge_points(face, a, direction, outward,
                             np.arange(0.15 * length, 0.85 * length, 2.0), config)
        if len(points) < 6:
            raise ValueError("too few edge points")
        lines.append(fit_line(points))
    return np.array([intersect_lines(lines[(i - 1) % 4], lines[i]) for i in range(4)])


def _search_region(previous: DiskObservation, config: TrackerConfig, width: int,
                   height: int) -> PixelWindow | None:
    x0, y0, x1, y1 = previous.bbox_px
    m = config.search_margin_px
    return PixelWindow(x0 - m, y0 - m, x1 - x0 + 1 + 2 * m,
                       y1 - y0 + 1 + 2 * m).clipped(width, height)


def observe_disk(rgb: np.ndarray, appearance: DiskAppearance, config: TrackerConfig,
                 previous: DiskObservation | None = None) -> DiskObservation:
    """Finds and measures one disk: its face (searched in a region around the
    previous observation first, then in the whole image), its sub-pixel
    corner and, when the whole face is in view, its fitted quad, size and
    right-edge height."""
    height, width = rgb.shape[:2]
    blob, reason, region = None, "not_found", None
    if previous is not None and previous.found:
        region = _search_region(previous, config, width, height)
        if region is not None:
            face = face_ness(rgb[region.y0:region.y0 + region.height,
                                 region.x0:region.x0 + region.width], appearance.channel)
            blob, reason = detect_face(face, appearance, config, region, (width, height))
    if blob is None:
        region = PixelWindow(0, 0, width, height)
        face = face_ness(rgb, appearance.channel)
        blob, reason = detect_face(face, appearance, config)
    if blob is None:
        return DiskObservation(found=False, reason=reason)
    offset = np.array([region.x0, region.y0], float)
    polygon = blob.polygon - offset
    corner, before, after = corner_and_neighbours(polygon, appearance.corner)
    margin = config.profile_half_width_px + 2
    corner_in_image = corner + offset
    if not (margin <= corner_in_image[0] <= width - 1 - margin
            and margin <= corner_in_image[1] <= height - 1 - margin):
        return DiskObservation(found=False, reason="out_of_view")
    inside = polygon.mean(axis=0)
    quad = np.full((4, 2), np.nan)
    try:
        if not blob.cut_by_border:
            quad = fit_quad(face, order_quad(polygon), config)
            index = CORNER_INDEX[appearance.corner]
            corner, before, after = quad[index], quad[(index - 1) % 4], quad[(index + 1) % 4]
        else:
            # The outline of a face cut by the border is only the coarse
            # polygon of its hull (a few px off the edges): find the edges
            # with profiles three times as wide first.
            wide = dc.replace(config, profile_half_width_px=3 * config.profile_half_width_px)
            corner, _ = fit_corner(face, corner, (before, after), inside, wide)
        corner, rms = fit_corner(face, corner, (before, after), inside, config)
        # Once more, from the refined corner (truer edge directions).
        corner, rms = fit_corner(face, corner, (before, after), inside, config)
    except (ValueError, np.linalg.LinAlgError):
        return DiskObservation(found=False, reason="ambiguous")
    complete = bool(np.all(np.isfinite(quad)))
    quad = quad + offset
    return DiskObservation(
        found=True, corner_px=corner + offset, quad_px=quad, bbox_px=blob.bbox_px,
        size_px=float(np.sqrt(cv2.contourArea(quad.astype(np.float32)))) if complete
        else float("nan"),
        right_edge_height_px=float(quad[BOTTOM_RIGHT, 1] - quad[TOP_RIGHT, 1]) if complete
        else float("nan"),
        edge_fit_rms_px=rms)


@dc.dataclass(frozen=True)
class CameraObservation(SharedOnCopy):
    """Both disks in one camera's frame."""

    time_s: float
    principal_point_px: np.ndarray
    target: DiskObservation
    reference: DiskObservation

    @property
    def valid(self) -> bool:
        return self.target.found and self.reference.found

    @property
    def reason(self) -> str:
        """Why the observation is not valid ('' when it is)."""
        missing = [f"{name} {disk.reason}" for name, disk in
                   (("target", self.target), ("reference", self.reference)) if not disk.found]
        return "; ".join(missing)

    @property
    def target_uv(self) -> np.ndarray:
        """The target's top-right corner relative to the principal point, px."""
        return self.target.corner_px - self.principal_point_px

    @property
    def reference_uv(self) -> np.ndarray:
        """The reference's bottom-left corner relative to the principal point, px."""
        return self.reference.corner_px - self.principal_point_px


def no_observation(principal_point_px: np.ndarray, reason: str = "no_image") -> CameraObservation:
    missing = DiskObservation(found=False, reason=reason)
    return CameraObservation(time_s=float("nan"), principal_point_px=principal_point_px,
                             target=missing, reference=missing)


def observe_image(rgb: np.ndarray, time_s: float, principal_point_px: np.ndarray,
                  config: TrackerConfig,
                  previous: CameraObservation | None = None) -> CameraObservation:
    """Tracks both disks in one image (near their previous positions first).
    The disks are told apart by colour, so their corners cannot swap."""
    return CameraObservation(
        time_s=time_s, principal_point_px=principal_point_px,
        target=observe_disk(rgb, TARGET, config, previous.target if previous else None),
        reference=observe_disk(rgb, REFERENCE, config,
                               previous.reference if previous else None))


def tracker_config_for(min_area_px: float, window_half_size_px: int) -> TrackerConfig:
    """The tracker's configuration for a scenario's perception settings: edges
    are fitted out to where the finely integrated windows still hold their
    profiles (the camera integrates each corner's edges out to
    ``edge_max_length_px`` plus the profiles' half-width and a margin)."""
    config = TrackerConfig(min_area_px=min_area_px)
    reach = window_half_size_px - config.profile_half_width_px - 3.0
    return dc.replace(config, edge_max_length_px=float(max(reach, 8.0)))

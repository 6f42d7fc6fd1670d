"""Pictures for people: a camera frame with what the tracker saw drawn on it."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from activeeye_drake.rig.corner_tracking import CameraObservation, DiskObservation
from activeeye_drake.rig.sensor import PixelWindow


# The colours the overlay draws each disk's fitted outline and corner in.
TARGET_COLOUR = (0, 255, 255)      # cyan, on the blue target disk
REFERENCE_COLOUR = (0, 255, 0)     # green, on the red reference disk the arm holds
WINDOW_COLOUR = (255, 220, 0)      # the finely integrated windows
TRAIL_COLOUR = (255, 0, 255)       # magenta, a moving target corner's path
LEGEND_ROW_PX = 18


def draw_tracking(rgb: np.ndarray, observation: CameraObservation,
                  windows: tuple[PixelWindow, ...] = (),
                  trail_px: np.ndarray | None = None) -> np.ndarray:
    """RGB copy of ``rgb`` with the finely integrated windows (yellow) and
    each disk's fitted face outline and tracked corner (a cross), and a
    moving target's path (``trail_px``, N x 2 pixels) over them; no
    text (see :func:`tracking_legend`), so nothing in the view is covered."""
    image = np.ascontiguousarray(rgb).copy()
    for w in windows:
        cv2.rectangle(image, (w.x0, w.y0), (w.x0 + w.width - 1, w.y0 + w.height - 1),
                      WINDOW_COLOUR, 1)
    for disk, colour in ((observation.target, TARGET_COLOUR),
                         (observation.reference, REFERENCE_COLOUR)):
        if disk.found:
            _draw_disk(image, disk, colour)
    # Last, so a path along the target's own edge (a target moving along
    # its face) is not hidden under that edge's outline.
    return image if trail_px is None else _draw_trail(image, trail_px)


def tracking_legend(observation: CameraObservation, width_px: int, title: str = "",
                    windows: int = 0, trail: bool = False) -> np.ndarray:
    """A dark strip to go under a view: which disk is which, in the colours
    the overlay draws them in, and each tracked corner in pixels from the
    image centre (u right, v down), or why it was not tracked; with
    ``windows`` drawn, what their rectangles are; ``title`` (the camera) at
    its right end; with ``trail``, what the magenta path is."""
    rows = []
    for label, disk, colour in (("target (blue disk)", observation.target, TARGET_COLOUR),
                                ("reference (red disk, held by the arm)", observation.reference,
                                 REFERENCE_COLOUR)):
        if disk.found:
            u, v = disk.corner_px - observation.principal_point_px
            rows.append((f"{label}: corner ({u:+.2f}, {v:+.2f}) px", colour))
        else:
            rows.append((f"{label}: {disk.reason}", colour))
    if windows:
        rows.append((f"yellow: the {windows} windows rendered finely (the pixels integrated) "
                     "around the tracked edges", WINDOW_COLOUR))
    if trail:
        rows.append(("magenta: the target corner's true path so far", TRAIL_COLOUR))
    strip = np.full((len(rows) * LEGEND_ROW_PX + 6, width_px, 3), 24, np.uint8)
    for i, (text, colour) in enumerate(rows):
        cv2.putText(strip, text, (8, LEGEND_ROW_PX * (i + 1)), cv2.FONT_HERSHEY_SIMPLEX, 0.45,
                    colour, 1, cv2.LINE_AA)
    if title:
        (w, _), _ = cv2.getTextSize(title, cv2.FONT_HERSHEY_SIMPLEX, 0.55, 1)
        cv2.putText(strip, title, (width_px - w - 8, LEGEND_ROW_PX), cv2.FONT_HERSHEY_SIMPLEX,
                    0.55, (255, 255, 255), 1, cv2.LINE_AA)
    return strip


def annotated_view(rgb: np.ndarray, observation: CameraObservation,
                   windows: tuple[PixelWindow, ...] = (), title: str = "",
                   trail_px: np.ndarray | None = None) -> np.ndarray:
    """The view with its overlay, its legend strip underneath."""
    image = draw_tracking(rgb, observation, windows, trail_px)
    return np.vstack([image, tracking_legend(observation, image.shape[1], title,
                                             len(windows), _drawn_path(trail_px))])


def _draw_disk(image: np.ndarray, disk: DiskObservation, colour) -> None:
    scale = 16  # sub-pixel drawing: cv2 shift of 4 bits
    if np.all(np.isfinite(disk.quad_px)):
        cv2.polylines(image, [np.round(disk.quad_px * scale).astype(np.int32)], True, colour,
                      1, cv2.LINE_AA, shift=4)
    c = np.round(disk.corner_px * scale).astype(int)
    for d in ((8, 0), (0, 8)):
        a = (c[0] - d[0] * scale, c[1] - d[1] * scale)
        b = (c[0] + d[0] * scale, c[1] + d[1] * scale)
        cv2.line(image, a, b, colour, 1, cv2.LINE_AA, shift=4)


def _finite_points(points_px) -> np.ndarray:
    """The N x 2 pixels of a path without its NaN points (behind the camera)."""
    points = np.asarray(points_px, float).reshape(-1, 2)
    return points[np.all(np.isfinite(points), axis=1)]


def _drawn_path(points_px: np.ndarray | None) -> bool:
    """Whether a path spans a pixel or more (a still target's does not)."""
    if points_px is None:
        return False
    points = _finite_points(points_px)
    return len(points) >= 2 and float(np.ptp(points, axis=0).max()) >= 1.0


def _draw_trail(image: np.ndarray, points_px: np.ndarray) -> np.ndarray:
    """``image`` with a path drawn through ``points_px`` (pixel-centre
    coordinates) in place."""
    points = _finite_points(points_px)
    if len(points) >= 2:
        cv2.polylines(image, [np.round(points).astype(np.int32).reshape(-1, 1, 2)], False,
                      TRAIL_COLOUR, 2, cv2.LINE_AA)
    return image


def write_camera_images(rig, root_context, directory, trail=None) -> list[Path]:
    """Each camera's view, and the same with what its tracker saw in its last
    frame, as PNG files in ``directory``; returns their paths. The view is
    rendered whole now (a captured frame may hold only the tracked regions),
    from the state the last frame was taken in or a later one. ``trail``,
    ``trail(root_context, camera)``, gives a moving target's path to draw."""
    from activeeye_drake.rig.scene import CAMERA_NAMES
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    written = []
    for name in CAMERA_NAMES:
        frame = rig.camera_frame(root_context, name)
        if not frame.captured:
            continue
        observation = rig.diagram.GetOutputPort(f"{name}.observation").Eval(
            rig.diagram.GetMyContextFromRoot(root_context))
        camera = rig.cameras[name]
        rgb = camera.render(camera.GetMyContextFromRoot(root_context), full_frame=True).rgb
        for suffix, image in (("", rgb),
                              ("_tracked", annotated_view(
                                  rgb, observation, frame.windows, name.replace("_", " "),
                                  None if trail is None else trail(root_context, name)))):
            path = directory / f"{name}{suffix}.png"
            cv2.imwrite(str(path), np.ascontiguousarray(image[:, :, ::-1]))
            written.append(path)
    return written

"""Pictures for people: a camera frame with what the tracker saw drawn on it."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from activeeye_drake.corner_tracking import CameraObservation, DiskObservation
from activeeye_drake.sensor import PixelWindow


def draw_tracking(rgb: np.ndarray, observation: CameraObservation,
                  windows: tuple[PixelWindow, ...] = ()) -> np.ndarray:
    """RGB copy of ``rgb`` with the finely integrated windows (yellow), each
    disk's fitted face outline and its tracked corner (a cross), and why a
    disk was not tracked."""
    image = np.ascontiguousarray(rgb).copy()
    for w in windows:
        cv2.rectangle(image, (w.x0, w.y0), (w.x0 + w.width - 1, w.y0 + w.height - 1),
                      (255, 220, 0), 1)
    lines = []
    for name, disk, colour in (("target", observation.target, (0, 255, 255)),
                               ("reference", observation.reference, (0, 255, 0))):
        if not disk.found:
            lines.append(f"{name}: {disk.reason}")
            continue
        _draw_disk(image, disk, colour)
        u, v = disk.corner_px - observation.principal_point_px
        lines.append(f"{name} corner ({u:+.2f}, {v:+.2f}) px")
    for i, text in enumerate(lines):
        cv2.putText(image, text, (8, 18 + 16 * i), cv2.FONT_HERSHEY_SIMPLEX, 0.45,
                    (255, 255, 255), 1, cv2.LINE_AA)
    return image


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


def write_camera_images(rig, root_context, directory) -> list[Path]:
    """Each camera's view, and the same with what its tracker saw in its last
    frame, as PNG files in ``directory``; returns their paths. The view is
    rendered whole now (a captured frame may hold only the tracked regions),
    from the state the last frame was taken in or a later one."""
    from activeeye_drake.scene import CAMERA_NAMES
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
                              ("_tracked", draw_tracking(rgb, observation, frame.windows))):
            path = directory / f"{name}{suffix}.png"
            cv2.imwrite(str(path), np.ascontiguousarray(image[:, :, ::-1]))
            written.append(path)
    return written

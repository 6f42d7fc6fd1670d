"""A trial as people watch it: both cameras side by side, one frame per look,
with the tracking overlay and the servo's state, written as MP4 (OpenCV's
VideoWriter) or GIF (Pillow)."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from activeeye_drake.rig.corner_tracking import CameraObservation
from activeeye_drake.views.overlay import annotated_view
from activeeye_drake.rig.sensor import PixelWindow

VIDEO_SUFFIXES = (".mp4", ".gif")


# The caption bar's second line: what the first line's numbers are.
CAPTION_KEY = ("u = (u_t - u_f, v_t - v_f, rsd), px: target corner minus reference corner in "
               "the left image, and their relative stereo disparity (eq. 1); f: focal length")


def look_frame(left_rgb: np.ndarray, right_rgb: np.ndarray,
               observations: tuple[CameraObservation, CameraObservation],
               windows: tuple[tuple[PixelWindow, ...], tuple[PixelWindow, ...]],
               caption: str,
               trails: tuple[np.ndarray | None, np.ndarray | None] = (None, None)) -> np.ndarray:
    """One video frame (RGB): the left and right views, each with what its
    tracker saw drawn on it (and a moving target's path, ``trails``) and its
    legend underneath, side by side over a caption bar (the look, and a key
    to its numbers)."""
    views = [annotated_view(rgb, observation, w, f"{name} camera", trail)
             for rgb, observation, w, name, trail
             in zip((left_rgb, right_rgb), observations, windows, ("left", "right"),
                    trails)]
    row = np.hstack([views[0], np.full((views[0].shape[0], 4, 3), 40, np.uint8), views[1]])
    bar = np.full((46, row.shape[1], 3), 24, np.uint8)
    cv2.putText(bar, caption, (8, 19), cv2.FONT_HERSHEY_SIMPLEX, 0.55, (255, 255, 255), 1,
                cv2.LINE_AA)
    cv2.putText(bar, CAPTION_KEY, (8, 38), cv2.FONT_HERSHEY_SIMPLEX, 0.42, (190, 190, 190), 1,
                cv2.LINE_AA)
    return np.vstack([row, bar])


def look_caption(look: int, time_s: float, stage: str, u_px, focal_mm: float) -> str:
    """``look 7  t 1.84 s  approach  u (+12.31, -3.02, +40.77) px  f 25.0 mm``."""
    error = ("u " + "(" + ", ".join(f"{x:+.2f}" for x in u_px) + ") px"
             if u_px is not None and np.all(np.isfinite(u_px)) else "u not measured")
    return f"look {look}  t {time_s:.2f} s  {stage}  {error}  f {focal_mm:.1f} mm"


def write_video(frames: list[np.ndarray], path: Path, fps: float = 3.0) -> Path:
    """Writes RGB frames as MP4 (``mp4v``) or GIF, by ``path``'s suffix."""
    path = Path(path)
    if not frames:
        raise ValueError(f"no frames to write to {path}")
    path.parent.mkdir(parents=True, exist_ok=True)
    suffix = path.suffix.lower()
    if suffix == ".mp4":
        height, width = frames[0].shape[:2]
        writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"mp4v"), fps,
                                 (width, height))
        if not writer.isOpened():
            raise RuntimeError(f"OpenCV cannot write MP4 to {path}")
        for frame in frames:
            writer.write(np.ascontiguousarray(frame[:, :, ::-1]))
        writer.release()
    elif suffix == ".gif":
        from PIL import Image
        images = [Image.fromarray(frame).convert("P", palette=Image.ADAPTIVE, colors=128)
                  for frame in frames]
        images[0].save(path, save_all=True, append_images=images[1:],
                       duration=int(round(1000 / fps)), loop=0)
    else:
        raise ValueError(f"{path}: a video is .mp4 or .gif")
    return path

"""Shared helpers of the rig tests: posing the rig in a context, rendering on
demand, and a deliberately simple corner detector written independently of
the package (colour threshold, integer edge positions, least-squares lines)."""

from __future__ import annotations

import numpy as np

from activeeye_drake.diagram import Rig

# The disks' face colours in models/*.sdf, as the test knows them.
TARGET_RGB = np.array([0.10, 0.25, 0.85])
REFERENCE_RGB = np.array([0.85, 0.12, 0.10])


def set_lens(rig: Rig, root_context, camera: str, focal_length_mm: float) -> None:
    lens = rig.lenses[camera]
    lens.GetMyMutableContextFromRoot(root_context).SetDiscreteState([focal_length_mm])


def set_pan_tilt(rig: Rig, root_context, camera: str, pan: float, tilt: float) -> None:
    plant_context = rig.plant.GetMyMutableContextFromRoot(root_context)
    rig.plant.SetPositions(plant_context, rig.models.pan_tilt[camera], [pan, tilt])


def set_iiwa(rig: Rig, root_context, q: np.ndarray) -> None:
    plant_context = rig.plant.GetMyMutableContextFromRoot(root_context)
    rig.plant.SetPositions(plant_context, rig.models.iiwa, q)


def render(rig: Rig, root_context, camera: str):
    system = rig.cameras[camera]
    return system.render(system.GetMyContextFromRoot(root_context))


def face_mask(rgb: np.ndarray, colour: np.ndarray) -> np.ndarray:
    """Pixels of a disk's *face*: its hue, and bright (the edge strips, lit
    at a grazing angle, are several times darker)."""
    c = rgb.astype(float) / 255.0
    main = int(np.argmax(colour))
    others = [i for i in range(3) if i != main]
    return (c[:, :, main] > 0.55) & np.all(c[:, :, [main]] - c[:, :, others] > 0.35, axis=2)


def _fit_line(points: np.ndarray) -> tuple[np.ndarray, float]:
    """Least-squares line n.x = d through 2D points (total least squares)."""
    centre = points.mean(axis=0)
    _, _, vt = np.linalg.svd(points - centre)
    normal = vt[-1]
    return normal, float(normal @ centre)


def _intersect(line_a, line_b) -> np.ndarray:
    (na, da), (nb, db) = line_a, line_b
    return np.linalg.solve(np.vstack([na, nb]), np.array([da, db]))


def detect_corner(mask: np.ndarray, corner: str) -> np.ndarray:
    """Corner of the largest blob's outline, as the intersection of two edge
    lines fitted to the middle 60 % of each edge. ``corner`` is 'top_right' or
    'bottom_left'. Edge positions are integer crossings of the 50 % threshold,
    placed half a pixel outside the first inside pixel (unbiased)."""
    rows, cols = np.nonzero(mask)
    if rows.size < 50:
        raise AssertionError("disk not found in the image")
    c0, c1 = cols.min(), cols.max()
    r0, r1 = rows.min(), rows.max()
    col_span = np.arange(int(c0 + 0.2 * (c1 - c0)), int(c0 + 0.8 * (c1 - c0)) + 1)
    row_span = np.arange(int(r0 + 0.2 * (r1 - r0)), int(r0 + 0.8 * (r1 - r0)) + 1)
    horizontal, vertical = [], []
    for c in col_span:
        inside = np.nonzero(mask[:, c])[0]
        if inside.size:
            v = inside.min() - 0.5 if corner == "top_right" else inside.max() + 0.5
            horizontal.append((c, v))
    for r in row_span:
        inside = np.nonzero(mask[r, :])[0]
        if inside.size:
            u = inside.max() + 0.5 if corner == "top_right" else inside.min() - 0.5
            vertical.append((u, r))
    return _intersect(_fit_line(np.array(horizontal, float)),
                      _fit_line(np.array(vertical, float)))

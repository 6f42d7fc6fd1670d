"""Shared helpers of the rig tests: posing the rig in a context, rendering on
demand, and a deliberately simple corner detector written independently of
the package (colour threshold, integer edge positions, least-squares lines)."""

from __future__ import annotations

import numpy as np
from pydrake.math import RigidTransform, RollPitchYaw

from activeeye_drake.rig_diagram import Rig
from activeeye_drake.rig.scene import CAMERA_NAMES

# The disks' face colours in models/*.sdf, as the test knows them.
TARGET_RGB = np.array([0.10, 0.25, 0.85])
REFERENCE_RGB = np.array([0.85, 0.12, 0.10])


def set_lens(rig: Rig, root_context, camera: str, focal_length_mm: float) -> None:
    lens = rig.lenses[camera]
    lens.GetMyMutableContextFromRoot(root_context).SetDiscreteState([focal_length_mm])


def set_pan_tilt(rig: Rig, root_context, camera: str, pan: float, tilt: float) -> None:
    plant_context = rig.plant.GetMyMutableContextFromRoot(root_context)
    rig.plant.SetPositions(plant_context, rig.models.pan_tilt[camera], [pan, tilt])


def set_arm(rig: Rig, root_context, q: np.ndarray) -> None:
    plant_context = rig.plant.GetMyMutableContextFromRoot(root_context)
    rig.plant.SetPositions(plant_context, rig.models.arm, q)


def move_target(trial, context, shift) -> None:
    """Moves the target disk by ``shift`` (m, world frame) in a trial context."""
    plant = trial.rig.plant
    plant_context = plant.GetMyMutableContextFromRoot(context)
    body = plant.GetBodyByName("target_disk")
    X = plant.GetFreeBodyPose(plant_context, body)
    plant.SetFreeBodyPose(plant_context, body,
                          RigidTransform(X.rotation(), X.translation() + shift))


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


def random_pose(rig: Rig, context, rng: np.random.Generator,
                focal_range_mm: tuple[float, float] = (22.0, 28.0)) -> None:
    """Random arm (+-1.5 deg a joint), target (+-30 mm, +-8 deg), head
    (+-1.5 deg pan and tilt) and focal length about the default scene."""
    plant = rig.plant
    plant_context = plant.GetMyMutableContextFromRoot(context)
    q0 = rig.models.arm_model.q0.copy()
    set_arm(rig, context, q0 + np.radians(rng.uniform(-1.5, 1.5, 7)))
    X_WT = RigidTransform(RollPitchYaw(np.radians(rng.uniform(-8, 8, 3))),
                          np.array(rig.scenario.target_disk_pose.xyz_m)
                          + rng.uniform(-0.03, 0.03, 3))
    plant.SetFreeBodyPose(plant_context, plant.GetBodyByName("target_disk"), X_WT)
    default = plant.CreateDefaultContext()
    for camera in CAMERA_NAMES:
        pan, tilt = plant.GetPositions(default, rig.models.pan_tilt[camera])
        set_pan_tilt(rig, context, camera, pan + np.radians(rng.uniform(-1.5, 1.5)),
                     tilt + np.radians(rng.uniform(-1.5, 1.5)))
        set_lens(rig, context, camera, rng.uniform(*focal_range_mm))


def random_tracking_view(rig: Rig, context, rng: np.random.Generator) -> None:
    """A random view for tracking accuracy: arm and target as random_pose, a
    focal length in 25-45 mm, and each camera turned (with +-0.5 deg jitter)
    towards the midpoint of the two corners, so that both are in view."""
    from activeeye_drake.rig.optics import pan_tilt_towards
    from activeeye_drake.rig.scene import TILT_AXIS_HEIGHT_M
    random_pose(rig, context, rng, focal_range_mm=(25.0, 45.0))
    plant = rig.plant
    plant_context = plant.GetMyContextFromRoot(context)
    midpoint = 0.5 * sum(plant.GetFrameByName(name).CalcPoseInWorld(plant_context).translation()
                         for name in ("target_corner", "reference_corner"))
    for camera in CAMERA_NAMES:
        X_WU = plant.GetFrameByName("base", rig.models.pan_tilt[camera]).CalcPoseInWorld(
            plant_context)
        pan, tilt = pan_tilt_towards(X_WU.inverse() @ midpoint, TILT_AXIS_HEIGHT_M)
        set_pan_tilt(rig, context, camera, pan + np.radians(rng.uniform(-0.5, 0.5)),
                     tilt + np.radians(rng.uniform(-0.5, 0.5)))


def track_twice(rig: Rig, context, camera: str, config=None):
    """What the tracker system does over two frames: a full-image detection
    in a frame without finely integrated windows, then a frame with the
    camera's windows at the corners, tracked from the first. Returns the
    second observation and its frame."""
    from activeeye_drake.rig.corner_tracking import TrackerConfig, observe_image
    config = config or TrackerConfig()
    system = rig.cameras[camera]
    camera_context = system.GetMyContextFromRoot(context)
    frame = system.render(camera_context, windows=())
    first = observe_image(frame.rgb, 0.0, frame.principal_point_px, config)
    frame = system.render(camera_context)
    return observe_image(frame.rgb, 0.0, frame.principal_point_px, config, first), frame

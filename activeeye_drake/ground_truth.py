"""Ground truth from the simulator's state: where a named frame projects in a
camera. For tests and scoring only; the method never calls it."""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import Context

from activeeye_drake.diagram import Rig
from activeeye_drake.optics import centred_from_pixel, project_points


def camera_pose_in_world(rig: Rig, root_context: Context, camera: str) -> np.ndarray:
    """4x4 pose X_WC of a camera's optical frame, from the plant state and the
    camera's mount parameter."""
    plant_context = rig.plant.GetMyContextFromRoot(root_context)
    tilt_body = rig.plant.GetBodyByName("tilt_link", rig.models.pan_tilt[camera])
    X_WT = rig.plant.EvalBodyPoseInWorld(plant_context, tilt_body)
    system = rig.cameras[camera]
    X_TC = system.GetMountPose(system.GetMyContextFromRoot(root_context))
    return (X_WT @ X_TC).GetAsMatrix4()


def camera_intrinsics(rig: Rig, root_context: Context, camera: str) -> np.ndarray:
    """K at the camera's current (true) focal length."""
    system = rig.cameras[camera]
    return system.intrinsics(system.GetMyContextFromRoot(root_context))


def frame_position_in_world(rig: Rig, root_context: Context, frame_name: str) -> np.ndarray:
    """Position (m) of a uniquely named plant frame in the world."""
    plant_context = rig.plant.GetMyContextFromRoot(root_context)
    frame = rig.plant.GetFrameByName(frame_name)
    return frame.CalcPoseInWorld(plant_context).translation()


def project_world_point(rig: Rig, root_context: Context, camera: str,
                        p_W: np.ndarray) -> np.ndarray:
    """Pixel coordinates (pixel-centre convention) of a world point in a camera
    at the current state and focal length."""
    return project_points(camera_intrinsics(rig, root_context, camera),
                          camera_pose_in_world(rig, root_context, camera), p_W)


def frame_pixel(rig: Rig, root_context: Context, camera: str, frame_name: str,
                centred: bool = True) -> np.ndarray:
    """Where the origin of a named plant frame projects in a camera: ``(u, v)``
    relative to the principal point (``centred=True``, the convention of every
    formula) or in raw pixel-centre coordinates."""
    uv = project_world_point(rig, root_context, camera,
                             frame_position_in_world(rig, root_context, frame_name))
    if not centred:
        return uv
    sensor = rig.scenario.sensor
    return centred_from_pixel(uv, sensor.width_px, sensor.height_px)

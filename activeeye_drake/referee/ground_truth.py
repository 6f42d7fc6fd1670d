"""Ground truth from the simulator's state: where a named frame projects in a
camera. For tests and scoring only; the method never calls it."""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import Context

from activeeye_drake.rig_diagram import Rig
from activeeye_drake.rig.optics import centred_from_pixel, project_points
from activeeye_drake.rig.pseudo_image import pseudo_image_vector, relative_stereo_disparity
from activeeye_drake.referee.teach_pendant import teach_pendant_reading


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


def teach_pendant_error_m(rig: Rig, root_context: Context) -> np.ndarray:
    """The error as the paper read it, by hand with the rounded corners
    touching (``teach_pendant.teach_pendant_reading``), robot frame, m."""
    plant = rig.plant
    plant_context = plant.GetMyContextFromRoot(root_context)
    corners = {}
    for body_name, frame_name in (("target_disk", "target_corner"),
                                  ("reference_disk", "reference_corner")):
        frame = plant.GetFrameByName(frame_name)
        X_WD = plant.EvalBodyPoseInWorld(plant_context, plant.GetBodyByName(body_name))
        corners[body_name] = (frame.CalcPoseInWorld(plant_context).translation(),
                              X_WD.rotation().matrix(),
                              frame.GetFixedPoseInBodyFrame().translation())
    return teach_pendant_reading(*corners["target_disk"], *corners["reference_disk"],
                                 rig.scenario.disk.corner_radius_mm / 1000.0)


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


def true_pseudo_image(rig: Rig, root_context: Context, p_W_target: np.ndarray,
                      p_W_reference: np.ndarray) -> np.ndarray:
    """The pseudo-image u (eq. 1) of two world points through the cameras'
    true projections at the current state and focal lengths, px."""
    return _pseudo_image_seen(_camera_views(rig, root_context), rig.scenario.sensor,
                              p_W_target, p_W_reference)


def _camera_views(rig: Rig, root_context: Context) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Each camera's K and X_WC now."""
    return {camera: (camera_intrinsics(rig, root_context, camera),
                     camera_pose_in_world(rig, root_context, camera))
            for camera in ("left_camera", "right_camera")}


def _pseudo_image_seen(views: dict, sensor, p_W_target: np.ndarray,
                       p_W_reference: np.ndarray) -> np.ndarray:
    centred = {}
    for camera, (K, X_WC) in views.items():
        for name, p in (("target", p_W_target), ("reference", p_W_reference)):
            uv = project_points(K, X_WC, np.asarray(p, float))
            centred[camera, name] = centred_from_pixel(uv, sensor.width_px, sensor.height_px)
    rsd = relative_stereo_disparity(
        centred["left_camera", "target"], centred["left_camera", "reference"],
        centred["right_camera", "target"], centred["right_camera", "reference"], 0.0)
    return pseudo_image_vector(centred["left_camera", "target"],
                               centred["left_camera", "reference"], rsd)


def true_jacobian(rig: Rig, root_context: Context, step_m: float = 1e-3) -> np.ndarray:
    """J_true of ``u = J (T - F)`` where the corners are now: central finite
    differences of :func:`true_pseudo_image` as the reference corner moves by
    ``step_m`` along each world axis (moving F by dF changes u by -J dF).
    A diagnostic for records and tests; the method never sees it."""
    T = frame_position_in_world(rig, root_context, "target_corner")
    F = frame_position_in_world(rig, root_context, "reference_corner")
    sensor = rig.scenario.sensor
    # F moved +step along X, Y, Z, then -step: each camera projects T and
    # the six at once.
    points = np.vstack([T, F + step_m * np.eye(3), F - step_m * np.eye(3)])
    seen = {camera: centred_from_pixel(project_points(K, X_WC, points), sensor.width_px,
                                       sensor.height_px)
            for camera, (K, X_WC) in _camera_views(rig, root_context).items()}
    left, right = seen["left_camera"], seen["right_camera"]
    u = [pseudo_image_vector(left[0], left[i], relative_stereo_disparity(
        left[0], left[i], right[0], right[i], 0.0)) for i in range(1, 7)]
    return np.column_stack([-(u[i] - u[i + 3]) / (2.0 * step_m) for i in range(3)])

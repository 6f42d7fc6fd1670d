"""Zoom and pan, measured in rendered images against the pinhole model."""

import numpy as np
import pytest
from pydrake.math import RigidTransform

from rig_helpers import TARGET_RGB, face_mask, render, set_lens, set_pan_tilt

PITCH_MM = 0.010  # the default sensor's pixel pitch


def blob_stats(mask: np.ndarray, principal_point: np.ndarray):
    rows, cols = np.nonzero(mask)
    centroid = np.array([cols.mean(), rows.mean()]) - principal_point
    return float(mask.sum()), centroid


def test_doubling_focal_length_doubles_apparent_size(rig):
    context = rig.diagram.CreateDefaultContext()
    camera = "left_camera"
    pp = rig.cameras[camera].principal_point()
    sizes, centroids = [], []
    for focal_mm in (20.0, 40.0):
        set_lens(rig, context, camera, focal_mm)
        area, centroid = blob_stats(face_mask(render(rig, context, camera).rgb, TARGET_RGB), pp)
        sizes.append(np.sqrt(area))
        centroids.append(centroid)
    assert sizes[1] / sizes[0] == pytest.approx(2.0, rel=0.01)
    # About the principal point: the disk's image moves away from it by 2x too.
    np.testing.assert_allclose(centroids[1], 2.0 * centroids[0], rtol=0.01, atol=0.5)


@pytest.mark.parametrize("delta_deg", [2.0, -3.5])
def test_pan_shifts_image_by_f_tan_delta(rig, delta_deg):
    # Level the camera and put the target on its optical axis, 2 m away: a pan
    # of delta about the (vertical) pan axis through the optical centre then
    # moves the target's image by f tan(delta) / pitch along u.
    context = rig.diagram.CreateDefaultContext()
    camera = "left_camera"
    plant = rig.plant
    plant_context = plant.GetMyMutableContextFromRoot(context)
    set_pan_tilt(rig, context, camera, 0.0, 0.0)
    X_WC = plant.GetBodyByName("tilt_link", rig.models.pan_tilt[camera]).EvalPoseInWorld(
        plant_context) @ rig.cameras[camera].GetMountPose(
            rig.cameras[camera].GetMyContextFromRoot(context))
    p_W = X_WC.translation() + 2.0 * X_WC.rotation().col(2)
    plant.SetFreeBodyPose(plant_context, plant.GetBodyByName("target_disk"),
                          RigidTransform(X_WC.rotation() @ _disk_facing_camera(), p_W))
    focal_mm = 25.0
    set_lens(rig, context, camera, focal_mm)
    pp = rig.cameras[camera].principal_point()
    _, before = blob_stats(face_mask(render(rig, context, camera).rgb, TARGET_RGB), pp)
    set_pan_tilt(rig, context, camera, np.radians(delta_deg), 0.0)
    _, after = blob_stats(face_mask(render(rig, context, camera).rgb, TARGET_RGB), pp)
    expected = focal_mm * np.tan(np.radians(delta_deg)) / PITCH_MM
    assert np.abs(before).max() < 1.0
    # Positive pan turns the camera to its left, so the scene moves right (+u).
    assert after[0] - before[0] == pytest.approx(expected, rel=0.01)
    assert after[1] - before[1] == pytest.approx(0.0, abs=0.5)


def _disk_facing_camera():
    """Rotation R_CD that turns the disk frame (+x out of the face, +z up) so
    that its face looks back along the camera's optical axis."""
    from pydrake.math import RotationMatrix
    # Columns: disk x = -camera z, disk y = camera x, disk z = -camera y.
    return RotationMatrix(np.array([[0.0, 1.0, 0.0], [0.0, 0.0, -1.0], [-1.0, 0.0, 0.0]]))

"""Rendered images against the ground-truth projection helper."""

import numpy as np
import pytest
from pydrake.math import RigidTransform, RollPitchYaw

from activeeye_drake.ground_truth import frame_pixel
from activeeye_drake.scene import CAMERA_NAMES
from rig_helpers import (REFERENCE_RGB, TARGET_RGB, detect_corner, face_mask, render,
                         set_iiwa, set_lens, set_pan_tilt)


def random_pose(rig, context, rng):
    plant = rig.plant
    plant_context = plant.GetMyMutableContextFromRoot(context)
    q0 = np.radians(rig.scenario.iiwa.q0_deg)
    set_iiwa(rig, context, q0 + np.radians(rng.uniform(-2.5, 2.5, 7)))
    X_WT = RigidTransform(RollPitchYaw(np.radians(rng.uniform(-8, 8, 3))),
                          np.array(rig.scenario.target_disk_pose.xyz_m)
                          + rng.uniform(-0.03, 0.03, 3))
    plant.SetFreeBodyPose(plant_context, plant.GetBodyByName("target_disk"), X_WT)
    default = plant.CreateDefaultContext()
    for camera in CAMERA_NAMES:
        pan, tilt = plant.GetPositions(default, rig.models.pan_tilt[camera])
        set_pan_tilt(rig, context, camera, pan + np.radians(rng.uniform(-1.5, 1.5)),
                     tilt + np.radians(rng.uniform(-1.5, 1.5)))
        set_lens(rig, context, camera, rng.uniform(22.0, 28.0))


@pytest.mark.parametrize("seed", range(4))
def test_disk_corners_render_where_ground_truth_projects(rig, seed):
    rng = np.random.default_rng(seed)
    context = rig.diagram.CreateDefaultContext()
    random_pose(rig, context, rng)
    checked = 0
    for camera in CAMERA_NAMES:
        rgb = render(rig, context, camera).rgb
        for frame_name, colour, corner in [("target_corner", TARGET_RGB, "top_right"),
                                           ("reference_corner", REFERENCE_RGB, "bottom_left")]:
            expected = frame_pixel(rig, context, camera, frame_name, centred=False)
            assert 10 < expected[0] < 630 and 10 < expected[1] < 470, (camera, frame_name)
            found = detect_corner(face_mask(rgb, colour), corner)
            assert np.abs(found - expected).max() < 1.0, (camera, frame_name, found, expected)
            checked += 1
    assert checked == 4

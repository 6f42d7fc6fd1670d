"""Rendered images against the ground-truth projection helper."""

import numpy as np
import pytest

from activeeye_drake.referee.ground_truth import frame_pixel
from activeeye_drake.rig.scene import CAMERA_NAMES
from rig_helpers import REFERENCE_RGB, TARGET_RGB, detect_corner, face_mask, random_pose, render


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

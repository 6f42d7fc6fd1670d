"""The right camera's mounting imperfections change its image as optics says:
measured in rendered images of a head with the imperfection against the
pinhole prediction from the same head without it."""

import numpy as np
import pytest

from activeeye_drake.rig_diagram import build_rig
from activeeye_drake.referee.ground_truth import frame_pixel
from activeeye_drake.scenario import load_scenario
from rig_helpers import REFERENCE_RGB, TARGET_RGB, detect_corner, face_mask, render

CORNERS = [("target_corner", TARGET_RGB, "top_right"),
           ("reference_corner", REFERENCE_RGB, "bottom_left")]


@pytest.fixture(scope="module")
def perfect():
    rig = build_rig(load_scenario())
    context = rig.diagram.CreateDefaultContext()
    return {name: frame_pixel(rig, context, "right_camera", name) for name, _, _ in CORNERS}


def measured_corners(imperfection_yaml: str) -> dict:
    rig = build_rig(load_scenario(scenario_text=f"{{head: {{imperfections: {imperfection_yaml}}}}}"))
    context = rig.diagram.CreateDefaultContext()
    rgb = render(rig, context, "right_camera").rgb
    pp = rig.cameras["right_camera"].principal_point()
    return {name: detect_corner(face_mask(rgb, colour), corner) - pp
            for name, colour, corner in CORNERS}


def test_cyclotorsion_turns_the_image_about_the_principal_point(perfect):
    phi = np.radians(3.0)
    found = measured_corners("{cyclotorsion_deg: 3.0}")
    # The camera rolls by +phi about its optical axis: the image turns by -phi.
    turn = np.array([[np.cos(phi), np.sin(phi)], [-np.sin(phi), np.cos(phi)]])
    for name, uv in perfect.items():
        np.testing.assert_allclose(found[name], turn @ uv, atol=1.0)
    # and the change is real: about 8 px at the reference corner.
    assert np.linalg.norm(turn @ perfect["reference_corner"] - perfect["reference_corner"]) > 6


def test_focal_mismatch_scales_the_right_image(perfect):
    found = measured_corners("{focal_mismatch: 0.05}")
    for name, uv in perfect.items():
        np.testing.assert_allclose(found[name], 1.05 * uv, atol=1.0)

"""What a real camera adds: noise, blur and lens distortion, against their
analytic forms."""

import math

import numpy as np
import pytest

from activeeye_drake.rig.optics import intrinsics_matrix
from activeeye_drake.scenario import ScenarioError, load_scenario
from activeeye_drake.rig.sensor_effects import (add_sensor_noise, apply_psf, distort_image,
                                                psf_reach_px, distort_pixels)

K25 = intrinsics_matrix(25.0, 0.010, 640, 480)


@pytest.mark.parametrize("grey", [40, 200])
def test_noise_has_the_read_and_shot_variance(grey):
    image = np.full((200, 200, 3), grey, np.uint8)
    noisy = add_sensor_noise(image, 2.0, 4.0, np.random.default_rng(0)).astype(float)
    expected = math.sqrt(2.0 ** 2 + 4.0 ** 2 * grey / 255)
    assert noisy.std() == pytest.approx(expected, rel=0.03)
    assert noisy.mean() == pytest.approx(grey, abs=0.05)


def test_no_noise_is_the_image_itself():
    image = np.full((4, 4, 3), 7, np.uint8)
    assert add_sensor_noise(image, 0.0, 0.0, np.random.default_rng(0)) is image


def test_blur_spreads_an_edge_as_a_gaussian():
    image = np.zeros((40, 80, 3), np.uint8)
    image[:, 40:] = 200
    row = apply_psf(image, 1.5)[20, :, 0].astype(float)
    # Pixel x covers [x - 0.5, x + 0.5]: the edge lies at 39.5.
    expected = [200 * 0.5 * (1 + math.erf((x - 39.5) / (1.5 * math.sqrt(2))))
                for x in range(80)]
    assert np.max(np.abs(row - expected)) < 2.5


@pytest.mark.parametrize("sigma", [0.5, 1.0, 2.0, 3.0, 7.3])
def test_blur_moves_no_light_further_than_its_reach(sigma):
    """A frame rendered in rectangles is blurred as a whole frame would be
    inside them, if what lies beyond a rectangle by more than the reach
    cannot reach it: change every pixel further than that from a box and
    the blurred box does not change. The reach spans 3 sigma at least."""
    rng = np.random.default_rng(3)
    image = rng.integers(0, 256, (120, 140, 3), dtype=np.uint8)
    reach = psf_reach_px(sigma)
    y0, y1, x0, x1 = 50, 70, 60, 80
    far = image.copy()
    outside = np.ones(image.shape[:2], bool)
    outside[y0 - reach:y1 + reach, x0 - reach:x1 + reach] = False
    far[outside] = 255 - far[outside]
    np.testing.assert_array_equal(apply_psf(image, sigma)[y0:y1, x0:x1],
                                  apply_psf(far, sigma)[y0:y1, x0:x1])
    assert reach >= 3.0 * sigma - 0.5


def test_a_point_lands_where_the_distortion_formula_puts_it():
    """A small bright blob at an ideal pixel, remapped through the lens,
    has its centroid where x_d = x (1 + k1 r^2 + k2 r^4) says."""
    ideal_uv = np.array([590.0, 420.0])
    v, u = np.mgrid[0:480, 0:640]
    blob = np.exp(-((u - ideal_uv[0]) ** 2 + (v - ideal_uv[1]) ** 2) / (2 * 2.0 ** 2))
    image = np.repeat((200 * blob)[..., None], 3, axis=2).astype(np.uint8)
    k1, k2 = -0.8, 0.5
    shown = distort_image(image, K25, k1, k2)[..., 0].astype(float)
    centroid = np.array([(shown * u).sum(), (shown * v).sum()]) / shown.sum()
    expected = distort_pixels(K25, k1, k2, ideal_uv)
    assert np.linalg.norm(expected - ideal_uv) > 1.0      # the lens moved it
    assert np.linalg.norm(centroid - expected) < 0.1


def test_distortion_leaves_the_principal_point():
    c = np.array([K25[0, 2], K25[1, 2]])
    np.testing.assert_allclose(distort_pixels(K25, -0.5, 0.2, c), c)


@pytest.mark.parametrize("text, named", [
    ("{sensor: {blur_sigma_px: -1}}", "sensor.blur_sigma_px = -1"),
    ("{sensor: {read_noise_grey: 100}}", "sensor.read_noise_grey = 100"),
    ("{sensor: {distortion_k1: 3}}", "sensor.distortion_k1 = 3"),
])
def test_bad_effects_are_named(text, named):
    with pytest.raises(ScenarioError, match=named):
        load_scenario(scenario_text=text)


def test_the_projected_level_sees_each_corner_where_the_lens_puts_it():
    """With radial distortion, a projected observation is the pinhole
    projection moved by the lens formula (within the error model)."""
    from pydrake.systems.analysis import Simulator

    from activeeye_drake.referee.ground_truth import camera_intrinsics, frame_pixel
    from activeeye_drake.rig.optics import centred_from_pixel
    from activeeye_drake.trial import build_trial, draw_setup, set_up_context
    trial = build_trial(load_scenario(scenario_text=(
        "{sensor: {fidelity: projected, distortion_k1: -0.8, distortion_k2: 0.4}}")))
    context = trial.diagram.CreateDefaultContext()
    set_up_context(trial, context, draw_setup(trial, 5))
    Simulator(trial.diagram, context).AdvanceTo(
        trial.scenario.perception.tracker_delay_s + 0.001)
    model = trial.scenario.perception.error_model
    moved = []
    for camera in ("left_camera", "right_camera"):
        observation = trial.rig.diagram.GetOutputPort(f"{camera}.observation").Eval(
            trial.rig.diagram.GetMyContextFromRoot(context))
        K = camera_intrinsics(trial.rig, context, camera)
        for uv, frame_name, m in ((observation.target_uv, "target_corner", model.target),
                                  (observation.reference_uv, "reference_corner",
                                   model.reference)):
            ideal = frame_pixel(trial.rig, context, camera, frame_name, centred=False)
            shown = centred_from_pixel(distort_pixels(K, -0.8, 0.4, ideal), 640, 480)
            moved.append(np.linalg.norm(shown - centred_from_pixel(ideal, 640, 480)))
            assert np.all(np.abs(uv - shown - m.bias_px) <= 5 * np.asarray(m.sigma_px))
    assert max(moved) > 0.5   # the lens moved the corners by more than the noise

"""The projected fidelity level: observations from the true projection plus
the configured error model, with the rendered tracker's failure reasons."""

import numpy as np
import pytest

from activeeye_drake.rig.corner_tracking import TrackerConfig
from activeeye_drake.referee.ground_truth import frame_pixel
from activeeye_drake.fidelity.projected_tracking import project_disk, project_observation
from activeeye_drake.scenario import DiskErrorModel, TrackerErrorModel, load_scenario
from activeeye_drake.rig.sensor import ProjectedFace
from activeeye_drake.trial import build_trial, run_trial


def face(corner, width=100.0, height=104.0, depth=2.0, towards=(-1, 1)):
    """A face seen square-on: its tracked corner and the vertices along its
    edges (``towards``: the direction the face lies in from the corner)."""
    c = np.asarray(corner, float)
    a = c + [towards[0] * width, 0.0]
    b = c + [0.0, towards[1] * height]
    vertices = np.array([c, a, a + b - c, b])
    return ProjectedFace(corner_px=c, face_px=vertices, outline_px=vertices, depth_m=depth)


CONFIG = TrackerConfig()
MODEL = DiskErrorModel(bias_px=[0.03, -0.02], sigma_px=[0.08, 0.05], size_sigma_fraction=0.002)


def test_corner_errors_have_the_configured_statistics():
    rng = np.random.default_rng(0)
    target = face([400.0, 200.0])
    errors, sizes = [], []
    for _ in range(4000):
        disk = project_disk(target, None, 640, 480, CONFIG, MODEL, rng)
        assert disk.found
        errors.append(disk.corner_px - target.corner_px)
        sizes.append(disk.size_px)
    errors = np.array(errors)
    n = len(errors)
    # Mean within 4 standard errors of the bias, spread within 5 % of sigma.
    np.testing.assert_allclose(errors.mean(axis=0), MODEL.bias_px,
                               atol=4 * max(MODEL.sigma_px) / np.sqrt(n))
    np.testing.assert_allclose(errors.std(axis=0), MODEL.sigma_px, rtol=0.05)
    true_size = np.sqrt(100.0 * 104.0)
    assert np.mean(sizes) == pytest.approx(true_size, rel=4 * 0.002 / np.sqrt(n))
    assert np.std(sizes) / true_size == pytest.approx(0.002, rel=0.05)


def test_failure_reasons_where_a_projection_can_tell_them():
    rng = np.random.default_rng(1)
    # The corner at the image's edge: out of view (the profiles would leave it).
    assert project_disk(face([638.0, 200.0]), None, 640, 480, CONFIG, MODEL,
                        rng).reason == "out_of_view"
    # The whole face outside the image.
    assert project_disk(face([-200.0, 200.0]), None, 640, 480, CONFIG, MODEL,
                        rng).reason == "not_found"
    # Too small to be measured.
    tiny = face([300.0, 200.0], width=15.0, height=15.0)
    assert project_disk(tiny, None, 640, 480, CONFIG, MODEL, rng).reason == "too_small"
    # Cut by the border but its corner in view: found, with no size.
    cut = project_disk(face([60.0, 200.0]), None, 640, 480, CONFIG, MODEL, rng)
    assert cut.found and np.isnan(cut.size_px)


def test_a_nearer_disk_hides_the_corner_or_enough_of_the_face():
    rng = np.random.default_rng(2)
    target = face([300.0, 200.0], depth=2.0)                        # lies down-left
    # The reference, nearer the camera, over the target's corner.
    over_corner = face([290.0, 210.0], depth=1.9, towards=(1, -1))
    observation = project_observation(target, over_corner, 0.0, np.array([319.5, 239.5]),
                                      640, 480, CONFIG, TrackerErrorModel(), rng)
    assert observation.target.reason == "occluded"
    assert observation.reference.found
    # The same disk behind the target hides nothing of it; the reference's
    # own corner, under the target's face, is hidden instead.
    behind = face([290.0, 210.0], depth=2.1, towards=(1, -1))
    observation = project_observation(target, behind, 0.0, np.array([319.5, 239.5]),
                                      640, 480, CONFIG, TrackerErrorModel(), rng)
    assert observation.target.found and observation.reference.reason == "occluded"
    # Beside each other, with a gap (the servo's approach offset): both seen.
    apart = face([300.0, 196.0], depth=1.9, towards=(1, -1))
    observation = project_observation(target, apart, 0.0, np.array([319.5, 239.5]),
                                      640, 480, CONFIG, TrackerErrorModel(), rng)
    assert observation.valid


@pytest.mark.parametrize("overlap_px, occluded", [(12.0, True), (5.0, False), (-1.0, False)])
def test_a_nearer_disk_over_the_far_side_of_the_face_hides_it_past_seven_percent(
        overlap_px, occluded):
    # The target spans x 200..300; a nearer disk over its far (left) side,
    # clear of its corner, covers overlap_px of its 100 px width: 12 % is
    # more than the 7 % the rendered tracker tolerates, 5 % is not, and a
    # disk 1 px clear of it hides nothing.
    rng = np.random.default_rng(3)
    target = face([300.0, 200.0], depth=2.0)
    nearer = face([200.0 + overlap_px, 190.0], width=30.0, height=130.0, depth=1.9)
    disk = project_disk(target, nearer, 640, 480, CONFIG, MODEL, rng)
    assert (disk.reason == "occluded") == occluded
    assert disk.found != occluded


@pytest.fixture(scope="module")
def projected_trial():
    return build_trial(load_scenario(scenario_text=(
        "{sensor: {fidelity: projected}, servo: {final_focal_length_mm: 45}}")))


def test_projected_trial_renders_nothing_and_converges(projected_trial):
    record = run_trial(projected_trial, 3)
    assert record["converged"], record["reason"]
    assert record["render_calls"] == 0 and record["timing_s"]["render"] == 0.0
    for measured, true in zip(record["k_measured"], record["k_true"]):
        assert measured == pytest.approx(true, rel=0.01)


def test_projected_observation_is_the_truth_within_the_error_model(projected_trial):
    trial = projected_trial
    from activeeye_drake.trial import draw_setup, set_up_context
    from pydrake.systems.analysis import Simulator
    context = trial.diagram.CreateDefaultContext()
    set_up_context(trial, context, draw_setup(trial, 5))
    # After the first frame (t = 0) is tracked, before the head first moves.
    Simulator(trial.diagram, context).AdvanceTo(trial.scenario.perception.tracker_delay_s
                                                + 0.001)
    model = trial.scenario.perception.error_model
    for camera in ("left_camera", "right_camera"):
        observation = trial.rig.diagram.GetOutputPort(f"{camera}.observation").Eval(
            trial.rig.diagram.GetMyContextFromRoot(context))
        assert observation.valid
        for disk, frame_name, m in ((observation.target_uv, "target_corner", model.target),
                                    (observation.reference_uv, "reference_corner",
                                     model.reference)):
            error = disk - frame_pixel(trial.rig, context, camera, frame_name)
            assert np.all(np.abs(error - m.bias_px) <= 5 * np.asarray(m.sigma_px))

"""The corner tracker against the ground-truth projection of the corner frames."""

import numpy as np
import pytest
from pydrake.math import RigidTransform
from pydrake.systems.analysis import Simulator

from activeeye_drake.rig.corner_tracking import TrackerConfig, observe_image
from activeeye_drake.rig_diagram import build_rig
from activeeye_drake.referee.ground_truth import frame_pixel
from activeeye_drake.rig.pseudo_image import compute_pseudo_image
from activeeye_drake.scenario import load_scenario
from activeeye_drake.rig.scene import CAMERA_NAMES
from rig_helpers import random_tracking_view, render, track_twice


@pytest.fixture(scope="module")
def fast_rig():
    """The default rig with point-sampled full frames: the tracker's windows
    carry the accuracy."""
    return build_rig(load_scenario(scenario_text="{sensor: {oversampling: 1}}"))


def test_accuracy_over_random_views(fast_rig):
    rig = fast_rig
    errors = []
    for seed in range(8):
        context = rig.diagram.CreateDefaultContext()
        random_tracking_view(rig, context, np.random.default_rng(100 + seed))
        for camera in CAMERA_NAMES:
            observation, _ = track_twice(rig, context, camera)
            assert observation.valid, observation.reason
            errors.append(observation.target_uv - frame_pixel(rig, context, camera,
                                                              "target_corner"))
            errors.append(observation.reference_uv - frame_pixel(rig, context, camera,
                                                                 "reference_corner"))
    errors = np.array(errors)
    rms = np.sqrt(np.mean(errors ** 2, axis=0))
    assert np.all(rms <= 0.15), rms
    assert np.abs(errors).max() <= 0.5, np.abs(errors).max()


def test_falls_back_to_a_full_search_when_the_disk_jumped(fast_rig):
    rig = fast_rig
    context = rig.diagram.CreateDefaultContext()
    first, _ = track_twice(rig, context, "left_camera")
    plant = rig.plant
    plant_context = plant.GetMyMutableContextFromRoot(context)
    body = plant.GetBodyByName("target_disk")
    X = plant.GetFreeBodyPose(plant_context, body)
    plant.SetFreeBodyPose(plant_context, body,
                          RigidTransform(X.rotation(), X.translation() + [0, -0.15, -0.06]))
    frame = render(rig, context, "left_camera")
    moved = observe_image(frame.rgb, 0.0, frame.principal_point_px, TrackerConfig(), first)
    assert moved.valid
    expected = frame_pixel(rig, context, "left_camera", "target_corner")
    assert np.abs(moved.target_uv - expected).max() < 1.0
    assert np.linalg.norm(moved.target_uv - first.target_uv) > 100


@pytest.mark.parametrize("shift, reason", [([0, 0, -2.0], "not_found"),
                                           ([0, 0, 0.155], "out_of_view")])
def test_missing_target_is_reported_with_a_reason(fast_rig, shift, reason):
    rig = fast_rig
    context = rig.diagram.CreateDefaultContext()
    plant = rig.plant
    plant_context = plant.GetMyMutableContextFromRoot(context)
    body = plant.GetBodyByName("target_disk")
    X = plant.GetFreeBodyPose(plant_context, body)
    plant.SetFreeBodyPose(plant_context, body,
                          RigidTransform(X.rotation(), X.translation() + shift))
    frame = render(rig, context, "left_camera")
    observation = observe_image(frame.rgb, 0.0, frame.principal_point_px, TrackerConfig())
    assert not observation.valid
    assert observation.reference.found
    assert observation.target.reason == reason
    assert observation.reason == f"target {reason}"


def test_disk_too_small_is_refused(fast_rig):
    rig = fast_rig
    context = rig.diagram.CreateDefaultContext()
    frame = render(rig, context, "left_camera")
    observation = observe_image(frame.rgb, 0.0, frame.principal_point_px,
                                TrackerConfig(min_area_px=1e5))
    assert observation.target.reason == "too_small"


def test_systems_in_the_diagram_match_ground_truth():
    rig = build_rig(load_scenario(scenario_text="{sensor: {frame_period_s: 0.1}}"))
    context = rig.diagram.CreateDefaultContext()
    rig.hold_commands(context)
    Simulator(rig.diagram, context).AdvanceTo(0.35)
    truth = {}
    for camera in CAMERA_NAMES:
        observation = rig.diagram.GetOutputPort(f"{camera}.observation").Eval(context)
        assert observation.valid
        # The camera integrated a window along each edge of both corners.
        assert len(rig.camera_frame(context, camera).windows) == 4
        truth[camera] = (frame_pixel(rig, context, camera, "target_corner"),
                         frame_pixel(rig, context, camera, "reference_corner"))
        np.testing.assert_allclose(observation.target_uv, truth[camera][0], atol=0.5)
        np.testing.assert_allclose(observation.reference_uv, truth[camera][1], atol=0.5)
    measured = rig.diagram.GetOutputPort("pseudo_image").Eval(context)
    expected = compute_pseudo_image(*truth["left_camera"], *truth["right_camera"])
    assert measured.valid and expected.valid
    # Within what 0.5 px per coordinate allows: 1 px for the differences, and
    # for the rsd 1 px plus the right-image difference times the ratios' error.
    np.testing.assert_allclose(measured.u[:2], expected.u[:2], atol=1.0)
    assert measured.u[2] == pytest.approx(expected.u[2], abs=2.0)


def test_target_corner_hidden_behind_the_reference_is_occluded(fast_rig):
    rig = fast_rig
    context = rig.diagram.CreateDefaultContext()
    plant = rig.plant
    plant_context = plant.GetMyMutableContextFromRoot(context)
    # Put the target 5 cm behind the reference disk, its top-right quarter
    # hidden by it.
    X_WR = plant.GetFrameByName("reference_disk").CalcPoseInWorld(plant_context)
    body = plant.GetBodyByName("target_disk")
    plant.SetFreeBodyPose(plant_context, body, RigidTransform(
        X_WR.rotation(), X_WR.translation() + [-0.05, -0.04, -0.045]))
    frame = render(rig, context, "left_camera")
    observation = observe_image(frame.rgb, 0.0, frame.principal_point_px, TrackerConfig())
    assert observation.reference.found
    assert observation.target.reason == "occluded"

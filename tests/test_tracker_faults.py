"""A tracker's faults: observations delivered late, and outliers."""

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator

from activeeye_drake.rig.corner_tracking import CameraObservation, DiskObservation
from activeeye_drake.referee.paper import one_pixel_error_mm
from activeeye_drake.scenario import ScenarioError, load_scenario
from activeeye_drake.systems.tracker import displace_corner
from activeeye_drake.trial import build_trial, draw_setup, run_trial, set_up_context

PROJECTED = "{sensor: {fidelity: projected}}"


def test_an_outlier_moves_one_corner_by_its_distance():
    disk = DiskObservation(found=True, corner_px=np.array([100.0, 50.0]))
    observation = CameraObservation(time_s=0.0, principal_point_px=np.array([319.5, 239.5]),
                                    target=disk, reference=disk)
    moved = displace_corner(observation, "reference", 5.0, np.radians(30.0))
    np.testing.assert_allclose(moved.reference.corner_px - disk.corner_px,
                               5.0 * np.array([np.cos(np.radians(30)), np.sin(np.radians(30))]))
    np.testing.assert_array_equal(moved.target.corner_px, disk.corner_px)


def first_observations(text: str, until_s: float) -> dict:
    trial = build_trial(load_scenario(None, PROJECTED, text))
    context = trial.diagram.CreateDefaultContext()
    set_up_context(trial, context, draw_setup(trial, 4))
    Simulator(trial.diagram, context).AdvanceTo(until_s)
    return {c: trial.rig.diagram.GetOutputPort(f"{c}.observation").Eval(
                trial.rig.diagram.GetMyContextFromRoot(context))
            for c in ("left_camera", "right_camera")}


def test_with_every_look_an_outlier_one_corner_per_camera_moves_by_outlier_px():
    clean = first_observations("{}", 0.006)
    faulty = first_observations("{perception: {outlier_fraction: 1.0, outlier_px: 7.0}}", 0.006)
    for camera in clean:
        shifts = [np.linalg.norm(getattr(faulty[camera], d).corner_px
                                 - getattr(clean[camera], d).corner_px)
                  for d in ("target", "reference")]
        assert sorted(shifts) == pytest.approx([0.0, 7.0])


def test_a_late_tracker_delivers_the_frame_it_was_given_frames_later():
    delay = load_scenario().perception.tracker_delay_s
    early = first_observations("{perception: {latency_frames: 3}}", 0.02 * 3 + delay - 0.002)
    late = first_observations("{perception: {latency_frames: 3}}", 0.02 * 3 + delay + 0.001)
    assert all(not np.isfinite(o.time_s) for o in early.values())
    assert all(o.time_s == 0.0 and o.valid for o in late.values())


def test_in_look_and_move_latency_costs_time_not_accuracy():
    prompt = run_trial(build_trial(load_scenario(None, PROJECTED)), 2)
    late = run_trial(build_trial(load_scenario(None, PROJECTED,
                                               "{perception: {latency_frames: 5}}")), 2)
    assert late["converged"], late["reason"]
    assert np.all(np.abs(late["error_mm"]) <= one_pixel_error_mm(25.0))
    # Each look waits 5 frames (0.1 s) longer.
    assert late["sim_time_s"] - prompt["sim_time_s"] == pytest.approx(
        0.1 * late["looks"], abs=0.05 * late["looks"])


@pytest.mark.parametrize("text, named", [
    ("{perception: {outlier_fraction: 1.5}}", "perception.outlier_fraction = 1.5"),
    ("{perception: {latency_frames: 30}}", "perception.latency_frames = 30"),
    ("{perception: {latency_frames: 20}, servo: {look_timeout_s: 0.2}}",
     "past servo.look_timeout_s"),
])
def test_bad_faults_are_named(text, named):
    with pytest.raises(ScenarioError, match=named):
        load_scenario(scenario_text=text)


def test_a_size_bias_errs_the_measured_zoom_factor_as_the_formula_says():
    """k = (s2 + b) / (s1 + b) pulls the ratio towards 1: with the target
    100-200 px across at 25 mm and a 35/25 zoom, b = 20 px takes 0.02-0.1
    off k."""
    clean = run_trial(build_trial(load_scenario(None, PROJECTED,
                                                "{servo: {final_focal_length_mm: 35}}")), 1)
    biased = run_trial(build_trial(load_scenario(
        None, PROJECTED, "{servo: {final_focal_length_mm: 35}, perception: {size_bias_px: 20}}")),
        1)
    assert biased["converged"], biased["reason"]
    k_true = biased["k_true"][0]
    # The target's size before this zoom, from the clean run's measurement.
    k_clean = clean["k_measured"][0]
    assert k_clean == pytest.approx(k_true, rel=0.005)
    assert 0.02 < k_true - biased["k_measured"][0] < 0.1

"""The calibrated baseline: as good as the rsd method while the head is as
calibrated, worse once the head zooms without re-calibrating."""

import numpy as np
import pytest

from activeeye_drake.paper import one_pixel_error_mm
from activeeye_drake.scenario import ScenarioError, load_scenario
from activeeye_drake.servo import CONTACT
from activeeye_drake.trial import build_trial, run_trial


def baseline(condition: str, focal: float = 45.0, seed: int = 0) -> dict:
    return run_trial(build_trial(load_scenario(scenario_text=(
        f"{{servo: {{controller: calibrated, baseline_condition: {condition}, "
        f"final_focal_length_mm: {focal}}}}}"))), seed)


def test_as_calibrated_is_inside_the_bound_and_zooming_without_recalibration_is_worse():
    calibrated = baseline("as_calibrated")
    zoomed = baseline("after_zoom")
    assert calibrated["converged"]
    assert calibrated["controller"] == "calibrated"
    assert np.all(np.abs(calibrated["error_mm"]) <= one_pixel_error_mm(45.0))
    # Zooming by 1.8 without telling the calibration scales what it
    # triangulates: it ends far off, or drives its disk into the target
    # disk on the way (real contact, which ends the trial).
    assert zoomed["converged"] or zoomed["reason"].startswith(CONTACT), zoomed["reason"]
    assert np.linalg.norm(zoomed["error_mm"]) > 2 * np.linalg.norm(calibrated["error_mm"])


def test_unknown_controller_or_condition_is_refused():
    with pytest.raises(ScenarioError, match="servo.controller"):
        load_scenario(scenario_text="{servo: {controller: magic}}")
    with pytest.raises(ScenarioError, match="baseline_condition"):
        load_scenario(scenario_text="{servo: {baseline_condition: sometimes}}")
    with pytest.raises(ScenarioError, match="campaign.methods"):
        load_scenario(scenario_text="{campaign: {methods: [calibrated]}}")

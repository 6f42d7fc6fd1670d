"""The calibrated baseline: as good as the rsd method while the head is as
calibrated, worse once the head zooms without re-calibrating."""

import numpy as np
import pytest

from activeeye_drake.referee.paper import one_pixel_error_mm
from activeeye_drake.scenario import ScenarioError, load_scenario
from activeeye_drake.servo import CONTACT
from activeeye_drake.trial import build_trial, run_trial


def baseline(condition: str, focal: float = 45.0, seed: int = 0) -> dict:
    return run_trial(build_trial(load_scenario(scenario_text=(
        f"{{servo: {{controller: !Calibrated {{condition: {condition}}}, "
        f"final_focal_length_mm: {focal}}}}}"))), seed)


def test_as_calibrated_is_inside_the_bound_and_zooming_without_recalibration_is_worse():
    calibrated = baseline("as_calibrated")
    zoomed = baseline("after_zoom")
    assert calibrated["converged"]
    assert calibrated["method"] == "calibrated:as_calibrated"
    assert np.all(np.abs(calibrated["error_mm"]) <= one_pixel_error_mm(45.0))
    # Zooming by 1.8 without telling the calibration scales what it
    # triangulates: it ends far off, or drives its disk into the target
    # disk on the way (real contact, which ends the trial).
    assert zoomed["converged"] or zoomed["reason"].startswith(CONTACT), zoomed["reason"]
    assert np.linalg.norm(zoomed["error_mm"]) > 2 * np.linalg.norm(calibrated["error_mm"])


def test_unknown_controller_or_condition_is_refused():
    with pytest.raises(ScenarioError, match="servo.controller = !Magic is not a known tag"):
        load_scenario(scenario_text="{servo: {controller: !Magic {}}}")
    with pytest.raises(ScenarioError, match="servo.controller !Calibrated condition = "
                                            "'sometimes' must be one of as_calibrated"):
        load_scenario(scenario_text="{servo: {controller: !Calibrated {condition: sometimes}}}")
    with pytest.raises(ScenarioError, match=r"campaign.methods\[0\] = 'calibrated' must be "
                                            "one of !Uncalibrated"):
        load_scenario(scenario_text="{campaign: {methods: [calibrated]}}")


def test_a_head_turn_after_the_last_calibration_reaches_the_baseline():
    # trial.head_turn at refine3d, the servo after the condition's zoom and
    # re-calibration: the projection matrices the baseline then trusts are
    # stale. The turn must come after the last calibration (refine3d is
    # entered once, followed only by the final move).
    def run(turn_deg: float) -> dict:
        return run_trial(build_trial(load_scenario(
            None, "{sensor: {fidelity: projected}, servo: {controller: !Calibrated "
            "{condition: as_calibrated}, final_focal_length_mm: 45.0}}",
            "{trial: {head_turn: {turn_deg: [%g, 0.0], stages: [refine3d], after_s: 0.0}}}"
            % turn_deg)), 0)

    still, turned = run(0.0), run(2.0)
    assert still["converged"] and still["head_turn_s"] is None
    stages = turned["stage_time_s"]
    refine_start_s = turned["sim_time_s"] - sum(stages.get(s, 0.0)
                                                for s in ("refine3d", "final", "done"))
    assert "calibrate" in stages and "baseline_zoom" in stages
    assert refine_start_s - 1e-9 <= turned["head_turn_s"] <= refine_start_s + 0.05
    # It changed what the baseline did (the sweep, docs/robustness/head_turn,
    # measures by how much).
    assert np.linalg.norm(np.subtract(turned["error_mm"], still["error_mm"])) > 1e-3

"""Outliers and a bumped head in whole trials (projected): looks with a
displaced corner are refused, and a head turned behind the servo's back is
searched for again, so the trial converges inside the one-pixel bound."""

import numpy as np

from activeeye_drake.referee.paper import one_pixel_error_mm
from activeeye_drake.scenario import load_scenario
from activeeye_drake.trial import build_trial, run_trial


def trial_at_45mm(extra: str, seed: int, servo: str = "") -> dict:
    return run_trial(build_trial(load_scenario(scenario_text=(
        "{sensor: {fidelity: projected}, servo: {final_focal_length_mm: 45"
        + (f", {servo}" if servo else "") + "}, " + extra + "}"))), seed)


def test_at_40_percent_outliers_the_trial_converges_inside_the_bound():
    record = trial_at_45mm("perception: {outlier_fraction: 0.4}", 0)
    assert record["converged"], record["reason"]
    assert np.all(np.abs(record["error_mm"]) <= one_pixel_error_mm(45.0))
    # It got there by refusing looks, for the reasons the checks give.
    rejected = record["rejected_looks"]
    assert sum(rejected.get(r, 0) for r in ("target_moved", "stereo_disagreement",
                                            "off_prediction")) >= 5


def test_a_tilted_head_is_searched_for_again_and_the_trial_recovers():
    record = trial_at_45mm("trial: {head_turn: {turn_deg: [0.0, 2.0], stages: [refine], "
                           "after_s: 0.0}}", 1)
    assert record["head_turn_s"] is not None
    assert record["converged"], record["reason"]
    assert np.all(np.abs(record["error_mm"]) <= one_pixel_error_mm(45.0))
    assert len(record["recoveries"]) == 1 and "target" in record["recoveries"][0]


def test_without_recovery_the_same_tilt_loses_the_target():
    record = trial_at_45mm("trial: {head_turn: {turn_deg: [0.0, 2.0], stages: [refine], "
                           "after_s: 0.0}}", 1, servo="controller: !Uncalibrated {max_recoveries: 0}")
    assert not record["converged"] and "out_of_view" in record["reason"]

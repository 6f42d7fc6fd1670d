"""No "converged" outside the bound without a word: the look after the final
move is checked against the one-pixel bound, the record and the summary say
what it saw, and pages count such trials apart from clean convergence."""

import numpy as np
import pytest

from activeeye_drake.analysis.formatting import percent
from activeeye_drake.analysis.report import write_report
from activeeye_drake.analysis.workspace import failure_reasons, workspace_markdown
from activeeye_drake.campaigns.campaign import run_campaign
from activeeye_drake.cli import trial_summary
from activeeye_drake.referee.paper import final_check, one_pixel_error_mm
from activeeye_drake.rig.resources import scenario_path
from activeeye_drake.scenario import load_scenario
from activeeye_drake.trial import build_trial, run_trial


def test_the_check_names_each_axis_beyond_one_pixel():
    assert final_check([0.1, -1.5, 0.2]) == dict(seen=True, image_error_px=[0.1, -1.5, 0.2],
                                                 limit_px=1.0, apart=["v"])
    assert final_check(np.array([1.0, -1.0, 0.0]))["apart"] == []      # the bound itself
    assert final_check([2.0, 0.0, float("nan")])["apart"] == ["u", "rsd"]
    assert final_check(None) == dict(seen=False, image_error_px=None, limit_px=1.0, apart=[])


# The estimator comparison's turned head: the right camera's pan-tilt unit
# turns 2 deg as the refine stage starts, and the servo's search-again is
# kept out of it (servo.disturbance_px). Seed 116 is the one of 300 that
# ends outside the bound.
TURNED = ("{sensor: {fidelity: kinematic}, servo: {final_focal_length_mm: %g}, "
          "campaign: {heads: [turned], focal_lengths_mm: [%g], estimators: [], "
          "first_seed: %d, trials_per_cell: %d}}")


@pytest.fixture(scope="module")
def turned_trial():
    scenario = load_scenario(scenario_path("estimator_comparison.yaml"),
                             TURNED % (25, 25, 116, 1))
    return build_trial(scenario)


def test_a_trial_that_ends_apart_says_so_in_its_record_and_summary(turned_trial):
    record = run_trial(turned_trial, 116)
    outside = np.abs(record["error_mm"]) > one_pixel_error_mm(25.0)
    assert record["converged"] and outside.any()          # the ground truth: outside
    check = record["final_check"]
    assert check["seen"] and check["apart"]
    summary = trial_summary(record)
    assert "converged, but seen APART at the final check" in summary
    assert f"APART on {', '.join(check['apart'])}" in summary


@pytest.mark.parametrize("seed, seen, said", [
    (1, True, "within ±1 px on every axis"),
    # The nearer disk hides a corner in the last look (the projected
    # levels' occlusion test): nothing measured, nothing claimed.
    (0, False, "not measured (a corner hidden or out of a view)")])
def test_a_clean_trial_passes_the_check(turned_trial, seed, seen, said):
    record = run_trial(turned_trial, seed)
    assert record["converged"]
    assert np.all(np.abs(record["error_mm"]) <= one_pixel_error_mm(25.0))
    assert record["final_check"]["seen"] is seen and record["final_check"]["apart"] == []
    assert said in trial_summary(record)


def test_pages_count_trials_seen_apart_apart_from_clean_convergence(tmp_path):
    scenario = load_scenario(scenario_path("estimator_comparison.yaml"),
                             TURNED % (25, 25, 115, 2))
    records = run_campaign(scenario, tmp_path / "c", workers=1, progress=False)
    assert sorted(r["seed"] for r in records) == [115, 116]
    assert all(r["converged"] for r in records)
    text = write_report(tmp_path / "c", tmp_path / "r").read_text()
    assert "2 converged (1 of them seen apart at the final check" in text
    assert "## Converged, but seen apart at the final check" in text
    row = next(line for line in text.splitlines() if line.startswith("| uncalibrated |")
               and "| 116 |" in line)
    assert "| rsd |" in row
    # One of two inside on X: never rounded to all or none.
    assert "| X | " in text and "| 50 % |" in text


@pytest.mark.parametrize("fraction, shown", [
    (299 / 300, "99.7 %"), (1 / 300, "0.3 %"), (1.0, "100 %"), (0.0, "0 %"), (0.5, "50 %"),
    (9999 / 10000, "99.99 %"), (float("nan"), "n/a")])
def test_a_rate_is_never_rounded_to_all_or_none(fraction, shown):
    assert percent(fraction) == shown


def test_a_trial_with_no_start_lies_in_no_distance_bin():
    target = [0.75, 0.0, 0.45]
    failed = dict(head="static", focal_mm=25.0, converged=False, seed=3,
                  reason="lost_track", p_W_target_corner=target,
                  p_W_reference_start=[0.75, 0.2, 0.45], error_mm=[0.0, 0.0, 0.0])
    crashed = dict(head="static", focal_mm=25.0, converged=False, seed=7, status="crashed",
                   reason="crashed (RuntimeError: no arm pose reaches any start)")
    records = [failed, crashed]
    near = failure_reasons(records, "static", 25.0, (0.0, 0.4))
    far = failure_reasons(records, "static", 25.0, (0.4, float("inf")))
    assert near == {"lost_track": 1} and far == {}
    assert sum(failure_reasons(records, "static", 25.0).values()) == 2
    text = workspace_markdown(records, [])
    assert "1 trials (seeds 7) have no start, and lie in no distance bin" in text

"""The paper's findings are judged by stated tests: paired bootstraps with
Holm's adjustment, an equivalence test for "negligible", and a power
estimate for what is not resolved."""

import numpy as np
import pytest

from activeeye_drake.analysis.paper_findings import (Comparison, LEVEL, findings,
                                                     seeds_text_of, verdict)
from activeeye_drake.analysis.statistics import campaign_statistics


def comparison(difference: float, p: float, n: int = 50, spread: float = 0.01) -> Comparison:
    return Comparison("c", 0.2, 0.2 + difference, difference, difference - 0.02,
                      difference + 0.02, n, p, spread)


def test_the_seeds_estimate_is_the_normal_power_formula():
    # Two-sided 0.05 over one comparison, 80 % power: n (z_0.975 + z_0.8)^2 (s / d)^2.
    c = comparison(0.01, 0.3, n=50, spread=0.01)
    assert c.seeds_needed(1) == int(np.ceil(50 * (1.959964 + 0.841621) ** 2))
    # Over six comparisons Holm's first step asks 0.05 / 6: more seeds.
    assert c.seeds_needed(6) > c.seeds_needed(1)


def test_a_verdict_follows_the_tests_in_the_paper_s_direction():
    down = comparison(-0.05, LEVEL / 10)
    up = comparison(+0.05, LEVEL / 10)
    unclear = comparison(-0.01, 0.5)
    assert verdict([down, down], -1) == "reproduced"
    assert verdict([down, up], -1) == "not reproduced"
    said = verdict([down, unclear], -1)
    assert said.startswith("not resolved at 50 seeds: 1 of 2 in the paper's direction, "
                           "0 against; about ")
    # "Usually": most comparisons, not all.
    assert verdict([up, up, unclear], +1, usually=True) == "reproduced"
    assert verdict([up, down, down], +1, usually=True) == "not reproduced"


def _records(rng, scale_45: float, n: int = 40, z_over_y: float = 1.0) -> list[dict]:
    records = []
    for seed in range(n):
        for head in ("static", "fixating"):
            for focal, scale in ((25.0, 1.0), (45.0, scale_45)):
                e = rng.normal(0.0, [0.10, 0.05, 0.05 * z_over_y]) * scale
                records.append(dict(seed=seed, head=head, focal_mm=focal, converged=True,
                                    error_mm=e.tolist(), iterations=5, looks=10,
                                    method="uncalibrated", estimator_config="",
                                    campaign_key=[]))
    return records


@pytest.mark.parametrize("scale_45, expected", [
    (0.4, "reproduced"),          # errors at 45 mm less than half: every pair resolves
    (2.5, "not reproduced"),      # larger at 45 mm: resolved against the paper
])
def test_focal_length_finding_on_synthetic_campaigns(scale_45, expected):
    records = _records(np.random.default_rng(3), scale_45)
    found = {claim: v for claim, v, _ in findings(records, campaign_statistics(records))}
    assert found["Accuracy improves as the focal length grows"] == expected


def test_the_same_errors_at_both_focal_lengths_are_not_resolved():
    records = _records(np.random.default_rng(4), 1.0)
    found = {claim: v for claim, v, _ in findings(records, campaign_statistics(records))}
    assert found["Accuracy improves as the focal length grows"].startswith(
        "not resolved at 40 seeds")
    # Z three times Y in every trial's spread: vertical larger, resolved.
    records = _records(np.random.default_rng(5), 1.0, z_over_y=3.0)
    found = {claim: v for claim, v, _ in findings(records, campaign_statistics(records))}
    assert found["Vertical error usually larger than horizontal (the paper: its arm's "
                 "inexact final move)"] == "reproduced"


def test_fixation_negligible_is_an_equivalence_test():
    rng = np.random.default_rng(6)
    records = _records(rng, 1.0, n=60)
    found = {claim: v for claim, v, _ in findings(records, campaign_statistics(records))}
    # Drawn alike: within half the larger RMS, with room to spare at 60 seeds.
    assert found["Fixation has a negligible effect"] == "reproduced"
    for r in records:
        if r["head"] == "fixating":
            r["error_mm"] = (np.asarray(r["error_mm"]) * 4).tolist()
    found = {claim: v for claim, v, _ in findings(records, campaign_statistics(records))}
    assert found["Fixation has a negligible effect"] == "not reproduced"


def test_seeds_text_says_more_than_the_cap():
    assert seeds_text_of(10) == "about 10"
    assert seeds_text_of(10 ** 7) == "more than 100000"


def test_along_a_sweep_the_findings_are_tested_at_each_value_and_the_cause_said():
    from activeeye_drake.analysis.paper_findings import findings_along_sweep
    rng = np.random.default_rng(7)
    records = []
    for value, z_over_y in ((0.0, 1.0), (0.5, 4.0)):
        for r in _records(rng, 0.4, n=40, z_over_y=z_over_y):
            records.append(dict(r, sweep_parameter="arm_effects.offset_removal_error",
                                sweep_value=value))
    lines = findings_along_sweep(records)
    table = [line for line in lines if line.startswith("| 0")]
    assert [row.split(" | ")[0] for row in table] == ["| 0", "| 0.5"]
    assert table[0].split(" | ")[1] == "reproduced"          # the fall with focal length
    assert table[1].split(" | ")[2] == "reproduced"          # Z above Y where Z is 4 x Y
    said = next(line for line in lines if line.startswith("With "))
    assert "at 0 the vertical-above-horizontal finding is not resolved" in said
    assert said.endswith("on this arm the finding follows the cause.")
    # Z above Y nowhere: the sweep does not say it follows.
    flat = [dict(r, sweep_parameter="arm_effects.offset_removal_error", sweep_value=value)
            for value in (0.0, 0.5)
            for r in _records(rng, 0.4, n=40, z_over_y=1.0)]
    said = next(line for line in findings_along_sweep(flat) if line.startswith("With "))
    assert said.endswith("these seeds do not tell whether it follows "
                         "`arm_effects.offset_removal_error`.")
    # One focal length: no findings to test.
    assert findings_along_sweep([r for r in records if r["focal_mm"] == 25.0]) == []

"""A study's page is written whole from its records: it names the command
that wrote it and where its records come from, and its findings are counts
and predictions checked here against records built by hand."""

import json
import re
from pathlib import Path

import numpy as np
import pytest

from activeeye_drake.analysis.faults import COMMAND_FAULTS, TRIAL_FAULTS, missing_tests
from activeeye_drake.analysis.report import write_report
from activeeye_drake.analysis.statistics import (holm_adjusted, paired_rms_difference,
                                                 paired_rms_test, rms_interval, wilson_interval)
from activeeye_drake.campaigns.results import RESULTS_FILE
from activeeye_drake.campaigns.provenance import (campaign_scenario_yaml, new_manifest,
                                                  write_manifest)
from activeeye_drake.scenario import load_scenario

ROOT = Path(__file__).resolve().parent.parent
BROYDEN = "Broyden(min_step_m=0.0015, max_relative_change=0.3)"


def write_records(directory: Path, records: list[dict], scenario_text: str | None = None):
    directory.mkdir(parents=True, exist_ok=True)
    with (directory / RESULTS_FILE).open("w") as f:
        for r in records:
            f.write(json.dumps(r) + "\n")
    if scenario_text is not None:
        yaml_text = campaign_scenario_yaml(load_scenario(scenario_text=scenario_text))
        write_manifest(directory, new_manifest(yaml_text, ["activeeye", "campaign", "--out",
                                                           str(directory)]))


def record(method="uncalibrated", head="static", focal=45.0, seed=0, error=(0.0, 0.0, 0.0),
           converged=True, value=None, reason="", **more):
    more.setdefault("looks", 20)
    r = dict(head=head, focal_mm=focal, seed=seed, converged=converged, iterations=9,
             method=method, estimator_config=BROYDEN if method == "uncalibrated"
             else "", error_mm=list(error), reason=reason,
             campaign_key=[method, BROYDEN, head, focal, seed, value], **more)
    if value is not None:
        r.update(sweep_parameter="perception.outlier_fraction", sweep_value=value)
    return r


def test_a_paired_rms_difference_is_exact_when_every_pair_differs_alike():
    a = np.array([0.1, -0.2, 0.3, -0.1, 0.2])
    difference, lo, hi = paired_rms_difference(a, 2 * a)
    rms = np.sqrt(np.mean(a ** 2))
    assert difference == pytest.approx(rms)
    # RMS(2a*) - RMS(a*) = RMS(a*) >= min |a| over every resample.
    assert 0.1 - 1e-12 <= lo <= difference <= hi <= 0.3 + 1e-12
    with pytest.raises(ValueError, match="differ in length"):
        paired_rms_difference(a, a[:3])


def test_wilson_intervals_match_the_published_values():
    # Newcombe (1998), Table I: 0 of 10 -> 0-0.2775; and the symmetric 5 of 10.
    assert wilson_interval(0, 10) == pytest.approx((0.0, 0.2775), abs=1e-4)
    assert wilson_interval(5, 10) == pytest.approx((0.2366, 0.7634), abs=1e-4)
    assert wilson_interval(10, 10)[1] == 1.0


def test_an_rms_interval_holds_the_rms_of_equal_magnitudes_exactly():
    # Every value +-0.2: every resample's RMS is 0.2.
    assert rms_interval([0.2, -0.2, 0.2, -0.2]) == pytest.approx((0.2, 0.2))


def test_holm_multiplies_the_smallest_p_by_the_number_of_comparisons():
    # Holm (1979): sorted 0.01, 0.02, 0.03, 0.5 -> 4*0.01, 3*0.02, 2*0.03 kept
    # non-decreasing, 1*0.5.
    adjusted = holm_adjusted([0.03, 0.5, 0.01, 0.02])
    np.testing.assert_allclose(adjusted, [0.06, 0.5, 0.04, 0.06])
    assert holm_adjusted([0.9, 0.9]).tolist() == [1.0, 1.0]


def test_a_paired_test_tells_a_real_difference_from_none():
    rng = np.random.default_rng(1)
    a = rng.normal(0.0, 0.1, 300)
    # Every pair 50 % larger: the RMS differs with no resample to the contrary.
    d, lo, hi, p = paired_rms_test(a, 1.5 * a, resamples=2000)
    assert d == pytest.approx(0.5 * np.sqrt(np.mean(a ** 2)))
    assert lo > 0 and p == pytest.approx(1.0 / 1000)
    # The same errors, their pairing shuffled: no difference in RMS at all.
    d, lo, hi, p = paired_rms_test(a, rng.permutation(a), resamples=2000)
    assert d == pytest.approx(0.0, abs=1e-12) and lo < 0 < hi and p > 0.5


def test_a_page_names_its_command_and_says_when_its_records_have_no_manifest(tmp_path):
    write_records(tmp_path / "c", [record(head=h, focal=f, seed=s, error=(0.1, 0.02, -0.02))
                                   for h in ("static", "fixating") for f in (25.0, 45.0)
                                   for s in range(3)])
    text = write_report(tmp_path / "c", tmp_path / "r", command="activeeye report c --out r"
                        ).read_text()
    lines = text.splitlines()
    assert lines[0] == "# The paper's experiment"
    assert "Written by `activeeye report c --out r` (activeeye_drake" in text
    assert "no manifest" in text and "12 trials" in text


def test_a_sweep_page_counts_convergence_and_the_bound_per_value(tmp_path):
    # At 45 mm the one-pixel bound in Y is 2050 * 0.01 / 45 = 0.456 mm.
    records = []
    for seed in range(4):
        records.append(record(value=0.0, seed=seed, error=(0.1, 0.1, 0.1)))
        records.append(record(value=0.4, seed=seed, converged=seed != 0,
                              reason="lost_track (right: occluded)" if seed == 0 else "",
                              error=(0.1, 0.6 if seed == 1 else 0.1, 0.1)))
        records.append(record("calibrated:after_zoom", value=0.0, seed=seed, error=(0, 0, -0.7)))
        records.append(record("calibrated:after_zoom", value=0.4, seed=seed, error=(0, 0, -0.7)))
    write_records(tmp_path / "s", records, "{}")
    text = write_report(tmp_path / "s", tmp_path / "r").read_text()
    assert text.startswith("# Robustness sweep: looks with one corner displaced 5 px")
    assert "| uncalibrated | static | 45 | 4, 3 (outside: 0.4: 1) |" in text
    assert "| calibrated:after_zoom | static | 45 | 4 at every value (none inside) |" in text
    assert "made by `activeeye campaign --out" in text and "scenario hash `" in text
    assert "| uncalibrated | Broyden | static | 45 mm | 0.4 | 0 | lost_track" in text


def test_failed_trials_are_listed_in_the_grids_order_whatever_order_they_finished_in(tmp_path):
    # Written as two workers would finish them: seeds and values interleaved.
    finished = [(0.4, 3), (0.0, 2), (0.4, 1), (0.0, 5), (0.4, 0), (0.0, 1)]
    records = [record(value=value, seed=seed, converged=False, reason="lost_track (x)")
               for value, seed in finished]
    write_records(tmp_path / "s", records, "{}")
    text = write_report(tmp_path / "s", tmp_path / "r").read_text()
    listed = re.findall(r"\| 45 mm \| ([0-9.]+) \| (\d+) \| lost_track", text)
    assert [(float(v), int(s)) for v, s in listed] == sorted(finished)


def test_the_j_trace_figure_draws_the_lowest_seeds_of_the_lowest_value_whatever_the_order():
    from activeeye_drake.analysis.estimator_study import TRACED_TRIALS, jacobian_traces
    trace = [[0.1, 1, 0.5], [0.2, 2, 0.1]]
    # Written as two workers would finish them: values and seeds interleaved,
    # and a shorter focal length (not the last cell) among them.
    finished = [(0.4, 3), (0.0, 7), (0.4, 0), (0.0, 5), (0.0, 1), (0.4, 2), (0.0, 6),
                (0.0, 2), (0.4, 1), (0.0, 4), (0.0, 3), (0.0, 0)]
    records = [record(value=value, seed=seed, jacobian_trace=trace) for value, seed in finished]
    records.append(record(focal=25.0, value=0.0, seed=0, jacobian_trace=trace))
    (drawn,) = jacobian_traces(records).values()
    assert [(r["sweep_value"], r["seed"], r["focal_mm"]) for r in drawn] == \
        [(0.0, seed, 45.0) for seed in range(TRACED_TRIALS)]


def test_a_method_run_on_fewer_seeds_says_of_how_many(tmp_path):
    records = [record(value=v, seed=s, error=(0.1, 0.1, 0.1)) for v in (0.0, 0.4)
               for s in range(4)]
    records += [record("ibvs:after_zoom", value=v, seed=s, error=(0.1, 0.1, 0.1),
                       converged=(v, s) != (0.4, 1)) for v in (0.0, 0.4) for s in range(2)]
    write_records(tmp_path / "sweeps" / "outliers", records, "{}")
    index = write_report(tmp_path / "sweeps", tmp_path / "pages").read_text()
    page = (tmp_path / "pages" / "outliers" / "report.md").read_text()
    assert "| 4 at every value | 2, 1 (of 2 each) |" in index
    assert "| uncalibrated | static | 45 | 4 at every value |" in page
    assert "| ibvs:after_zoom | static | 45 | 2, 1 (of 2 each) |" in page


def test_the_after_zoom_prediction_is_the_offset_times_one_minus_f0_over_f(tmp_path):
    records = [record(m, seed=s, focal=f, error=(0.0, 0.0, z))
               for s in range(3) for f in (25.0, 45.0)
               for m, z in (("uncalibrated", 0.01), ("calibrated:as_calibrated", 0.0),
                            ("ibvs:after_zoom", -0.6))]
    write_records(tmp_path / "m", records, "{}")
    text = write_report(tmp_path / "m", tmp_path / "r").read_text()
    assert text.startswith("# The calibrated methods beside the paper's")
    # The default approach offset 1.5 mm and initial focal length 25 mm:
    # 1.5 * (1 - 25/45) = 0.667 mm low.
    assert "| ibvs:after_zoom | 45 mm | -0.667 | -0.600 | -0.600 to -0.600 |" in text
    assert "`ibvs:after_zoom`: 6 of 6 converged; converged trials outside the bound: " \
           "3 of 3 at 45 mm." in text


def test_two_levels_are_compared_cell_by_cell_on_the_seeds_both_ran(tmp_path):
    a = [record(seed=s, error=(0.1, 0.0, 0.0), render_calls=100) for s in range(5)]
    b = [record(seed=s, error=(0.2, 0.0, 0.0), render_calls=0) for s in range(8)]
    write_records(tmp_path / "a", a)
    write_records(tmp_path / "b", b)
    text = write_report(tmp_path / "a", tmp_path / "r", tmp_path / "b").read_text()
    assert "## Rendered against projected, cell by cell" in text
    row = next(line for line in text.splitlines() if line.startswith("| static, 45 mm | 5 |"))
    # Every resample differs alike: the smallest p a 10000-resample bootstrap
    # gives (2 / 10000), times the 3 comparisons by Holm's method.
    assert "| 5 / 5 | 0.100 / 0.000 / 0.000 | 0.200 / 0.000 / 0.000 | " \
           "**+0.100 [+0.100, +0.100] (p 0.0006)** |" in row


def test_two_campaigns_are_named_by_level_only_where_that_is_all_that_differs(tmp_path):
    records = [record(seed=s, error=(0.1, 0.0, 0.0), render_calls=100) for s in range(5)]
    write_records(tmp_path / "default", records, "{}")
    write_records(tmp_path / "gl_ideal", records, "{sensor: {renderer: gl}, motion: ideal}")
    write_records(tmp_path / "gl_ideal_coarse", records,
                  "{sensor: {renderer: gl, window_along_edge_oversampling: 1}, motion: ideal}")
    text = write_report(tmp_path / "gl_ideal", tmp_path / "r1", tmp_path / "default").read_text()
    assert "## Rendered (gl), ideal motion against rendered, cell by cell" in text
    # Its windows sampled otherwise as well: the level alone would misname it.
    text = write_report(tmp_path / "gl_ideal_coarse", tmp_path / "r2",
                        tmp_path / "default").read_text()
    heading = next(line for line in text.splitlines() if line.endswith("cell by cell"))
    assert (tmp_path / "gl_ideal_coarse").as_posix()[1:] in heading
    assert (tmp_path / "default").as_posix() in heading


def test_a_directory_of_sweeps_gets_a_page_each_and_an_index(tmp_path):
    for name in ("outliers", "latency"):
        write_records(tmp_path / "sweeps" / name,
                      [record(value=v, seed=s, error=(0.1, 0.1, 0.1))
                       for v in (0.0, 0.2) for s in range(3)])
    index = write_report(tmp_path / "sweeps", tmp_path / "pages").read_text()
    assert index.startswith("# Robustness sweeps")
    for name in ("outliers", "latency"):
        assert f"]({name}/report.md)" in index
        assert (tmp_path / "pages" / name / "report.md").is_file()
    assert index.count("3 at every value") == 2


def test_every_test_the_faults_page_names_exists():
    assert missing_tests() == []
    assert missing_tests([TRIAL_FAULTS[0].__class__("x", "y", ("test_faults.py::test_nothing",))]
                         ) == ["test_faults.py::test_nothing"]
    assert len(COMMAND_FAULTS) >= 10


GENERATED = ["report/report.md", "baseline_report/report.md", "workspace_report/report.md",
             "robustness_report/report.md", "estimators_report/report.md", "error_budget.md",
             "tracking.md", "speed.md", "faults.md", "kinematic_report/report.md",
             "estimators_kinematic_report/report.md", "workspace_kinematic_report/report.md",
             "gl_ideal_report/report.md", "gl_ideal_along_edge_report/report.md",
             "paper_lab_report/report.md", "paper_lab_dynamic_report/report.md",
             "paper_lab_causes_report/report.md", "paper_lab_consistency.md", "paper_bounds.md",
             "arms_kinematic_report/report.md", "arms_gl_ideal_report/report.md",
             "arms_methods_gl_ideal_report/report.md", "moving_target.md"]


@pytest.mark.parametrize("page", GENERATED)
def test_every_study_page_says_which_command_wrote_it(page):
    text = (ROOT / "docs" / page).read_text()
    assert re.search(r"^\*Written by `(activeeye|python) [^`]+` \(activeeye_drake [\d.]+, "
                     r"drake [\d.]+\)", text, re.MULTILINE), page


def test_readme_is_a_guide_of_at_most_300_lines_linking_every_study_page():
    text = (ROOT / "README.md").read_text()
    assert len(text.splitlines()) <= 300
    for page in GENERATED:
        assert f"docs/{page}" in text, page
    assert not re.search(r"\b(session|issue #?\d+|I (did|measured|found))\b", text)


def test_a_sweep_page_counts_refused_looks_and_recoveries_per_value(tmp_path):
    records = [record(value=v, seed=s, error=(0.1, 0.1, 0.1), looks=20 + 10 * s,
                      rejected_looks={"target_moved": s, "confirmed": 5},
                      recoveries=["the target left the view"] if (v and s == 0) else [])
               for v in (0.0, 0.4) for s in range(3)]
    write_records(tmp_path / "s", records)
    text = write_report(tmp_path / "s", tmp_path / "r").read_text()
    # Looks 20, 30, 40: median 30; refused 0, 1, 2 (confirmed ones are not
    # refusals): mean 1.0; one trial at 0.4 searched again.
    assert "| uncalibrated | 0 | 30 | 1.0 | 0 of 3 |" in text
    assert "| uncalibrated | 0.4 | 30 | 1.0 | 1 of 3 |" in text


def test_a_failure_is_counted_by_its_code_whether_structured_or_older_text():
    from activeeye_drake.analysis.statistics import failure_code
    assert failure_code({"failure": {"code": "lost_track", "detail": "a (b): c"},
                         "reason": "lost_track (a (b): c)"}) == "lost_track"
    # Records made before failures were structured.
    assert failure_code({"reason": "timeout: more than 150 looks"}) == "timeout"
    assert failure_code({"reason": "contact (reference_disk with target_disk)"}) == "contact"


def test_a_larger_campaign_says_which_estimator_differences_of_a_smaller_one_hold(tmp_path):
    rls = "Rls(forgetting=0.9, min_step_m=0.0015)"

    def campaign(seeds, rls_x, render_calls):
        return [record(seed=s, error=(0.1 * (1 + 0.1 * (s % 3)), 0.0, 0.0),
                       render_calls=render_calls) for s in range(seeds)] + \
            [{**record(seed=s, error=(rls_x * (1 + 0.1 * (s % 3)), 0.0, 0.0),
                       render_calls=render_calls),
              "estimator_config": rls,
              "campaign_key": ["uncalibrated", rls, "static", 45.0, s, None]}
             for s in range(seeds)]

    # Every Rls error twice Broyden's in the small campaign; equal in the large one.
    write_records(tmp_path / "large", campaign(40, 0.1, 0))
    write_records(tmp_path / "small", campaign(10, 0.2, 100))
    text = write_report(tmp_path / "large", tmp_path / "r", tmp_path / "small").read_text()
    section = text.split("## The estimator differences, here (projected)")[1]
    row = next(line for line in section.splitlines() if line.startswith("| static | 45 mm | Rls | X"))
    assert row.endswith("| does not hold here |")
    assert "+0.000 (40;" in row and "(10;" in row


def test_an_estimator_campaign_with_a_wide_search_is_still_an_estimator_study(tmp_path):
    rls = "Rls(forgetting=0.9, min_step_m=0.0015)"
    records = [record(seed=s, error=(0.1, 0.0, 0.0), wide_search=(s == 0)) for s in range(4)]
    records += [{**record(seed=s, error=(0.1, 0.0, 0.0)), "estimator_config": rls,
                 "campaign_key": ["uncalibrated", rls, "static", 45.0, s, None]}
                for s in range(4)]
    write_records(tmp_path / "e", records)
    text = write_report(tmp_path / "e", tmp_path / "r").read_text()
    assert text.startswith("# Jacobian estimators compared")
    assert "## Paired by seed" in text and "## Workspace" not in text


def test_an_estimator_is_named_by_its_tag_and_the_fields_set_away_from_their_defaults():
    from activeeye_drake.scenario import estimator_name
    from activeeye_drake.servo.estimators import Broyden, Rls
    assert estimator_name(Broyden()) == "Broyden"
    assert estimator_name(Rls()) == "Rls"
    assert estimator_name(Rls(forgetting=0.8)) == "Rls(forgetting=0.8)"


def test_a_page_names_estimators_as_their_records_do(tmp_path):
    label = "Rls(forgetting=0.8, min_step_m=0.0015)"
    records = [record(seed=s, error=(0.1, 0.0, 0.0), estimator_name="Broyden") for s in range(5)]
    records += [{**record(seed=s, error=(0.1, 0.0, 0.0)), "estimator_config": label,
                 "estimator_name": "Rls(forgetting=0.8)",
                 "campaign_key": ["uncalibrated", label, "static", 45.0, s, None]}
                for s in range(5)]
    write_records(tmp_path / "e", records)
    text = write_report(tmp_path / "e", tmp_path / "r").read_text()
    assert "| static | 45 mm | Rls(forgetting=0.8) | 5 |" in text


def _paired_campaigns(directory: Path, seeds, scale_static: float):
    """Two campaigns of two cells on ``seeds``: the second's static errors
    ``scale_static`` times the first's, its fixating errors the same."""
    rng = np.random.default_rng(seeds[0])
    a, b = [], []
    for head, scale in (("static", scale_static), ("fixating", 1.0)):
        for seed in seeds:
            error = rng.normal(0.0, 0.1, 3)
            a.append(record(head=head, seed=seed, error=error))
            b.append(record(head=head, seed=seed, error=scale * error))
    write_records(directory / "a", a)
    write_records(directory / "b", b)
    return directory / "a", directory / "b"


@pytest.mark.parametrize("again", [True, False])
def test_a_held_difference_is_tested_again_on_other_seeds(tmp_path, again):
    a, b = _paired_campaigns(tmp_path / "first", range(40), 1.5)
    a2, b2 = _paired_campaigns(tmp_path / "other", range(100, 140), 1.5 if again else 1.0)
    text = write_report(a, tmp_path / "r", compare_dir=b, recheck=(a2, b2)).read_text()
    # Static: 50 % larger on every pair (held on all three axes); fixating: none.
    assert "3 of 6 per-axis differences hold after the correction" in text
    assert "### The differences that held, on other seeds (seeds 100-139)" in text
    rows = [line for line in text.splitlines() if line.startswith("| static, 45 mm | ")]
    assert [row.split(" | ")[1] for row in rows[-3:]] == ["X", "Y", "Z"]
    assert all(row.endswith("| yes |" if again else "| no |") for row in rows[-3:])
    assert not any(line.startswith("| fixating, 45 mm | X |") for line in text.splitlines())
    assert f"{3 if again else 0} of 3 held again" in text


def test_the_numbers_table_gives_spreads_unsigned_and_no_extreme_of_a_missing_sign(tmp_path):
    # Every X error positive: no largest negative X error exists.
    records = [record(seed=s, error=(0.1 + 0.1 * s, -0.05 * (s + 1), 0.02 * (s - 1)))
               for s in range(3)]
    write_records(tmp_path / "c", records)
    text = write_report(tmp_path / "c", tmp_path / "r").read_text()
    row = next(line for line in text.splitlines() if line.startswith("| static | 45 mm |")
               and "| X |" in line)
    cells = [c.strip() for c in row.strip("|").split("|")]
    max_plus, max_minus, mean, std, rms = cells[6:11]
    assert max_plus == "+0.300" and max_minus == "-" and mean == "+0.200"
    assert std == f"{np.std([0.1, 0.2, 0.3], ddof=1):.3f}"
    assert rms == f"{np.sqrt(np.mean(np.square([0.1, 0.2, 0.3]))):.3f}"


def test_the_legend_names_the_windows_it_draws():
    from activeeye_drake.rig.corner_tracking import CameraObservation, DiskObservation
    from activeeye_drake.views.overlay import LEGEND_ROW_PX, tracking_legend
    lost = DiskObservation(found=False, reason="out_of_view")
    observation = CameraObservation(0.0, np.array([320.0, 240.0]), lost, lost)
    assert tracking_legend(observation, 320).shape[0] == 2 * LEGEND_ROW_PX + 6
    assert tracking_legend(observation, 320, windows=4).shape[0] == 3 * LEGEND_ROW_PX + 6

"""Campaigns: resumable, crash-proof, the same on a Dask cluster; the report."""

import json
import re
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from activeeye_drake.campaigns.results import RESULTS_FILE
from activeeye_drake.campaigns.grid import campaign_tasks, cell_scenario
from activeeye_drake.campaigns.campaign import run_campaign
from activeeye_drake.campaigns.local_pool import deal_by_seed
from activeeye_drake.analysis.paper_findings import findings
from activeeye_drake.analysis.report import write_report
from activeeye_drake.analysis.statistics import campaign_statistics
from activeeye_drake.scenario import ScenarioError, load_scenario

# One cell (static head, 25 mm): the cheapest real trials.
ONE_CELL = "{campaign: {heads: [static], focal_lengths_mm: [25.0], trials_per_cell: 3}}"
BROYDEN = "Broyden(min_step_m=0.0015, max_relative_change=0.3)"
COMPARED = ("error_mm", "q_arm", "iterations", "converged", "reason", "X_W_target")


def keys(path):
    return [tuple(json.loads(line)["campaign_key"]) for line in path.read_text().splitlines()]


def test_grid_is_the_scenarios():
    scenario = load_scenario(scenario_text="{campaign: {trials_per_cell: 4, first_seed: 10}}")
    tasks = campaign_tasks(scenario)
    assert len(tasks) == 2 * 3 * 4
    assert {t.seed for t in tasks} == {10, 11, 12, 13}
    assert {t.key for t in tasks if t.head == "fixating" and t.focal_mm == 45.0} == {
        ("uncalibrated", BROYDEN, "fixating", 45.0, s, None) for s in range(10, 14)}


def test_every_estimator_and_method_gets_its_cells_with_one_key_shape():
    scenario = load_scenario(scenario_text=(
        "{campaign: {methods: [!Uncalibrated {}, !Calibrated {condition: after_zoom}],"
        " heads: [static, fixating, turned],"
        " focal_lengths_mm: [45.0], trials_per_cell: 2, estimators: [!Broyden {}, !Rls {}]},"
        " trial: {head_turn: {turn_deg: [1.0, 0.0]}}}"))
    tasks = campaign_tasks(scenario)
    # 2 estimators x 3 heads x 2 seeds, and the baseline's still heads (static,
    # turned: its fixation is a condition) x 2 seeds.
    assert len(tasks) == 12 + 4
    assert {t.head for t in tasks if t.method != "uncalibrated"} == {"static", "turned"}
    assert {len(t.key) for t in tasks} == {6}
    assert len({t.key for t in tasks}) == len(tasks)
    rls = next(t for t in tasks if t.estimator.startswith("Rls"))
    cell = cell_scenario(scenario, rls)
    assert type(cell.servo.estimator).__name__ == "Rls"
    static = next(t for t in tasks if t.head == "static" and t.method == "uncalibrated")
    assert not any(cell_scenario(scenario, static).trial.head_turn.turn_deg)
    assert any(cell_scenario(scenario, rls).trial.head_turn.turn_deg) == (rls.head == "turned")


def test_workers_are_dealt_whole_seeds_in_turn():
    tasks = campaign_tasks(load_scenario("sims/paper_experiment.yaml"))
    queues = deal_by_seed(tasks, 2)
    assert sorted((t.key for q in queues for t in q)) == sorted(t.key for t in tasks)
    seeds = [{t.seed for t in q} for q in queues]
    assert seeds[0].isdisjoint(seeds[1])
    assert [len(q) for q in queues] == [150, 150]          # 25 seeds x 6 cells each
    # Each queue keeps the grid's order (cell by cell).
    assert list(queues[0]) == [t for t in tasks if t.seed in seeds[0]]


def test_a_law_given_fewer_trials_runs_the_first_seeds_of_the_others():
    scenario = load_scenario(scenario_text=(
        "{campaign: {methods: [!Uncalibrated {}, !Ibvs {condition: after_zoom}],"
        " heads: [static], focal_lengths_mm: [25.0, 45.0], trials_per_cell: 5,"
        " first_seed: 3, trials_per_law: {Ibvs: 2}}}"))
    tasks = campaign_tasks(scenario)
    seeds = {(m, f): sorted(t.seed for t in tasks if (t.method, t.focal_mm) == (m, f))
             for m in ("uncalibrated", "ibvs:after_zoom") for f in (25.0, 45.0)}
    assert seeds[("uncalibrated", 25.0)] == seeds[("uncalibrated", 45.0)] == [3, 4, 5, 6, 7]
    assert seeds[("ibvs:after_zoom", 25.0)] == seeds[("ibvs:after_zoom", 45.0)] == [3, 4]
    # Every cell's own one-cell scenario is a valid scenario.
    for task in tasks:
        assert cell_scenario(scenario, task).servo.controller.method_name() == task.method


def test_a_campaign_with_fewer_trials_for_a_law_runs_them(tmp_path):
    scenario = load_scenario(scenario_text=(
        "{sensor: {fidelity: kinematic}, campaign: {methods: [!Uncalibrated {},"
        " !Ibvs {condition: as_calibrated}], heads: [static], focal_lengths_mm: [25.0],"
        " trials_per_cell: 2, trials_per_law: {Ibvs: 1}}}"))
    records = run_campaign(scenario, tmp_path, workers=1, progress=False)
    assert sorted((r["method"], r["seed"], r["status"]) for r in records) == [
        ("ibvs:as_calibrated", 0, "finished"), ("uncalibrated", 0, "finished"),
        ("uncalibrated", 1, "finished")]


@pytest.mark.parametrize("value, named", [
    ("{Ibvs: 2}", "names 'Ibvs', not a law of campaign.methods (Uncalibrated)"),
    ("{Uncalibrated: 0}", "campaign.trials_per_law.Uncalibrated = 0 must be a whole number"),
    ("[2]", "campaign.trials_per_law = [2] must be a mapping of strings to integers"),
])
def test_trials_per_law_names_a_bad_value(value, named):
    with pytest.raises(ScenarioError, match=re.escape(named)):
        load_scenario(scenario_text=f"{{campaign: {{trials_per_law: {value}}}}}")


def test_killed_campaign_resumes_losing_nothing_and_repeating_nothing(tmp_path):
    command = [sys.executable, "-m", "activeeye_drake.cli", "campaign", "--out", str(tmp_path),
               "--workers", "1", "--scenario_text", ONE_CELL]
    results = tmp_path / RESULTS_FILE
    process = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 300
    while time.time() < deadline and not (results.exists() and results.read_text().count("\n")):
        time.sleep(0.2)
    process.send_signal(signal.SIGKILL)
    process.wait()
    before = results.read_text().splitlines()
    assert 1 <= len(before) < 3
    # A crash in the middle of a write leaves a partial line: it must not count.
    with results.open("a") as f:
        f.write('{"seed": 2, "campaign_key": ["uncalibrated", "Broyden(')
    finished = subprocess.run(command, capture_output=True, text=True, timeout=600)
    assert finished.returncode == 0, finished.stderr
    after = results.read_text().splitlines()
    assert after[:len(before)] == before                     # nothing lost or rewritten
    assert sorted(keys(results)) == [("uncalibrated", BROYDEN, "static", 25.0, s, None)
                                     for s in range(3)]  # nothing twice
    # A third run has nothing left to do.
    again = subprocess.run(command, capture_output=True, text=True, timeout=300)
    assert again.returncode == 0 and results.read_text().splitlines() == after


def test_local_cluster_gives_the_pools_results(tmp_path):
    distributed = pytest.importorskip("distributed")
    scenario = load_scenario(scenario_text=ONE_CELL)
    pool = run_campaign(scenario, tmp_path / "pool", trials=2, workers=2, progress=False)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        dask = run_campaign(scenario, tmp_path / "dask", trials=2, scheduler=cluster.scheduler_address,
                            progress=False)
    by_key = {tuple(r["campaign_key"]): r for r in pool}
    assert len(dask) == len(pool) == 2
    for record in dask:
        twin = by_key[tuple(record["campaign_key"])]
        for key in COMPARED:
            assert record[key] == twin[key], key


def test_a_crashed_trial_is_recorded_and_a_run_of_crashes_alone_says_so(tmp_path):
    # An arm that cannot start where the seed asks (no IK solution) crashes the
    # trial's set-up; the campaign records it and runs the next.
    scenario = load_scenario(scenario_text=(
        "{campaign: {heads: [static], focal_lengths_mm: [25.0], trials_per_cell: 1},"
        " trial: {randomization: {reference_distance_m: [2.0, 2.0]}}}"))
    # Its only trial crashed: the run says so (not a success), its record kept.
    with pytest.raises(ScenarioError, match=r"^every one of the 1 trials of this run crashed "
                       r"\(the last: crashed \(RuntimeError: no arm pose.*their records and "
                       r"tracebacks are in .*trials.jsonl$"):
        run_campaign(scenario, tmp_path, workers=1, progress=False)
    [record] = [json.loads(line) for line in (tmp_path / RESULTS_FILE).read_text().splitlines()]
    assert record["status"] == "crashed" and not record["converged"]
    assert "no arm pose" in record["reason"]
    assert keys(tmp_path / RESULTS_FILE) == [("uncalibrated", BROYDEN, "static", 25.0, 0, None)]


def test_a_run_whose_first_trials_all_crash_stops_keeping_them(tmp_path):
    scenario = load_scenario(scenario_text=(
        "{sensor: {fidelity: kinematic}, campaign: {heads: [static], focal_lengths_mm: [25.0],"
        " trials_per_cell: 12}, trial: {randomization: {reference_distance_m: [2.0, 2.0]}}}"))
    with pytest.raises(ScenarioError, match=r"^the first 8 trials of this run all crashed "
                       r"\(the last: crashed \(RuntimeError: no arm pose.*stopped: their "
                       r"records and tracebacks are in .*trials.jsonl$"):
        run_campaign(scenario, tmp_path, workers=1, progress=False)
    assert len(keys(tmp_path / RESULTS_FILE)) == 8


def test_a_sweep_runs_every_cell_at_each_value_and_each_cell_gets_its_value():
    scenario = load_scenario(scenario_text=(
        "{campaign: {methods: [!Uncalibrated {}, !Calibrated {condition: as_calibrated}],"
        " heads: [static],"
        " focal_lengths_mm: [25.0], trials_per_cell: 2,"
        " sweep: {parameter: 'trial.head_turn.turn_deg[1]', values: [0.0, 0.5, 1.0]}}}"))
    tasks = campaign_tasks(scenario)
    assert len(tasks) == 3 * (2 + 2)
    assert {t.sweep_value for t in tasks} == {0.0, 0.5, 1.0}
    task = next(t for t in tasks if t.sweep_value == 0.5 and t.method != "uncalibrated")
    cell = cell_scenario(scenario, task)
    assert cell.trial.head_turn.turn_deg == [0.0, 0.5]
    assert scenario.trial.head_turn.turn_deg == [0.0, 0.0]       # the campaign's is unchanged
    gain = load_scenario(scenario_text="{campaign: {sweep: {parameter: servo.gain, "
                                       "values: [0.5]}}}")
    assert cell_scenario(gain, campaign_tasks(gain)[0]).servo.gain == 0.5


@pytest.mark.parametrize("sweep, named", [
    ("{parameter: servo.gian, values: [1]}", "no 'gian'"),
    ("{parameter: servo.controller, values: [1]}", "is not a number"),
    ("{parameter: servo.gain, values: []}", "has no values"),
    ("{parameter: servo.gain, values: [2.0]}", "servo.gain = 2.0"),
    ("{parameter: servo.max_looks, values: [10.5]}", "is an integer"),
])
def test_a_bad_sweep_is_named_in_one_line(sweep, named):
    from activeeye_drake.scenario import ScenarioError
    with pytest.raises(ScenarioError, match=named) as info:
        scenario = load_scenario(scenario_text=f"{{campaign: {{sweep: {sweep}}}}}")
        for task in campaign_tasks(scenario):
            cell_scenario(scenario, task)
    assert "\n" not in str(info.value)


def synthetic_campaign(path, rng, estimators=(BROYDEN,)):
    """Records shaped like the trial's: errors shrinking as 1/f, fixation
    alike; the second estimator, if any, ends with twice the Jacobian error."""
    with (path / RESULTS_FILE).open("w") as f:
        for k, estimator in enumerate(estimators):
            for head in ("static", "fixating"):
                for focal in (25.0, 35.0, 45.0):
                    for seed in range(40):
                        error = rng.normal(0, [0.3, 0.1, 0.1]) * 25 / focal
                        f.write(json.dumps(dict(
                            head=head, focal_mm=focal, seed=seed, converged=seed != 39,
                            iterations=9, looks=20 + k, reason="" if seed != 39 else "lost_track",
                            error_mm=error.tolist(), estimator_config=estimator,
                            jacobian_error=0.02 * (k + 1),
                            campaign_key=["uncalibrated", estimator, head, focal, seed,
                                          None])) + "\n")


def test_report_compares_estimators_on_their_own_records(tmp_path):
    rls = "Rls(forgetting=0.9, min_step_m=0.0015)"
    synthetic_campaign(tmp_path, np.random.default_rng(1), estimators=(BROYDEN, rls))
    text = write_report(tmp_path, tmp_path.with_name(tmp_path.name + "-report")).read_text()
    assert (tmp_path.with_name(tmp_path.name + "-report") / "fig_estimators.png").stat().st_size > 10_000
    rows = [line for line in text.splitlines() if line.startswith("| Rls | static | 25 mm")]
    assert len(rows) == 1
    cells = [c.strip() for c in rows[0].strip("|").split("|")]
    assert cells[3] == "39/40" and cells[4] == "21.0" and cells[-1] == "0.040"
    # Figs. 3-6 are the first estimator's alone: 40 trials a cell, not 80.
    assert "| static | 25 mm | 40 | 39 |" in text


def test_report_on_a_small_campaign(tmp_path):
    synthetic_campaign(tmp_path, np.random.default_rng(0))
    report = write_report(tmp_path, tmp_path.with_name(tmp_path.name + "-report"))
    text = report.read_text()
    for name in ("fig3_max_positive_error", "fig4_max_negative_error", "fig5_mean_error",
                 "fig6_std_error", "fig_convergence_iterations"):
        assert (tmp_path.with_name(tmp_path.name + "-report") / f"{name}.png").stat().st_size > 10_000
        assert f"{name}.png" in text
    assert "lost_track" in text                              # failures listed
    records = [json.loads(line) for line in (tmp_path / RESULTS_FILE).read_text().splitlines()]
    verdicts = {claim: verdict for claim, verdict, _ in
                findings(records, campaign_statistics(records))}
    assert verdicts["Accuracy improves as the focal length grows"] == "reproduced"
    assert verdicts["Depth error within the one-pixel bound"] == "yes"


@pytest.mark.parametrize("content, named", [
    ('{"head": "static", "campaign_key": ["uncalibrated", "", "static", 25.0, 0, null]}\n'
     'not json at all\n'
     '{"head": "static", "campaign_key": ["uncalibrated", "", "static", 25.0, 1, null]}\n',
     "line 2 is not a JSON record"),
    ('[1, 2, 3]\n', "line 1 is not a campaign trial record"),
    ('', "holds no trial records"),
])
def test_bad_results_files_give_one_line_errors(tmp_path, content, named):
    (tmp_path / RESULTS_FILE).write_text(content)
    result = subprocess.run([sys.executable, "-m", "activeeye_drake.cli", "report", str(tmp_path),
                             "--out", str(tmp_path.with_name(tmp_path.name + "-r"))],
                            capture_output=True, text=True,
                            timeout=120)
    assert result.returncode == 2
    lines = [l for l in result.stderr.splitlines() if l.startswith("activeeye:")]
    assert len(lines) == 1 and named in lines[0], result.stderr


def test_missing_results_and_unknown_keys_are_refused(tmp_path):
    for args, named in ((["report", str(tmp_path / "none"), "--out", str(tmp_path)], "none"),
                        (["campaign", "--out", str(tmp_path), "--scenario_text",
                          "{campaign: {cells: 3}}"], "cells")):
        result = subprocess.run([sys.executable, "-m", "activeeye_drake.cli", *args],
                                capture_output=True, text=True, timeout=120)
        assert result.returncode == 2
        assert named in result.stderr and "Traceback" not in result.stderr


def test_report_draws_a_sweep_per_method_against_its_values(tmp_path):
    """Synthetic records: the error grows with the swept value for one method
    and not for the other; the report's sweep table must say so, per value."""
    rng = np.random.default_rng(2)
    with (tmp_path / RESULTS_FILE).open("w") as f:
        for method, growth in (("uncalibrated", 0.0), ("calibrated:after_zoom", 1.0)):
            for value in (0.0, 1.0, 2.0):
                for seed in range(20):
                    error = rng.normal(0, 0.05, 3) + [0.0, 0.0, growth * value * 0.3]
                    f.write(json.dumps(dict(
                        head="static", focal_mm=45.0, seed=seed, converged=True,
                        iterations=9, looks=20, method=method, estimator_config=BROYDEN,
                        sweep_parameter="lens.focal_error", sweep_value=value,
                        error_mm=error.tolist(), reason="",
                        campaign_key=[method, BROYDEN, "static", 45.0, seed, value])) + "\n")
    text = write_report(tmp_path, tmp_path.with_name(tmp_path.name + "-report")).read_text()
    figure = tmp_path.with_name(tmp_path.name + "-report") / "fig_sweep_lens_focal_error_45mm.png"
    assert figure.stat().st_size > 10_000 and figure.name in text
    rows = {(c[0], c[2]): c for c in ([x.strip() for x in line.strip("|").split("|")]
                                      for line in text.splitlines()
                                      if line.startswith("| calibrated:after_zoom | static |")
                                      or line.startswith("| uncalibrated | static |"))
            if len(c) == 8}
    # The bound at 45 mm is 0.456 mm in Z: 0.6 mm of growth leaves it.
    assert float(rows[("calibrated:after_zoom", "2")][6]) > 0.456 > float(
        rows[("uncalibrated", "2")][6])
    assert rows[("calibrated:after_zoom", "0")][7].endswith("100 %")


@pytest.mark.parametrize("bad_last_line", ["garbage\n", '{"seed": 2, "campaign_key": [\n',
                                           '{"seed": 2, "camp'])
def test_a_bad_last_line_with_or_without_its_newline_is_repaired_on_resume(tmp_path,
                                                                            bad_last_line):
    kinematic = ("{sensor: {fidelity: kinematic}, campaign: {heads: [static], "
                 "focal_lengths_mm: [25.0], trials_per_cell: %d}}")
    run_campaign(load_scenario(scenario_text=kinematic % 2), tmp_path, workers=1,
                 progress=False)
    results = tmp_path / RESULTS_FILE
    before = results.read_text()
    results.write_text(before + bad_last_line)
    run_campaign(load_scenario(scenario_text=kinematic % 3), tmp_path, workers=1,
                 progress=False, say=lambda _: None)
    text = results.read_text()
    # The two records kept byte for byte, the bad line gone, the third after them.
    assert text.startswith(before) and bad_last_line not in text
    assert [k[4] for k in keys(results)] == [0, 1, 2]
    # And the file reads back whole: a third run has nothing to do and says nothing.
    said = []
    run_campaign(load_scenario(scenario_text=kinematic % 3), tmp_path, workers=1,
                 progress=False, say=said.append)
    assert results.read_text() == text and said == []

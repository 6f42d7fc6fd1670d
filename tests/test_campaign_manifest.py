"""A campaign's provenance: its manifest, its records' scenario hash, and
refusals of anything that would mix two scenarios' records."""

import importlib.metadata
import json

import pytest
from pydrake.common.yaml import yaml_dump_typed

from activeeye_drake.analysis.pages import records_provenance
from activeeye_drake.analysis.report import write_report
from activeeye_drake.campaigns.results import RESULTS_FILE
from activeeye_drake.campaigns.campaign import run_campaign
from activeeye_drake.campaigns.provenance import MANIFEST_FILE, first_difference, scenario_hash
from activeeye_drake.scenario import ScenarioError, load_scenario

# One projected cell: real trials, about a second each.
ONE_CELL = ("{sensor: {fidelity: projected}, "
            "campaign: {heads: [static], focal_lengths_mm: [25.0], trials_per_cell: 1}}")


@pytest.fixture(scope="module")
def campaign(tmp_path_factory):
    """A one-trial projected campaign, run once for the module."""
    out = tmp_path_factory.mktemp("campaign")
    scenario = load_scenario(scenario_text=ONE_CELL)
    run_campaign(scenario, out, workers=1, progress=False,
                 command_line=["activeeye", "campaign", "--out", str(out)])
    return out, scenario


def test_manifest_names_the_scenario_versions_and_command(campaign):
    out, scenario = campaign
    manifest = json.loads((out / MANIFEST_FILE).read_text())
    # The YAML every worker received loads back to the campaign's scenario.
    assert yaml_dump_typed(load_scenario(scenario_text=manifest["scenario"])) == \
        yaml_dump_typed(scenario)
    assert manifest["scenario_hash"] == scenario_hash(yaml_dump_typed(scenario))
    assert manifest["drake_version"] == importlib.metadata.version("drake")
    assert manifest["package_version"] == importlib.metadata.version("activeeye_drake")
    assert manifest["command_line"] == f"activeeye campaign --out {out}"
    records = [json.loads(line) for line in (out / RESULTS_FILE).read_text().splitlines()]
    assert [r["scenario_hash"] for r in records] == [manifest["scenario_hash"]]


@pytest.mark.parametrize("change, named", [
    ("{sensor: {fidelity: rendered}}", 'sensor.fidelity: "projected" -> "rendered"'),
    ("{servo: {gain: 0.3}}", "servo.gain: 0.7 -> 0.3"),
    ("{servo: {estimator: !Rls {}}}", "servo.estimator"),
    ("{campaign: {focal_lengths_mm: [25.0, 35.0]}}", "campaign.focal_lengths_mm"),
])
def test_a_rerun_with_another_scenario_is_refused_naming_the_key(campaign, change, named):
    out, _ = campaign
    before = (out / RESULTS_FILE).read_text()
    other = load_scenario(None, ONE_CELL, change)
    with pytest.raises(ScenarioError, match="first difference") as info:
        run_campaign(other, out, trials=3, workers=1, progress=False)
    assert named in str(info.value) and "\n" not in str(info.value)
    assert (out / RESULTS_FILE).read_text() == before       # nothing run, nothing written


def test_more_seeds_of_the_same_scenario_are_added(tmp_path):
    scenario = load_scenario(scenario_text=ONE_CELL)
    first = run_campaign(scenario, tmp_path, workers=1, progress=False)
    # --trials, or the same number in the scenario: the same campaign.
    more = run_campaign(load_scenario(None, ONE_CELL, "{campaign: {trials_per_cell: 2}}"),
                        tmp_path, workers=1, progress=False)
    assert len(first) == 1 and len(more) == 2
    assert sorted(r["seed"] for r in more) == [0, 1]
    assert len({r["scenario_hash"] for r in more}) == 1


def test_every_run_that_adds_trials_is_logged_and_records_name_their_revision(tmp_path):
    scenario = load_scenario(scenario_text=ONE_CELL)
    run_campaign(scenario, tmp_path, workers=1, progress=False,
                 command_line=["activeeye", "campaign", "one"])
    run_campaign(scenario, tmp_path, workers=1, progress=False)       # nothing to add
    run_campaign(scenario, tmp_path, trials=2, workers=1, progress=False,
                 command_line=["activeeye", "campaign", "two"])
    manifest = json.loads((tmp_path / MANIFEST_FILE).read_text())
    runs = manifest["runs"]
    assert [r["command_line"] for r in runs] == ["activeeye campaign one",
                                                 "activeeye campaign two"]
    assert [r["trials_before"] for r in runs] == [0, 1]
    records = [json.loads(line) for line in (tmp_path / RESULTS_FILE).read_text().splitlines()]
    assert [r["source_revision"] for r in records] == [r["source_revision"] for r in runs]
    # The provenance line counts the records by revision when several made them.
    records[0]["source_revision"] = "0123456789abcdef"
    runs[0]["source_revision"] = "0123456789abcdef"
    (tmp_path / MANIFEST_FILE).write_text(json.dumps(manifest))
    line = records_provenance(tmp_path, records)
    assert "1 by revision `0123456789ab`" in line and "several runs" in line


def test_trials_without_a_manifest_are_refused(tmp_path):
    (tmp_path / RESULTS_FILE).write_text(json.dumps(dict(
        seed=0, campaign_key=["uncalibrated", "", "static", 25.0, 0, None])) + "\n")
    with pytest.raises(ScenarioError, match="no campaign.json"):
        run_campaign(load_scenario(scenario_text=ONE_CELL), tmp_path, workers=1, progress=False)


def test_report_refuses_records_of_two_scenarios(tmp_path):
    with (tmp_path / RESULTS_FILE).open("w") as f:
        for seed, digest in enumerate(["aaaa", "aaaa", "bbbb"]):
            f.write(json.dumps(dict(
                head="static", focal_mm=25.0, seed=seed, converged=True, iterations=9,
                looks=20, error_mm=[0.0, 0.0, 0.0], reason="", scenario_hash=digest,
                campaign_key=["uncalibrated", "", "static", 25.0, seed, None])) + "\n")
    with pytest.raises(ScenarioError, match="2 scenarios") as info:
        write_report(tmp_path, tmp_path.with_name(tmp_path.name + "-report"))
    assert "aaaa: 2 records" in str(info.value) and "bbbb: 1 records" in str(info.value)


def test_first_difference_is_in_the_scenarios_order():
    a = yaml_dump_typed(load_scenario())
    b = yaml_dump_typed(load_scenario(scenario_text="{lens: {zoom_rate_mm_per_s: 10}, "
                                                    "servo: {gain: 0.5}}"))
    assert first_difference(a, b) == "lens.zoom_rate_mm_per_s: 20.0 -> 10.0"
    assert first_difference(a, a) is None


def test_the_number_of_seeds_is_not_part_of_the_scenarios_name():
    def named(text):
        return scenario_hash(yaml_dump_typed(load_scenario(scenario_text=text)))

    plain = named("{campaign: {trials_per_cell: 5}}")
    assert named("{campaign: {trials_per_cell: 50}}") == plain
    assert named("{campaign: {trials_per_cell: 50, trials_per_law: {Uncalibrated: 3}}}") == plain
    assert named("{campaign: {first_seed: 1}}") != plain

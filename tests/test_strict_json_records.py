"""Records are strict JSON (RFC 8259 has no NaN or Infinity): an undefined
number is written null, and files written before, with NaN, still read."""

import json
import math

from activeeye_drake.campaigns.campaign import run_campaign
from activeeye_drake.campaigns.results import RESULTS_FILE, append_record, read_results
from activeeye_drake.scenario import load_scenario


def strict_loads(line: str):
    """json.loads as a strict reader (Node's JSON.parse, jq) reads."""
    def refuse(constant):
        raise ValueError(f"{constant} is not JSON")
    return json.loads(line, parse_constant=refuse)


def test_a_calibrated_law_s_records_read_with_a_strict_reader(tmp_path):
    # IBVS has no estimated Jacobian: its condition number is undefined.
    scenario = load_scenario(scenario_text=(
        "{sensor: {fidelity: kinematic}, campaign: {methods: [!Ibvs {}], heads: [static], "
        "focal_lengths_mm: [25.0], trials_per_cell: 2}}"))
    run_campaign(scenario, tmp_path, workers=1, progress=False)
    records = [strict_loads(line) for line in (tmp_path / RESULTS_FILE).read_text().splitlines()]
    assert len(records) == 2
    assert all(r["jacobian_condition"] is None for r in records)
    manifest = strict_loads((tmp_path / "campaign.json").read_text())
    assert manifest["runs"]


def test_non_finite_numbers_are_written_null_at_any_depth(tmp_path):
    path = tmp_path / RESULTS_FILE
    append_record(path, dict(campaign_key=[1], a=math.nan, b=[1.0, math.inf],
                             c=dict(d=-math.inf, e=2.5)))
    assert strict_loads(path.read_text()) == dict(campaign_key=[1], a=None, b=[1.0, None],
                                                  c=dict(d=None, e=2.5))


def test_records_written_with_nan_before_still_read(tmp_path):
    path = tmp_path / RESULTS_FILE
    path.write_text('{"campaign_key": ["Uncalibrated", "", "static", 25.0, 0, null], '
                    '"jacobian_condition": NaN, "x": Infinity}\n')
    record, = read_results(path)
    assert math.isnan(record["jacobian_condition"]) and record["x"] == math.inf

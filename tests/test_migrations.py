"""A campaign made before a law's knobs moved into the law's config is
brought to today's keys: its records untouched but for their scenario hash,
the migration logged, and a rerun resumes it."""

import json

import yaml

from activeeye_drake.campaigns.results import RESULTS_FILE
from activeeye_drake.campaigns.campaign import run_campaign
from activeeye_drake.migrations import migrate_campaign, yaml_text
from activeeye_drake.campaigns.provenance import MANIFEST_FILE, scenario_hash
from activeeye_drake.scenario import MOVED_SERVO_KEYS, TagsAsKeys, load_scenario

CELL = ("{sensor: {fidelity: kinematic}, campaign: {methods: [!Uncalibrated {}, "
        "!Calibrated {condition: after_zoom}], heads: [static], focal_lengths_mm: [25.0], "
        "trials_per_cell: %d}}")


def _as_it_was(scenario_yaml: str) -> str:
    """The scenario in the layout before the move: every law knob back in servo."""
    tree = yaml.load(scenario_yaml, Loader=TagsAsKeys)
    servo = tree["servo"]
    for law in [servo["controller"], *tree["campaign"]["methods"]]:
        for key in MOVED_SERVO_KEYS:
            if key in law:
                servo[key] = law.pop(key)
    return yaml_text(tree)


def test_an_old_campaign_is_migrated_and_resumes(tmp_path):
    records = run_campaign(load_scenario(scenario_text=CELL % 1), tmp_path, workers=1,
                           progress=False)
    written = (tmp_path / RESULTS_FILE).read_text().splitlines()
    manifest = json.loads((tmp_path / MANIFEST_FILE).read_text())
    today = manifest["scenario_hash"]
    # Age it: the manifest and the records as the old layout made them.
    old_yaml = _as_it_was(manifest["scenario"])
    old_hash = scenario_hash(old_yaml)
    assert old_hash != today and "zoom_step_mm" in yaml.load(old_yaml, Loader=TagsAsKeys)["servo"]
    manifest.update(scenario=old_yaml, scenario_hash=old_hash)
    (tmp_path / MANIFEST_FILE).write_text(json.dumps(manifest))
    lines = [dict(json.loads(line), scenario_hash=old_hash)
             for line in (tmp_path / RESULTS_FILE).read_text().splitlines()]
    (tmp_path / RESULTS_FILE).write_text("".join(json.dumps(r) + "\n" for r in lines))
    moved = migrate_campaign(tmp_path)
    assert "servo.zoom_step_mm -> campaign.methods[0] !Uncalibrated zoom_step_mm" in moved
    assert "servo.converged_m -> campaign.methods[1] !Calibrated converged_m" in moved
    manifest = json.loads((tmp_path / MANIFEST_FILE).read_text())
    assert manifest["scenario_hash"] == today
    assert manifest["migrations"][-1]["from_hash"] == old_hash
    # Compared as written (a calibrated law's NaN condition number is not
    # equal to itself as a float).
    after = (tmp_path / RESULTS_FILE).read_text().splitlines()
    assert after == written
    assert {json.loads(line)["scenario_hash"] for line in after} == {today}
    assert migrate_campaign(tmp_path) == []                   # once is enough
    # The same campaign with more seeds resumes it.
    more = run_campaign(load_scenario(scenario_text=CELL % 2), tmp_path, workers=1,
                        progress=False)
    assert len(more) == 2 * len(records)


def test_records_with_nan_are_migrated_to_strict_json_values_unchanged(tmp_path):
    run_campaign(load_scenario(scenario_text=CELL % 1), tmp_path, workers=1, progress=False)
    strict_lines = (tmp_path / RESULTS_FILE).read_text().splitlines()
    # As records were written before: NaN where a number is undefined.
    loose = [json.loads(line) for line in strict_lines]
    for r in loose:
        r["jacobian_condition"] = float("nan") if r["jacobian_condition"] is None \
            else r["jacobian_condition"]
    (tmp_path / RESULTS_FILE).write_text("".join(json.dumps(r) + "\n" for r in loose))
    assert "NaN" in (tmp_path / RESULTS_FILE).read_text()
    said = migrate_campaign(tmp_path)
    assert said == ["1 record(s) with NaN or Infinity written as strict JSON (null)"]
    assert (tmp_path / RESULTS_FILE).read_text().splitlines() == strict_lines
    manifest = json.loads((tmp_path / MANIFEST_FILE).read_text())
    assert manifest["migrations"][-1]["strict_json_records"] == 1
    assert manifest["scenario_hash"] == json.loads(strict_lines[0])["scenario_hash"]
    assert migrate_campaign(tmp_path) == []

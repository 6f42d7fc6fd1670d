"""The published numbers are the code's: a few records of the paper campaign in
``docs/`` (rendered, projected, and rendered with the edge windows coarse along
their edges) rerun as a campaign worker runs them, with the same outcome and
the same error to 1e-9 mm.

A change that moves these moves every page that quotes the campaigns:
regenerate ``docs/campaign``, ``docs/campaign_projected`` or
``docs/campaign_window_along_edge`` (and what is made from them) in the same
change.
"""

import json
from pathlib import Path

import pytest

from activeeye_drake.campaigns.grid import campaign_tasks
from activeeye_drake.campaigns.worker import run_task
from activeeye_drake.campaigns.provenance import (MANIFEST_FILE, campaign_scenario_yaml,
                                                  scenario_hash)
from activeeye_drake.rig.resources import scenario_path
from activeeye_drake.scenario import load_scenario

DOCS = Path(__file__).resolve().parent.parent / "docs"
# (head, final focal length mm, seed): every cell once, rendered trials kept few.
RENDERED = [("static", 25.0, 0), ("fixating", 35.0, 1), ("static", 45.0, 7)]
PROJECTED = [(head, focal, seed) for head in ("static", "fixating")
             for focal, seeds in ((25.0, (0, 11)), (35.0, (3, 22)), (45.0, (7,)))
             for seed in seeds]


def _campaign(name: str):
    directory = DOCS / name
    manifest = json.loads((directory / MANIFEST_FILE).read_text())
    records = {(r["head"], r["focal_mm"], r["seed"]): r
               for r in map(json.loads, (directory / "trials.jsonl").read_text().splitlines())}
    return manifest, records


@pytest.mark.parametrize("name, override", [
    ("campaign", "{}"), ("campaign_projected", "{sensor: {fidelity: projected}}"),
    ("campaign_window_along_edge", "{sensor: {window_along_edge_oversampling: 1}}")])
def test_the_published_campaigns_are_of_the_shipped_scenario(name, override):
    """The campaign's scenario, read by today's loader (a key added since
    takes its default), is the shipped one."""
    manifest, records = _campaign(name)
    shipped = load_scenario(scenario_path("paper_experiment.yaml"), override)
    published = load_scenario(scenario_text=manifest["scenario"])
    assert (scenario_hash(campaign_scenario_yaml(published))
            == scenario_hash(campaign_scenario_yaml(shipped)))
    assert manifest["scenario_hash"] == scenario_hash(manifest["scenario"])
    assert {r["scenario_hash"] for r in records.values()} == {manifest["scenario_hash"]}
    assert len(records) == 300


@pytest.mark.parametrize("name, pinned", [("campaign", RENDERED),
                                          ("campaign_projected", PROJECTED),
                                          ("campaign_window_along_edge", [("fixating", 25.0, 2)])])
def test_pinned_records_are_what_the_code_gives(name, pinned):
    manifest, records = _campaign(name)
    scenario_yaml = manifest["scenario"]
    tasks = {(t.head, t.focal_mm, t.seed): t
             for t in campaign_tasks(load_scenario(scenario_text=scenario_yaml))}
    for key in pinned:
        stored, rerun = records[key], run_task(scenario_yaml, tasks[key])
        assert (rerun["converged"], rerun["reason"]) == (stored["converged"], stored["reason"])
        assert rerun["looks"] == stored["looks"], key
        assert rerun["error_mm"] == pytest.approx(stored["error_mm"], abs=1e-9, rel=0), key


# The moving-target study (docs/moving_target/face_kinematic): (method as
# its records name it, estimator tag, head, focal, speed mm/s, seed).
MOVING = [("uncalibrated", "Broyden", "static", 25.0, 1.0, 0),
          ("uncalibrated", "DynamicBroyden", "fixating", 45.0, 5.0, 3),
          ("ibvs+feed_forward:as_calibrated", None, "static", 45.0, 2.0, 1)]


def test_pinned_moving_target_records_are_what_the_code_gives():
    directory = DOCS / "moving_target" / "face_kinematic"
    manifest = json.loads((directory / MANIFEST_FILE).read_text())
    records = {tuple(r["campaign_key"]): r
               for r in map(json.loads, (directory / "trials.jsonl").read_text().splitlines())}
    tasks = campaign_tasks(load_scenario(scenario_text=manifest["scenario"]))
    for method, tag, head, focal, speed, seed in MOVING:
        task = next(t for t in tasks if (t.method, t.head, t.focal_mm, t.sweep_value, t.seed)
                    == (method, head, focal, speed, seed)
                    and (tag is None or t.estimator.startswith(tag + "(")))
        stored, rerun = records[task.key], run_task(manifest["scenario"], task)
        assert (rerun["converged"], rerun["reason"]) == (stored["converged"], stored["reason"])
        assert rerun["looks"] == stored["looks"], task.key
        assert rerun["error_mm"] == pytest.approx(stored["error_mm"], abs=1e-9, rel=0), task.key
        assert rerun["pursuit_path"] == stored["pursuit_path"], task.key

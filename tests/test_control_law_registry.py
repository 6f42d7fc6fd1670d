"""A control law is one module: its config registered under a YAML tag, and
its Controller. Here a toy law, defined in this test, is registered, named in
a scenario, run through a small campaign and reported on."""

import dataclasses as dc
import json

import numpy as np
import pytest

from activeeye_drake.analysis.report import write_report
from activeeye_drake.campaigns.results import RESULTS_FILE
from activeeye_drake.campaigns.grid import campaign_tasks
from activeeye_drake.campaigns.campaign import run_campaign
from activeeye_drake.scenario import (ControlLaw, ScenarioError, control_laws, load_scenario,
                                      method_names, register_control_law)
from activeeye_drake.servo.protocol import ControllerSummary, Done, LookAgain


@dc.dataclass
class HoldStillState:
    stage: str = "search"


class HoldStillController:
    """Looks until it has seen both corners in both images, then stops where it is."""

    def initial_state(self) -> HoldStillState:
        return HoldStillState()

    def act(self, state, look, situation):
        if look.u is None:
            return LookAgain("search", unusable=look.u_reason)
        return Done()

    def summary(self, state) -> ControllerSummary:
        return ControllerSummary(iterations=0, jacobian_condition=float("nan"), final_u=None,
                                 J=None, estimator="")

    def prediction(self, state):
        return None


@register_control_law
@dc.dataclass
class HoldStill(ControlLaw):
    """A toy law: the arm never moves."""

    patience_looks: int = 1

    def method_name(self) -> str:
        return "hold_still"

    def make_controller(self, servo, head):
        return HoldStillController()


def test_a_registered_law_is_a_tag_of_the_controller_and_of_campaign_methods():
    assert HoldStill in control_laws() and "hold_still" in method_names()
    scenario = load_scenario(scenario_text="{servo: {controller: !HoldStill {}}, campaign: "
                                           "{methods: [!Uncalibrated {}, !HoldStill {}]}}")
    assert isinstance(scenario.servo.controller, HoldStill)
    tasks = campaign_tasks(scenario, trials=1)
    # A law that learns no J runs with the still heads only.
    assert {t.method for t in tasks} == {"uncalibrated", "hold_still"}
    assert {t.head for t in tasks if t.method == "hold_still"} == {"static"}
    with pytest.raises(ScenarioError, match="!HoldStil is not a known tag"):
        load_scenario(scenario_text="{servo: {controller: !HoldStil {}}}")


def test_a_toy_law_runs_through_a_campaign_and_its_report(tmp_path):
    scenario = load_scenario(scenario_text=(
        "{sensor: {fidelity: projected}, campaign: {methods: [!Uncalibrated {}, !HoldStill {}], "
        "heads: [static], focal_lengths_mm: [25.0], trials_per_cell: 1}}"))
    records = run_campaign(scenario, tmp_path, workers=1, progress=False)
    by_method = {r["method"]: r for r in records}
    assert set(by_method) == {"uncalibrated", "hold_still"}
    still = by_method["hold_still"]
    assert still["converged"] and still["status"] == "finished"
    # The arm never moved: it ends where the seed started it, 8-15 cm away
    # (trial.randomization.reference_distance_m), unlike the paper's method.
    start_error_mm = 1000 * np.linalg.norm(np.subtract(still["p_W_reference_start"],
                                                       still["p_W_target_corner"]))
    assert np.linalg.norm(still["error_mm"]) == pytest.approx(start_error_mm, rel=0.05)
    assert 80 <= start_error_mm <= 150
    assert np.linalg.norm(by_method["uncalibrated"]["error_mm"]) < 1.0
    page = write_report(tmp_path, tmp_path.with_name(tmp_path.name + "-report")).read_text()
    assert "hold_still" in page
    stored = [json.loads(line) for line in (tmp_path / RESULTS_FILE).read_text().splitlines()]
    assert {r["campaign_key"][0] for r in stored} == {"uncalibrated", "hold_still"}

"""A trial is scored and labelled by what its lens and head did, and a
command a law cannot honour is refused before any work."""

import dataclasses as dc

import numpy as np
import pytest

from activeeye_drake.campaigns.grid import check_cells, campaign_tasks
from activeeye_drake.cli import trial_summary
from activeeye_drake.referee.paper import one_pixel_error_mm
from activeeye_drake.scenario import ControlLaw, ScenarioError, load_scenario, register_control_law
from activeeye_drake.servo.protocol import ControllerSummary, Done, LookAgain
from activeeye_drake.trial import build_trial, run_trial


class StayPutController:
    """Looks until both corners are seen, then ends where it is."""

    def initial_state(self):
        return StayPutState()

    def act(self, state, look, situation):
        return LookAgain("search", unusable=look.u_reason) if look.u is None else Done()

    def summary(self, state) -> ControllerSummary:
        return ControllerSummary(iterations=0, jacobian_condition=float("nan"), final_u=None,
                                 J=None, estimator="")

    def prediction(self, state):
        return None


@dc.dataclass
class StayPutState:
    stage: str = "search"


@register_control_law
@dc.dataclass
class StayPut(ControlLaw):
    """A law that neither zooms nor fixates (its capabilities: the defaults)."""

    def method_name(self) -> str:
        return "stay_put"

    def make_controller(self, servo, head):
        return StayPutController()


KINEMATIC = "{sensor: {fidelity: kinematic}, servo: {controller: !StayPut {}}}"


@pytest.mark.parametrize("text, named", [
    ("{servo: {final_focal_length_mm: 35}}", "asks stay_put to zoom"),
    ("{servo: {fixate: true}}", "asks stay_put to fixate the target, and that law does not"),
])
def test_a_command_the_law_cannot_honour_is_refused(text, named):
    with pytest.raises(ScenarioError, match=named):
        load_scenario(None, KINEMATIC, text)


def test_a_campaign_cell_the_law_cannot_run_is_refused_before_work():
    scenario = load_scenario(None, KINEMATIC, "{campaign: {methods: [!Uncalibrated {}, "
                             "!StayPut {}], heads: [static, fixating], "
                             "focal_lengths_mm: [25.0, 45.0], trials_per_cell: 1}}")
    tasks = campaign_tasks(scenario)
    # The fixating head is not one of its head modes: it is not in the grid.
    assert {t.head for t in tasks if t.method == "stay_put"} == {"static"}
    with pytest.raises(ScenarioError, match=r"cell \(method stay_put, head static, 45 mm\)"):
        check_cells(scenario, tasks)


def test_the_record_says_what_the_lens_and_head_did():
    still = run_trial(build_trial(load_scenario(None, KINEMATIC)), 1)
    assert still["final_focal_mm"] == pytest.approx(25.0) and still["fixated"] is False
    zoomed = run_trial(build_trial(load_scenario(None, "{sensor: {fidelity: kinematic}, servo: "
                                                 "{final_focal_length_mm: 45, fixate: true}}")), 1)
    assert zoomed["converged"]
    # The lens ends at its command, to the zoom check's tolerance.
    assert zoomed["final_focal_mm"] == pytest.approx(45.0, rel=0.01)
    assert zoomed["fixated"] is True
    assert trial_summary(zoomed).splitlines()[0].endswith("fixating head, final focal length 45 mm")


def test_the_summary_scores_by_the_focal_length_reached_not_the_one_asked():
    record = run_trial(build_trial(load_scenario(None, "{sensor: {fidelity: kinematic}}")), 1)
    # As if the lens had stopped at 35 mm of a 45 mm command, the head not
    # fixating, in a record from before records kept the bound they were
    # scored against (one_pixel_bound_mm): the summary takes the bound at
    # the focal length reached.
    record.update(focal_mm=45.0, fixate=True, final_focal_mm=35.0, fixated=False)
    del record["one_pixel_bound_mm"]
    summary = trial_summary(record)
    assert "static head, final focal length 35 mm" in summary
    bound = one_pixel_error_mm(35.0)
    assert "one-pixel bound at 35 mm" in summary and f"X ±{bound[0]:.3f}" in summary
    assert not np.isclose(bound[0], one_pixel_error_mm(45.0)[0])


def test_pages_score_each_trial_at_the_focal_length_its_lens_reached():
    from activeeye_drake.analysis.statistics import group_statistics
    # 1.2 mm deep: outside the bound at 45 mm (0.993 mm), inside at 25 mm (1.788).
    error = [1.2, 0.0, 0.0]
    reached = [dict(converged=True, iterations=5, error_mm=error, final_focal_mm=25.0)]
    asked = [dict(converged=True, iterations=5, error_mm=error)]      # an older record
    bound_45 = one_pixel_error_mm(45.0)
    assert group_statistics(reached, "static", 45.0, bound_45).inside_bound[0] == 1.0
    assert group_statistics(reached, "static", 45.0, bound_45).outside_bound == 0
    assert group_statistics(asked, "static", 45.0, bound_45).inside_bound[0] == 0.0

"""A command no arm or head could carry out (a NaN move, turn or zoom), or
an answer that is not an action at all, is a named failure of the trial, made
where the command leaves the servo: Drake never sees it (a NaN in the plant's
input stops the whole process in Drake's own checks), and a campaign records
the trial and goes on."""

import dataclasses as dc

import numpy as np
import pytest

from activeeye_drake.campaigns.campaign import run_campaign
from activeeye_drake.scenario import ControlLaw, load_scenario, register_control_law
from activeeye_drake.servo.protocol import (NON_FINITE_COMMAND, NOT_AN_ACTION, ControllerSummary,
                                            Done, LookAgain, MoveArm, TurnHead, Zoom,
                                            action_problem)
from activeeye_drake.trial import build_trial, run_trial

NAN = float("nan")
# What each kind of bad law answers once both corners are seen.
BAD_ANSWERS = {
    "move": MoveArm("approach", np.array([0.01, NAN, 0.0])),
    "turn": TurnHead("fixate", {"left_camera": np.array([np.inf, 0.0])}),
    "zoom": Zoom("zoom", NAN),
    "answer": 42,
}


@dc.dataclass
class BadState:
    stage: str = "search"


class BadController:
    """Looks until both corners are seen, then answers with ``answer``."""

    def __init__(self, answer):
        self.answer = answer

    def initial_state(self):
        return BadState()

    def act(self, state, look, situation):
        return LookAgain("search", unusable=look.u_reason) if look.u is None else self.answer

    def summary(self, state) -> ControllerSummary:
        return ControllerSummary(iterations=0, jacobian_condition=NAN, final_u=None, J=None,
                                 estimator="")

    def prediction(self, state):
        return None


@register_control_law
@dc.dataclass
class BadCommands(ControlLaw):
    """A law that answers a bad command (``kind``: a key of BAD_ANSWERS)."""

    kind: str = "move"

    def method_name(self) -> str:
        return f"bad_commands:{self.kind}"

    def make_controller(self, servo, head):
        return BadController(BAD_ANSWERS[self.kind])


def test_what_cannot_be_carried_out_is_named_with_its_command():
    assert action_problem(MoveArm("servo", np.zeros(3))) is None
    assert action_problem(Zoom("zoom", 35.0)) is None
    assert action_problem(BAD_ANSWERS["move"]) == (NON_FINITE_COMMAND,
                                                   "MoveArm move_m = [0.01, nan, 0.0]")
    assert action_problem(MoveArm("servo", np.zeros(2)))[0] == NON_FINITE_COMMAND
    assert action_problem(BAD_ANSWERS["turn"]) == (
        NON_FINITE_COMMAND, "TurnHead left_camera turn_rad = [inf, 0.0]")
    assert action_problem(BAD_ANSWERS["zoom"]) == (NON_FINITE_COMMAND, "Zoom to_mm = nan")
    assert action_problem(42) == (NOT_AN_ACTION, "the controller returned 42")
    assert action_problem(Done()) is None


@pytest.mark.parametrize("kind, code, named", [
    ("move", NON_FINITE_COMMAND, "MoveArm move_m = [0.01, nan, 0.0]"),
    ("turn", NON_FINITE_COMMAND, "TurnHead left_camera turn_rad = [inf, 0.0]"),
    ("zoom", NON_FINITE_COMMAND, "Zoom to_mm = nan"),
    ("answer", NOT_AN_ACTION, "the controller returned 42"),
])
@pytest.mark.parametrize("motion", ["ideal", "dynamic"])
def test_a_bad_command_fails_the_trial_by_name_before_it_reaches_the_rig(kind, code, named,
                                                                          motion):
    trial = build_trial(load_scenario(None, "{sensor: {fidelity: projected}, motion: %s, "
                                            "servo: {controller: !BadCommands {kind: %s}}}"
                                      % (motion, kind)))
    record = run_trial(trial, seed=0)
    assert record["converged"] is False
    assert record["failure"] == dict(code=code, detail=named)
    # The arm never left its start: nothing was commanded.
    np.testing.assert_allclose(record["p_W_reference_corner"], record["p_W_reference_start"],
                               atol=1e-3)


def test_a_campaign_records_the_bad_commands_trials_and_goes_on(tmp_path):
    scenario = load_scenario(scenario_text=(
        "{sensor: {fidelity: kinematic}, campaign: {methods: [!BadCommands {kind: move}, "
        "!Uncalibrated {}], heads: [static], focal_lengths_mm: [25.0], trials_per_cell: 2}}"))
    records = run_campaign(scenario, tmp_path, workers=1, progress=False, say=lambda _: None)
    by_method = {}
    for r in records:
        by_method.setdefault(r["method"], []).append(r)
    assert [r["failure"]["code"] for r in by_method["bad_commands:move"]] == [
        NON_FINITE_COMMAND] * 2
    assert all(r["status"] == "finished" for r in records)
    assert all(r["converged"] for r in by_method["uncalibrated"])

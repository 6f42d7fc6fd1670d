"""The paper's workspace claim: a far start is searched for wide,
approached at the wide angle and zoomed in on without losing sight; a
reference no view can see fails by name; a fixed (passive) head cannot."""

import numpy as np
import pytest

from activeeye_drake.analysis.workspace import start_direction, start_draws_by_direction
from activeeye_drake.referee.paper import one_pixel_error_mm
from activeeye_drake.scenario import ScenarioError, load_scenario
from activeeye_drake.servo import LOST_TRACK, REFERENCE_OUT_OF_VIEW
from activeeye_drake.servo.gaze import pair_centre, pair_point
from activeeye_drake.servo.protocol import Look
from activeeye_drake.rig.arms import arm_model, make_arm_control_plant
from activeeye_drake.scenario import ArmConfig
from activeeye_drake.motions import MAX_REST_RESETS, advance_to
from activeeye_drake.trial import START_ELBOW_MARGIN_DEG, build_trial, draw_setup, run_trial

PROJECTED = "{sensor: {fidelity: projected}}"
# A start 0.3 m from the target (the paper's directions: up and to a side);
# at 25 mm the reference is outside both images once the target is at its
# search goal (measured: lost_track without the wide search, below).
FAR = "{trial: {randomization: {reference_distance_m: [0.3, 0.3]}}}"


def far_trial(*more: str):
    return build_trial(load_scenario(None, PROJECTED, FAR,
                                     "{servo: {final_focal_length_mm: 45.0}}", *more))


def test_a_far_start_is_found_wide_and_ends_inside_the_bound():
    trial = far_trial()
    record = run_trial(trial, 1)
    assert record["converged"], record["reason"]
    assert record["wide_search"]
    # Out to the widest (k = 12.5 / 25) first, then in to 45 mm in stages.
    lens = trial.scenario.lens
    assert record["k_true"][0] == pytest.approx(lens.min_focal_length_mm
                                                / lens.initial_focal_length_mm, rel=0.01)
    assert np.prod(record["k_true"]) == pytest.approx(45.0 / lens.initial_focal_length_mm,
                                                      rel=0.01)
    assert np.all(np.abs(record["error_mm"]) <= one_pixel_error_mm(45.0))


def test_without_the_wide_search_the_same_start_is_lost():
    record = run_trial(far_trial("{servo: {controller: !Uncalibrated {wide_search: false}}}"), 1)
    assert not record["converged"]
    assert record["reason"].startswith(LOST_TRACK)


def test_a_reference_no_view_can_see_fails_by_name_after_a_bounded_search():
    # A lens whose widest is 20 mm: 0.35 m up at 60 degrees is more than
    # half the image's height away from the centred target (2 m x 240 px x
    # 10 um / 20 mm = 0.24 m).
    trial = build_trial(load_scenario(
        None, PROJECTED, "{lens: {min_focal_length_mm: 20.0}, servo: {final_focal_length_mm: 45.0}, "
        "trial: {randomization: {reference_distance_m: [0.35, 0.35], "
        "reference_elevation_deg: [60.0, 60.0]}}}"))
    record = run_trial(trial, 1)
    assert not record["converged"]
    assert record["reason"].startswith(REFERENCE_OUT_OF_VIEW)
    assert record["looks"] <= 15 and record["wide_search"]


def test_a_fixed_head_fails_a_far_start_at_its_first_look():
    record = run_trial(far_trial("{servo: {active_head: false, final_focal_length_mm: 25.0}}"), 1)
    assert not record["converged"]
    assert record["reason"].startswith(REFERENCE_OUT_OF_VIEW)
    assert record["looks"] == 1 and not record["active_head"] and not record["wide_search"]
    assert record["k_true"] == []


def test_starts_drawn_all_round_keep_their_distance_and_clear_the_target():
    trial = build_trial(load_scenario("sims/workspace.yaml"))
    r = trial.scenario.trial.randomization
    directions = []
    for seed in range(8):
        setup = draw_setup(trial, seed)
        plant = trial.rig.plant
        context = plant.CreateDefaultContext()
        plant.SetFreeBodyPose(context, plant.GetBodyByName("target_disk"), setup.X_W_target)
        corner = plant.GetFrameByName("target_corner").CalcPoseInWorld(context).translation()
        d = setup.p_W_reference_start - corner
        assert r.reference_distance_m[0] - 1e-9 <= np.linalg.norm(d) <= r.reference_distance_m[1]
        assert np.degrees(np.arcsin(d[2] / np.linalg.norm(d))) >= r.reference_elevation_deg[0] - 1e-6
        directions.append(np.arctan2(-d[0], d[1]))
    # All round: towards the head, away from it, and to both sides.
    assert np.ptp(np.cos(directions)) > 1.0 and np.ptp(np.sin(directions)) > 1.0


def test_the_pair_point_keeps_both_corners_off_the_principal_row():
    look = Look(time_s=0.0, u=None, u_reason="", target_reason={}, target_size_px=np.nan,
                target_uv={"left_camera": np.array([10.0, -60.0])},
                reference_uv={"left_camera": np.array([-50.0, 20.0])})
    # The mean u, the lower corner's v (image v points down): gazed to the
    # search's goal above the row, both corners end above it.
    np.testing.assert_allclose(pair_point(look, "left_camera"), [-20.0, 20.0])
    np.testing.assert_allclose(pair_centre(look, "left_camera"), [-20.0, -20.0])


@pytest.mark.parametrize("text, name", [
    ("{trial: {randomization: {reference_azimuth_deg: [-200, 0]}}}", "reference_azimuth_deg"),
    ("{trial: {randomization: {reference_distance_m: [0.3, 0.1]}}}", "reference_distance_m"),
    ("{servo: {active_head: false, final_focal_length_mm: 45.0}}", "active_head"),
    ("{campaign: {heads: [still]}}", "campaign.heads"),
])
def test_bad_workspace_settings_are_named(text, name):
    with pytest.raises(ScenarioError, match=name):
        load_scenario(scenario_text=text)


def test_starts_are_drawn_with_the_elbow_bent_where_the_arm_puts_the_corner():
    # Starts far out would need the stretched arm (joint 4 near 0), where it
    # cannot move outwards: they are drawn again (servo.elbow_bend_deg).
    trial = build_trial(load_scenario("sims/workspace.yaml"))
    bend = np.radians(trial.scenario.servo.elbow_bend_deg + START_ELBOW_MARGIN_DEG)
    plant = trial.rig.plant
    context = plant.CreateDefaultContext()
    for seed in range(8):
        setup = draw_setup(trial, seed)
        assert setup.q0[3] <= -bend + 1e-6
        plant.SetPositions(context, trial.rig.models.arm, setup.q0)
        corner = plant.GetFrameByName("reference_corner").CalcPoseInWorld(context).translation()
        np.testing.assert_allclose(corner, setup.p_W_reference_start, atol=1e-5)


def test_differential_ik_keeps_the_elbow_bent():
    trial = build_trial(load_scenario(None, PROJECTED))
    lower, upper = trial.diff_ik.get_parameters().get_joint_position_limits()
    assert upper[3] == pytest.approx(-np.radians(trial.scenario.servo.elbow_bend_deg))
    assert lower[3] == pytest.approx(-np.radians(120.0 - trial.scenario.servo.joint_margin_deg))


def test_a_target_the_arm_cannot_reach_is_named():
    # 2 m out from the robot's base: beyond the IIWA's 0.82 m and the disk's.
    trial = build_trial(load_scenario(None, PROJECTED,
                                      "{target_disk_pose: {xyz_m: [2.0, 0.0, 0.5]}}"))
    with pytest.raises(RuntimeError, match="target corners"):
        draw_setup(trial, 0)


def test_a_step_the_solver_cannot_take_at_rest_is_taken_from_rest():
    # Seed 32 of the workspace: the arm held still through the wide search's
    # zoom, at a pose where Drake's SAP fails to converge from within
    # round-off of rest (the plant alone reproduces it). The trial zeroes
    # the residual speeds, goes on, says so, and ends inside the bound.
    trial = build_trial(load_scenario("sims/workspace.yaml",
                                      "{servo: {final_focal_length_mm: 25.0}}"))
    record = run_trial(trial, 32)
    assert record["solver_rest_resets"] >= 1
    assert record["converged"], record["reason"]
    assert np.all(np.abs(record["error_mm"]) <= one_pixel_error_mm(25.0))


class _FailingSimulator:
    """Stands in for a Simulator whose every step fails in SAP."""

    def __init__(self, context):
        self.context, self.initialised = context, 0

    def get_mutable_context(self):
        return self.context

    def AdvanceTo(self, t):
        raise RuntimeError("The SAP solver failed to converge at simulation time = 1.0.")

    def Initialize(self):
        self.initialised += 1


def test_a_solver_failure_away_from_rest_is_raised():
    plant = make_arm_control_plant(ArmConfig(), arm_model(ArmConfig()))
    context = plant.CreateDefaultContext()
    plant.SetVelocities(context, np.full(7, 1e-3))        # moving: a real failure
    with pytest.raises(RuntimeError, match="SAP"):
        advance_to(_FailingSimulator(context), plant, 2.0)
    plant.SetVelocities(context, np.full(7, 1e-9))        # at rest: reset, bounded
    simulator = _FailingSimulator(context)
    with pytest.raises(RuntimeError, match="SAP"):
        advance_to(simulator, plant, 2.0)
    assert simulator.initialised == MAX_REST_RESETS
    assert not np.any(plant.GetVelocities(context))


@pytest.mark.parametrize("offset, direction", [
    ([0.2, 0.0, 0.1], "towards the head"),     # the head stands at +x (2.75 m)
    ([-0.2, 0.0, 0.1], "away from the head"),
    ([0.0, 0.2, 0.1], "right"),                # +y: the right camera's side
    ([0.0, -0.2, 0.1], "left"),
])
def test_a_start_is_binned_by_its_direction_from_the_target(offset, direction):
    scenario = load_scenario(None)
    head = np.asarray(scenario.head.position_W_m)
    assert np.sign(head[0]) > 0                # the head is at +x of the target
    record = {"p_W_reference_start": np.add([0.75, 0.0, 0.45], offset).tolist(),
              "p_W_target_corner": [0.75, 0.0, 0.45]}
    assert start_direction(record) == direction


def test_start_draws_are_counted_once_a_seed_by_direction():
    corner = [0.75, 0.0, 0.45]
    record = {"seed": 3, "p_W_target_corner": corner,
              "p_W_reference_start": [0.95, 0.0, 0.5],                 # towards the head
              "draws": {"target": 1, "start": 3, "rejected_starts": [
                  {"p_W": [0.55, 0.0, 0.5], "why": "unreachable"},       # away from it
                  {"p_W": [0.75, 0.2, 0.5], "why": "touching"}]}}        # right
    counts = start_draws_by_direction([record, dict(record, head="fixating")])
    assert counts["towards the head"] == {"kept": 1, "unreachable": 0, "touching": 0}
    assert counts["away from the head"]["unreachable"] == 1
    assert counts["right"]["touching"] == 1
    assert start_draws_by_direction([{"seed": 0}]) == {}


def _synthetic(distance_m: float, converged: bool, reason: str = "", head="passive",
               focal=25.0, rms_error=0.1) -> dict:
    target = np.array([0.75, 0.0, 0.45])
    return dict(head=head, focal_mm=focal, converged=converged, reason=reason,
                p_W_target_corner=target.tolist(),
                p_W_reference_start=(target + [0.0, distance_m, 0.0]).tolist(),
                error_mm=[rms_error, 0.0, 0.0])


def test_failures_are_counted_out_to_the_distance_and_beyond_apart():
    from activeeye_drake.analysis.workspace import failure_reasons
    records = [_synthetic(0.2, False, "reference_out_of_view (left)"),
               _synthetic(0.39, False, "lost_track: right"),
               _synthetic(0.45, False, "reference_out_of_view (right)"),
               _synthetic(0.3, True)]
    assert failure_reasons(records, "passive", 25.0, (0.0, 0.4)) == {
        "reference_out_of_view": 1, "lost_track": 1}
    assert failure_reasons(records, "passive", 25.0, (0.4, float("inf"))) == {
        "reference_out_of_view": 1}
    assert sum(failure_reasons(records, "passive", 25.0).values()) == 3


def test_a_head_that_never_converged_does_not_count_against_the_focal_finding():
    from activeeye_drake.analysis.paper_findings import findings
    from activeeye_drake.analysis.statistics import campaign_statistics
    records = [dict(r, seed=s, iterations=9, looks=20, method="uncalibrated",
                    estimator_config="", campaign_key=[])
               for s in range(4) for r in (
                   _synthetic(0.2, True, head="static", focal=25.0, rms_error=0.2 + 0.01 * s),
                   _synthetic(0.2, True, head="static", focal=45.0, rms_error=0.1 + 0.01 * s),
                   _synthetic(0.2, s == 0, head="passive", focal=25.0),
                   _synthetic(0.2, False, "target_out_of_view", head="passive", focal=45.0))]
    verdict = {claim: (v, why) for claim, v, why in
               findings(records, campaign_statistics(records))}
    v, why = verdict["Accuracy improves as the focal length grows"]
    # Static improves on X on every seed (Y and Z are zero at both: no
    # difference to resolve); passive has no seed converged at 45 mm.
    assert "passive head: no seed converged at both 25 and 45 mm" in why and "nan" not in why
    assert "passive" not in why.split("; passive head")[0]
    assert v.startswith("not resolved at 4 seeds: 1 of 3 in the paper's direction, 0 against")
    assert "static X 0.215 -> 0.116 mm (-0.100" in why

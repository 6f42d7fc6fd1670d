"""Every failure reason, made to happen; and a stale Jacobian recovered from."""

import copy

import numpy as np
import pytest

from rig_helpers import move_target

from activeeye_drake.scenario import load_scenario
from activeeye_drake.servo import (ILL_CONDITIONED, JOINT_LIMIT, LOST_TRACK, NO_PROGRESS,
                                   OUT_OF_VIEW, TIMEOUT)
from activeeye_drake.trial import build_trial, run_trial, supervisor_memory


def trial_for(text: str = "{}"):
    return build_trial(load_scenario(scenario_text=text))


@pytest.fixture(scope="module")
def trial():
    return trial_for()


def test_hidden_target_is_out_of_view(trial):
    record = run_trial(trial, 0, on_context=lambda t, c: move_target(t, c, [0, 0, -3.0]))
    assert not record["converged"]
    assert record["reason"].startswith(OUT_OF_VIEW)


def test_target_that_pins_the_elbow_is_a_joint_limit(trial):
    # 0.3 m nearer the robot's base, still in view: the disk held facing the
    # head cannot get there. The elbow stops at the bound differential IK
    # keeps it inside (servo.joint_margin_deg from its limit), so the arm
    # stops short of its command with a joint pinned: joint_limit, not
    # target_out_of_reach (tests/test_servo_controllers.py tells the two apart).
    record = run_trial(trial, 0, on_context=lambda t, c: move_target(t, c, [-0.3, 0, 0]))
    assert not record["converged"]
    assert record["reason"] == JOINT_LIMIT
    bound = 120.0 - trial.scenario.servo.joint_margin_deg  # the elbow's limit is 120 deg
    assert abs(abs(np.degrees(record["q_arm"][3])) - bound) < 0.5


def test_frozen_tracker_is_lost_track(trial):
    def freeze(trial, context):
        tracker = trial.rig.trackers["left_camera"]
        if supervisor_memory(trial, context).stage == "approach":
            tracker.Freeze(tracker.GetMyMutableContextFromRoot(context))

    record = run_trial(trial, 0, during=freeze)
    assert not record["converged"]
    assert record["reason"].startswith(LOST_TRACK)


def test_head_turned_behind_the_estimators_back_is_recovered():
    # Mid-approach the right camera's pan-tilt unit turns by 1 degree of pan
    # without the supervisor knowing (trial.head_turn, a system between the
    # supervisor's command and the unit): its Jacobian no longer fits. By
    # design the servo learns from its own steps (Broyden) and re-probes when
    # it stops making progress; the trial must still end inside the one-pixel
    # bound.
    trial = trial_for("{trial: {head_turn: {turn_deg: [1.0, 0.0]}}}")
    pan_past_command = []

    def watch(trial, context):
        # The right unit's pan (the plant's) against the supervisor's command.
        plant = trial.rig.plant
        pan = plant.GetPositions(plant.GetMyContextFromRoot(context),
                                 trial.rig.models.pan_tilt["right_camera"])[0]
        command = supervisor_memory(trial, context).pan_tilt_command["right_camera"][0]
        pan_past_command.append(np.degrees(pan - command))

    record = run_trial(trial, 0, during=watch)
    assert record["head_turn_s"] is not None and record["head_turn_s"] < record["sim_time_s"]
    assert abs(pan_past_command[0]) < 0.01 and abs(pan_past_command[-1] - 1.0) < 0.01
    assert record["converged"], record["reason"]
    assert np.all(np.abs(record["error_mm"]) <= [1.79, 0.82, 0.82])


def test_arm_at_a_joint_limit_is_reported():
    trial = trial_for()

    def near_limit(trial, context):
        q = trial.rig.plant.GetPositions(trial.rig.plant.GetMyContextFromRoot(context),
                                         trial.rig.models.arm).copy()
        q[6] = np.radians(174.6)  # joint 7's limit is 175 degrees
        plant_context = trial.rig.plant.GetMyMutableContextFromRoot(context)
        trial.rig.plant.SetPositions(plant_context, trial.rig.models.arm, q)
        trial.diff_ik.SetPositions(trial.diff_ik.GetMyMutableContextFromRoot(context), q)
        memory = copy.deepcopy(supervisor_memory(trial, context))
        trial.control_plant.SetPositions(ctx := trial.control_plant.CreateDefaultContext(), q)
        memory.p_WE_command = trial.control_plant.GetFrameByName(
            "iiwa_link_ee").CalcPoseInWorld(ctx).translation()
        trial.supervisor.set_memory(trial.supervisor.GetMyMutableContextFromRoot(context),
                                    memory)

    record = run_trial(trial, 0, on_context=near_limit)
    assert record["reason"] == JOINT_LIMIT


def test_cameras_too_close_to_see_depth_give_an_ill_conditioned_jacobian():
    # A 5 mm baseline leaves the rsd row ~200 times weaker than the image rows.
    record = run_trial(trial_for("{head: {baseline_m: 0.005}}"), 0)
    assert record["reason"].startswith(ILL_CONDITIONED)


def test_a_servo_that_barely_moves_reports_no_progress():
    record = run_trial(trial_for("{servo: {gain: 0.01}}"), 0)
    assert record["reason"] == NO_PROGRESS


def test_every_stage_has_a_time_out():
    record = run_trial(trial_for("{servo: {stage_timeout_s: 0.3}}"), 0)
    assert record["reason"].startswith(TIMEOUT)
    assert "stage search" in record["reason"]

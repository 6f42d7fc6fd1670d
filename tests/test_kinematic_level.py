"""The kinematic fidelity level: an ideal arm that ends each move exactly at
its command, in the time its joints' limits allow, and the failures the
other levels name."""

import numpy as np
import pytest
from pydrake.math import RigidTransform

from rig_helpers import move_target

from activeeye_drake.fidelity.ideal_motion import ARM_LIMIT_SHARE, arm_move, solve_flange_pose
from activeeye_drake.fidelity.kinematic import KinematicRunner, _Move, next_on_grid
from activeeye_drake.referee.paper import one_pixel_error_mm
from activeeye_drake.scenario import load_scenario
from activeeye_drake.servo import JOINT_LIMIT
from activeeye_drake.trial import (build_trial, draw_setup, run_trial, servo_joint_limits,
                                   set_up_context, supervisor_memory)

KINEMATIC = "{sensor: {fidelity: kinematic}}"


@pytest.fixture(scope="module")
def trial():
    return build_trial(load_scenario(None, KINEMATIC))


def test_next_on_grid_is_strictly_after():
    assert next_on_grid(-np.inf, 0.02, 0.0) == 0.0
    assert next_on_grid(0.0, 0.02, 0.0) == pytest.approx(0.02)
    assert next_on_grid(0.04, 0.02, 0.005) == pytest.approx(0.045)
    assert next_on_grid(0.045, 0.02, 0.005) == pytest.approx(0.065)
    # 3 * 0.02 is 0.06000000000000001 in floating point: still one instant.
    assert next_on_grid(3 * 0.02, 0.02, 0.0) == pytest.approx(0.08)
    assert next_on_grid(np.inf, 0.02, 0.0) == np.inf


def flange_position(trial, q):
    plant = trial.control_plant
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, q)
    return plant.GetFrameByName("iiwa_link_ee").CalcPoseInWorld(context)


def test_the_flange_goes_exactly_to_a_reachable_command(trial):
    plant = trial.control_plant
    q_start = trial.arm_model.q0.copy()
    X_start = flange_position(trial, q_start)
    goal = RigidTransform(X_start.rotation(), X_start.translation() + [0.03, -0.05, 0.02])
    lower, upper = servo_joint_limits(trial.arm_model, trial.scenario.servo)
    q = solve_flange_pose(plant, plant.CreateDefaultContext(), plant.GetFrameByName(
        "iiwa_link_ee"), goal, q_start, lower, upper)
    X = flange_position(trial, q)
    assert np.linalg.norm(X.translation() - goal.translation()) < 1e-9
    np.testing.assert_allclose(X.rotation().matrix(), goal.rotation().matrix(), atol=1e-9)
    assert np.all(q >= lower) and np.all(q <= upper)
    # The nearest solution: a 6 cm move turns no joint by more than ~10 degrees.
    assert np.abs(q - q_start).max() < np.radians(10.0)


def test_an_unreachable_command_leaves_a_joint_at_its_bound(trial):
    plant = trial.control_plant
    q_start = trial.arm_model.q0.copy()
    X_start = flange_position(trial, q_start)
    goal = RigidTransform(X_start.rotation(), X_start.translation() + [1.0, 0.0, 0.0])
    lower, upper = servo_joint_limits(trial.arm_model, trial.scenario.servo)
    q = solve_flange_pose(plant, plant.CreateDefaultContext(), plant.GetFrameByName(
        "iiwa_link_ee"), goal, q_start, lower, upper)
    assert np.linalg.norm(flange_position(trial, q).translation() - goal.translation()) > 0.1
    assert np.any(np.isclose(q, lower, atol=1e-12) | np.isclose(q, upper, atol=1e-12))


def single_joint_time_s(distance: float, v: float, a: float) -> float:
    """The time-optimal rest-to-rest move of one joint (bang-coast-bang)."""
    if distance <= v * v / a:
        return 2.0 * np.sqrt(distance / a)
    return distance / v + v / a


def test_each_move_ends_exactly_at_its_command_in_the_time_its_limits_allow(trial):
    context = trial.diagram.CreateDefaultContext()
    set_up_context(trial, context, draw_setup(trial, 0))
    runner = KinematicRunner(trial)
    plant, iiwa = trial.rig.plant, trial.rig.models.arm
    samples = []
    move_world = runner._move_world

    def sampled(root, t):
        result = move_world(root, t)
        samples.append((t, plant.GetPositions(plant.GetMyContextFromRoot(root), iiwa).copy()))
        return result

    runner._move_world = sampled
    runner.run(context, trial.scenario.trial.max_sim_time_s)
    assert supervisor_memory(trial, context).stage == "done"
    moves = runner.arm_moves
    assert len(moves) >= 8  # three probes and their returns, servo steps, the final move
    v_max = ARM_LIMIT_SHARE * trial.control_plant.GetVelocityUpperLimits()
    a_max = ARM_LIMIT_SHARE * trial.control_plant.GetAccelerationUpperLimits()
    ends = [start + profile.duration_s for start, _, profile in moves]
    for i, (start, command, profile) in enumerate(moves):
        d = np.abs(profile.q_end - profile.q_start)
        # No faster than the slowest joint alone could go, at the joints' limits.
        slowest = max(single_joint_time_s(di, vi, ai) for di, vi, ai in zip(d, v_max, a_max)
                      if di > 0)
        assert profile.duration_s >= slowest - 1e-12
        assert profile.duration_s <= 2.0 * slowest + 1e-12
        # At its command from the move's end until the next move, exactly.
        following = moves[i + 1][0] if i + 1 < len(moves) else np.inf
        at_rest = [q for t, q in samples if ends[i] <= t <= following]
        assert at_rest, "no event while the arm stood at its command"
        for q in at_rest:
            np.testing.assert_array_equal(q, profile.q_end)
        X = flange_position(trial, profile.q_end)
        assert np.linalg.norm(X.translation() - command) < 1e-9
        # ... and not before: the supervisor's look came after the move ended.
        moving = [q for t, q in samples if start < t < ends[i] - 1e-9]
        for q in moving:
            assert not np.array_equal(q, profile.q_end)


def test_a_seeded_trial_ends_inside_the_one_pixel_bound(trial):
    record = run_trial(trial, 1)
    assert record["converged"], record["reason"]
    assert np.all(np.abs(record["error_mm"]) <= one_pixel_error_mm(25.0))
    assert record["render_calls"] == 0
    assert record["estimator_name"] == "Broyden"  # the default, by its tag
    # The trial's end, servo.rest_s after the servo's, on the supervisor's ticks.
    stage_s = record["stage_time_s"]
    assert stage_s["done"] == pytest.approx(trial.scenario.servo.rest_s, abs=1e-9)


@pytest.mark.parametrize("shift_m, elbow_deg", [
    # 0.3 m nearer the base: the elbow stops at differential IK's bound
    # (servo.joint_margin_deg inside its 120 degree limit) ...
    (-0.3, -(120.0 - 8.0)),
    # ... 0.3 m further out: at the bend the servo keeps (servo.elbow_bend_deg).
    (0.3, -20.0)])
def test_a_target_the_arm_cannot_follow_is_a_joint_limit(trial, shift_m, elbow_deg):
    assert trial.scenario.servo.joint_margin_deg == 8.0
    assert trial.scenario.servo.elbow_bend_deg == 20.0
    record = run_trial(trial, 0, on_context=lambda t, c: move_target(t, c, [shift_m, 0, 0]))
    assert not record["converged"]
    assert record["reason"] == JOINT_LIMIT
    assert np.degrees(record["q_arm"][3]) == pytest.approx(elbow_deg, abs=1e-6)


def test_what_the_kinematic_level_cannot_do_is_refused(trial):
    with pytest.raises(ValueError, match="needs a Simulator: not on ideal motion"):
        run_trial(trial, 0, during=lambda t, c: None)


def test_a_head_turn_behind_the_servos_back_turns_the_unit_by_exactly_that():
    trial = build_trial(load_scenario(None, "{sensor: {fidelity: kinematic}, trial: "
                                            "{head_turn: {turn_deg: [1.0, 0.0]}}}"))
    context = trial.diagram.CreateDefaultContext()
    set_up_context(trial, context, draw_setup(trial, 0))
    KinematicRunner(trial).run(context, trial.scenario.trial.max_sim_time_s)
    memory = supervisor_memory(trial, context)
    turned_at = trial.head_turn.turned_at_s(trial.head_turn.GetMyContextFromRoot(context))
    # In approach (head_turn's default stage), after_s into it, on a tick.
    approach_s = next(t for stage, t in memory.stage_log if stage == "approach")
    due = approach_s + trial.scenario.trial.head_turn.after_s
    assert due - 1e-9 <= turned_at < due + trial.scenario.servo.tick_s + 1e-9
    assert turned_at / trial.scenario.servo.tick_s == pytest.approx(
        round(turned_at / trial.scenario.servo.tick_s), abs=1e-6)
    plant = trial.rig.plant
    pan = plant.GetPositions(plant.GetMyContextFromRoot(context),
                             trial.rig.models.pan_tilt["right_camera"])[0]
    command = memory.pan_tilt_command["right_camera"][0]
    assert np.degrees(pan - command) == pytest.approx(1.0, abs=1e-9)
    assert memory.stage == "done", memory.reason


def _move_beside_target(trial, gap_m: float, move_m):
    """A runner whose arm starts a move of ``move_m`` (world, m) from seed
    0's start, the target disk in the reference disk's plane with its near
    edge ``gap_m`` away along world +Y (both disks 90 mm wide along Y)."""
    context = trial.diagram.CreateDefaultContext()
    setup = draw_setup(trial, 0)
    set_up_context(trial, context, setup)
    plant = trial.rig.plant
    plant_context = plant.GetMyMutableContextFromRoot(context)
    X_reference = plant.EvalBodyPoseInWorld(plant_context, plant.GetBodyByName("reference_disk"))
    width_m = 0.090
    plant.SetFreeBodyPose(plant_context, plant.GetBodyByName("target_disk"), RigidTransform(
        X_reference.rotation(), X_reference.translation() + [0.0, width_m + gap_m, 0.0]))
    runner = KinematicRunner(trial)
    runner._contexts(context)
    X_WE = flange_position(trial, setup.q0)
    goal = RigidTransform(X_WE.rotation(), X_WE.translation() + move_m)
    q_goal = solve_flange_pose(trial.control_plant, trial.control_plant.CreateDefaultContext(),
                               trial.control_plant.GetFrameByName("iiwa_link_ee"), goal,
                               setup.q0, *trial.q_limits)
    runner.arm = _Move(arm_move(setup.q0, q_goal, runner.arm_v_max, runner.arm_a_max), 0.0)
    return runner, context, setup


@pytest.mark.parametrize("gap_m, move_m, touches", [
    (0.03, 0.06, True),     # 30 mm beside it, moving 60 mm towards it
    (0.03, -0.06, False),   # ... moving away
    (0.5, 0.06, False),     # far beyond what the move can sweep
])
def test_a_move_into_the_target_is_found_at_the_tick_it_touches(trial, gap_m, move_m, touches):
    runner, context, setup = _move_beside_target(trial, gap_m, [0.0, move_m, 0.0])
    found = runner._first_contact_s(context, 0.0)
    if not touches:
        assert found == np.inf
        return
    # The profile is symmetric: half the move (the gap) is covered at half
    # its time; contact comes at the first tick after (the path is nearly
    # straight for a 60 mm move).
    half = 0.5 * runner.arm.profile.duration_s
    tick = trial.scenario.servo.tick_s
    assert half - tick < found <= half + 2 * tick
    # The plant is back where the move starts.
    plant = trial.rig.plant
    np.testing.assert_array_equal(
        plant.GetPositions(plant.GetMyContextFromRoot(context), trial.rig.models.arm), setup.q0)


@pytest.mark.parametrize("gap_m, move_m, touches", [
    (0.004, [0.0, 0.006, 0.0], True),      # a short move just reaching it
    (0.004, [0.0, 0.0045, 0.0], True),     # ... ending half a millimetre inside
    (0.004, [0.0, 0.0035, 0.0], False),    # ... stopping half a millimetre short
    (0.002, [0.0, 0.003, 0.08], True),     # rising past its edge, 1 mm inside it
    (0.010, [-0.05, 0.02, 0.0], False),    # towards the head, 10 mm short of it
])
def test_the_ticks_left_unqueried_are_ticks_without_contact(trial, gap_m, move_m, touches):
    """The first tick found is the one a query at every tick finds."""
    runner, context, setup = _move_beside_target(trial, gap_m, move_m)
    found = runner._first_contact_s(context, 0.0)
    plant, rig_context = trial.rig.plant, trial.rig.diagram.GetMyContextFromRoot(context)
    plant_context = plant.GetMyMutableContextFromRoot(context)
    tick_s = trial.scenario.servo.tick_s
    every_tick = np.inf
    for k in range(1, int(runner.arm.end_s / tick_s) + 3):
        plant.SetPositions(plant_context, trial.rig.models.arm, runner.arm.at(k * tick_s)[0])
        if trial.rig.diagram.GetOutputPort("contact").Eval(rig_context):
            every_tick = k * tick_s
            break
    assert (every_tick < np.inf) == touches
    assert found == pytest.approx(every_tick)


def test_what_depends_on_poses_alone_is_computed_again_only_when_a_body_moves(trial):
    """The contact world's poses and the pseudo-image are functions of the
    body poses and of the two observations: a new time leaves them as they
    were, a moved arm poses the contact world again, and the contact it
    answers follows the arm."""
    runner, context, setup = _move_beside_target(trial, 0.004, [0.0, 0.006, 0.0])
    diagram = trial.rig.diagram
    twins = diagram.GetSubsystemByName("task_body_twins")
    pseudo = diagram.GetSubsystemByName("pseudo_image")
    ports = [twins.GetOutputPort("geometry_pose"), pseudo.GetOutputPort("pseudo_image")]
    contexts = [system.GetMyContextFromRoot(context) for system in (twins, pseudo)]
    contact, rig_context = diagram.GetOutputPort("contact"), diagram.GetMyContextFromRoot(context)
    assert contact.Eval(rig_context) == ""
    for port, port_context in zip(ports, contexts):
        port.Eval(port_context)
    context.SetTime(context.get_time() + 1.0)
    assert not any(port.cache_entry().is_out_of_date(port_context)
                   for port, port_context in zip(ports, contexts))
    plant = trial.rig.plant
    plant.SetPositions(plant.GetMyMutableContextFromRoot(context), trial.rig.models.arm,
                       runner.arm.profile.q_end)
    assert ports[0].cache_entry().is_out_of_date(contexts[0])
    assert contact.Eval(rig_context).startswith("reference_disk")

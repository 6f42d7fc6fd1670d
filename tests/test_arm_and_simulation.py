"""The arm's joint servo and a whole-Diagram simulation."""

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator

from activeeye_drake.rig.scene import CAMERA_NAMES

# The steady-state error this rig promises for a held joint command (rad);
# README states the figure measured.
HOLD_TOLERANCE_RAD = 1e-5


def test_whole_diagram_simulates_two_seconds_and_the_arm_holds(rig):
    context = rig.diagram.CreateDefaultContext()
    q0 = rig.models.arm_model.q0.copy()
    # A commanded pose 3-6 degrees away from the start on every joint.
    q_command = q0 + np.radians([5.0, -4.0, 3.0, 6.0, -5.0, 4.0, -3.0])
    rig.hold_commands(context, arm__position_command=q_command)
    simulator = Simulator(rig.diagram, context)
    simulator.AdvanceTo(2.0)
    q = rig.diagram.GetOutputPort("arm.state").Eval(context)[:7]
    v = rig.diagram.GetOutputPort("arm.state").Eval(context)[7:]
    assert np.abs(q - q_command).max() < HOLD_TOLERANCE_RAD
    assert np.abs(v).max() < 1e-4
    # The pan-tilt units hold their initial aim, and each camera captured at
    # its frame rate, the last frame within one period of the end.
    initial = rig.initial_commands()
    for name in CAMERA_NAMES:
        pan_tilt = rig.diagram.GetOutputPort(f"{name}.pan_tilt_state").Eval(context)[:2]
        np.testing.assert_allclose(pan_tilt, initial[f"{name}.pan_tilt_command"], atol=1e-5)
        frame = rig.camera_frame(context, name)
        assert frame.captured
        assert 2.0 - rig.scenario.sensor.frame_period_s - 1e-9 <= frame.time_s <= 2.0


def test_the_physics_step_moves_and_settles_the_arm_as_a_1khz_plant_does():
    """The default discrete plant step (5 ms) against the same rig at 1 kHz:
    a 0.5-1 degree step on every joint follows the same path (to 2e-3 rad
    while it moves, under a tenth of the step) and is within the hold
    tolerance at the end."""
    from activeeye_drake.rig_diagram import build_rig
    from activeeye_drake.scenario import load_scenario
    paths = {}
    for time_step in (0.001, None):
        text = "{sensor: {frame_period_s: 100.0}}" if time_step is None else (
            f"{{sensor: {{frame_period_s: 100.0}}, plant_config: {{time_step: {time_step}}}}}")
        rig = build_rig(load_scenario(scenario_text=text))
        context = rig.diagram.CreateDefaultContext()
        q_command = rig.models.arm_model.q0.copy() + np.radians(
            [1.0, -1.0, 0.5, 1.0, -1.0, 1.0, -0.5])
        rig.hold_commands(context, arm__position_command=q_command)
        simulator = Simulator(rig.diagram, context)
        path = []
        for t in np.arange(0.02, 0.801, 0.02):
            simulator.AdvanceTo(t)
            x = rig.diagram.GetOutputPort("arm.state").Eval(context)
            path.append((x[:7] - q_command, np.abs(x[7:]).max()))
        paths[time_step] = path
    servo = load_scenario().servo
    reference, default = paths[0.001], paths[None]
    for (error_1k, _), (error, _) in zip(reference, default):
        assert np.abs(error - error_1k).max() < 2e-3
    assert np.abs(default[-1][0]).max() < HOLD_TOLERANCE_RAD
    # Where the servo's settle rule (joint speeds under settle_speed_rad_s)
    # lets it look: no later than at 1 kHz (the implicit step damps the last
    # of the ringing), and with the joints within 2 % of the 1-degree step of
    # their command, as at 1 kHz.
    settled = [next(i for i in range(len(p)) if all(v < servo.settle_speed_rad_s
                                                      for _, v in p[i:]))
               for p in (reference, default)]
    assert settled[1] <= settled[0]
    for path, i in zip((reference, default), settled):
        assert np.abs(path[i][0]).max() < 0.02 * np.radians(1.0)


def test_pan_tilt_follows_a_command(rig):
    context = rig.diagram.CreateDefaultContext()
    initial = rig.initial_commands()["left_camera.pan_tilt_command"]
    goal = initial + np.radians([3.0, -2.0])
    rig.hold_commands(context, left_camera__pan_tilt_command=goal)
    Simulator(rig.diagram, context).AdvanceTo(1.0)
    state = rig.diagram.GetOutputPort("left_camera.pan_tilt_state").Eval(context)
    np.testing.assert_allclose(state[:2], goal, atol=1e-4)


def test_lens_zooms_at_its_rate(rig):
    context = rig.diagram.CreateDefaultContext()
    lens = rig.scenario.lens
    rig.hold_commands(context, right_camera__focal_length_command_mm=[45.0])
    simulator = Simulator(rig.diagram, context)
    lens_context = rig.lenses["right_camera"].GetMyContextFromRoot(context)
    mismatch = 1.0 + rig.scenario.head.imperfections.focal_mismatch
    simulator.AdvanceTo(0.5)
    focal = rig.lenses["right_camera"].GetOutputPort("focal_length_mm").Eval(lens_context)[0]
    # 0.5 s at the zoom rate: the updates at t = 0, T, ..., 0.5 - T (T the
    # lens's period) have acted; the one at t = 0.5 belongs to the next step.
    expected = lens.initial_focal_length_mm + lens.zoom_rate_mm_per_s * 0.5
    assert focal == pytest.approx(mismatch * expected, rel=1e-9)
    simulator.AdvanceTo(2.0)
    focal = rig.lenses["right_camera"].GetOutputPort("focal_length_mm").Eval(lens_context)[0]
    assert focal == pytest.approx(mismatch * 45.0, rel=1e-12)


def test_cameras_capture_only_when_a_look_is_requested(rig):
    context = rig.diagram.CreateDefaultContext()
    rig.hold_commands(context)
    request = rig.diagram.GetInputPort("cameras.capture_request")
    request.FixValue(context, [0.0])
    simulator = Simulator(rig.diagram, context)
    simulator.AdvanceTo(0.45)
    first = rig.camera_frame(context, "left_camera")
    assert first.time_s == 0.0 and first.request == 0.0  # one capture, at the start
    request.FixValue(context, [1.0])
    simulator.AdvanceTo(0.75)
    second = rig.camera_frame(context, "right_camera")
    period = rig.scenario.sensor.frame_period_s
    assert second.request == 1.0
    assert 0.45 <= second.time_s <= 0.45 + period + 1e-9


def test_a_trial_ends_with_the_arm_at_rest_at_its_command():
    # Seed 0 at 45 mm: the look after the final move falls while the arm
    # still rings (about 40 um vertically at that instant, measured); the
    # trial goes on servo.rest_s with the commands held, so the error it
    # records is the one of an arm at rest at its command.
    from activeeye_drake.scenario import load_scenario
    from activeeye_drake.trial import build_trial, run_trial, supervisor_memory

    trial = build_trial(load_scenario(
        None, "{sensor: {fidelity: projected}, servo: {final_focal_length_mm: 45.0}}"))
    plant, control = trial.rig.plant, trial.control_plant
    seen = {}

    def at_end(trial, context):
        memory = supervisor_memory(trial, context)
        plant_context = plant.GetMyContextFromRoot(context)
        control_context = control.CreateDefaultContext()
        control.SetPositions(control_context, plant.GetPositions(plant_context,
                                                                 trial.rig.models.arm))
        p_WE = control.GetFrameByName("iiwa_link_ee").CalcPoseInWorld(control_context)
        seen.update(short_m=np.linalg.norm(p_WE.translation() - memory.p_WE_command),
                    speed=np.abs(plant.GetVelocities(plant_context, trial.rig.models.arm)).max(),
                    rested_s=context.get_time() - memory.stage_started_s)

    record = run_trial(trial, 0, during=at_end)
    assert record["converged"]
    assert seen["rested_s"] >= trial.scenario.servo.rest_s - 1e-9
    assert seen["short_m"] < 2e-6
    assert seen["speed"] < 1e-4

"""The paper's lab: its hand reading of the error (rounded corners touching),
the disks' corner radius as a scenario key, and an arm that is not exact
(repeatability, a kinematic model error, backlash), each measured against
its setting: from geometry worked by hand, from ISO 9283's definition, and
on the plant."""

from pathlib import Path

import numpy as np
import pytest
from pydrake.math import RollPitchYaw, RotationMatrix

from activeeye_drake.rig.arm_effects import (RP_PER_SIGMA, backlash, repeatability_offset_m,
                                             joint_offsets_rad)
from activeeye_drake.scenario import ScenarioError, load_scenario
from activeeye_drake.rig.scene import model_text, rounded_disk_text
from activeeye_drake.referee.teach_pendant import teach_pendant_reading

# The corners the servo brings together, in their disks' frames (models/*_disk.sdf):
# the target's top right, the reference's bottom left, on the faces.
P_T_TARGET = np.array([0.00165, 0.045, 0.047])
P_R_REFERENCE = np.array([0.00165, -0.045, -0.047])


def test_the_disk_models_are_the_ones_built_for_their_radius():
    for name in ("reference_disk.sdf", "target_disk.sdf"):
        assert rounded_disk_text(name, 0.0025) == model_text(name)
        sharp = rounded_disk_text(name, 0.0)
        assert "round_corner" not in sharp and "face_tall" not in sharp
        assert "<size>0.0033 0.09 0.094</size>" in sharp
        wider = rounded_disk_text(name, 0.004)
        assert wider.count("<radius>0.004</radius>") == 4
        assert "0 0.04100 0.04300 0" in wider       # 45 - 4 and 47 - 4 mm


def test_a_corner_radius_out_of_its_range_is_refused():
    with pytest.raises(ScenarioError, match="disk.corner_radius_mm"):
        load_scenario(scenario_text="{disk: {corner_radius_mm: -1}}")


def _reading(p_T, R_T, p_R, R_R, r):
    return teach_pendant_reading(p_T, R_T, P_T_TARGET, p_R, R_R, P_R_REFERENCE, r)


@pytest.mark.parametrize("rpy_deg", [(0, 0, 0), (0, 0, 180), (3, -4, 7)])
def test_corners_that_meet_read_as_the_gap_the_rounding_leaves(rpy_deg):
    # Two parallel disks whose extrapolated corners coincide: the arcs'
    # centres lie r in from the corner along both edges of each, 2 sqrt(2) r
    # apart on the diagonal; touching, they are 2 r apart, so the operator
    # jogs the reference 2 (sqrt(2) - 1) r back along the diagonal: a reading
    # of (2 - sqrt(2)) r along each of the target face's two in-plane axes.
    r = 0.0025
    R = RotationMatrix(RollPitchYaw(np.radians(rpy_deg))).matrix()
    corner = np.array([0.75, 0.045, 0.467])
    reading = _reading(corner, R, corner, R, r)
    in_face = R.T @ reading
    assert in_face[0] == pytest.approx(0.0, abs=1e-12)          # no depth
    assert in_face[1] == pytest.approx((2 - np.sqrt(2)) * r, abs=1e-12)
    assert in_face[2] == pytest.approx((2 - np.sqrt(2)) * r, abs=1e-12)
    assert (2 - np.sqrt(2)) * 2.5 == pytest.approx(1.464, abs=1e-3)   # mm, at 2.5 mm


def test_after_the_jog_the_arcs_touch_and_the_faces_are_flush():
    rng = np.random.default_rng(4)
    r = 0.003
    for _ in range(20):
        R_T = RotationMatrix(RollPitchYaw(rng.normal(0, 0.05, 3))).matrix()
        R_R = RotationMatrix(RollPitchYaw(rng.normal(0, 0.05, 3))).matrix() @ R_T
        p_T = np.array([0.75, 0.0, 0.45]) + rng.normal(0, 0.01, 3)
        p_R = p_T + rng.normal(0, 0.002, 3)
        reading = _reading(p_T, R_T, p_R, R_R, r)
        aligned = p_R - reading                     # where the operator put it
        c_T = p_T + r * (R_T @ np.array([0, -1.0, -1.0]))
        c_R = aligned + r * (R_R @ np.array([0, 1.0, 1.0]))
        normal = R_T[:, 0]
        in_plane = (c_R - c_T) - normal * (normal @ (c_R - c_T))
        assert np.linalg.norm(in_plane) == pytest.approx(2 * r, rel=1e-9)
        # ... on the target corner's outward diagonal,
        diagonal = R_T @ np.array([0, 1.0, 1.0]) / np.sqrt(2)
        assert in_plane @ diagonal == pytest.approx(2 * r, rel=1e-9)
        # ... and the reference corner flush with the target's face.
        assert normal @ (aligned - p_T) == pytest.approx(0.0, abs=1e-12)


def test_sharp_corners_read_as_the_ground_truth():
    rng = np.random.default_rng(5)
    R_T = RotationMatrix(RollPitchYaw([0.01, -0.02, 0.03])).matrix()
    for _ in range(10):
        p_T = rng.normal(0, 0.1, 3)
        p_R = p_T + rng.normal(0, 0.003, 3)
        np.testing.assert_allclose(_reading(p_T, R_T, p_R, R_T, 0.0), p_R - p_T, atol=1e-15)


# ---- an arm that is not exact ------------------------------------------------
def test_the_repeatability_scatter_has_the_iso_9283_radius_it_is_set_to():
    rp_mm = 0.15
    commands = np.random.default_rng(0).uniform(-0.5, 0.5, (4000, 3))
    offsets = np.array([repeatability_offset_m(3, p, rp_mm) for p in commands])
    # ISO 9283: RP = mean distance from the barycentre + 3 standard deviations
    # of it, here for each command's scatter, pooled (one draw a command).
    distances = np.linalg.norm(offsets - offsets.mean(axis=0), axis=1)
    rp_m = distances.mean() + 3 * distances.std()
    assert rp_m * 1000 == pytest.approx(rp_mm, rel=0.03)
    # The same command is reached at the same point; another seed scatters anew.
    np.testing.assert_array_equal(repeatability_offset_m(3, commands[0], rp_mm), offsets[0])
    assert not np.allclose(repeatability_offset_m(4, commands[0], rp_mm), offsets[0])
    assert RP_PER_SIGMA == pytest.approx(3.62, abs=0.01)


def test_backlash_is_the_play_operator():
    play = 0.002
    out = np.zeros(1)
    drives = np.concatenate([np.linspace(0, 0.01, 11), np.linspace(0.01, 0.008, 5),
                             np.linspace(0.008, 0.0, 9)])
    outputs = []
    for d in drives:
        out = backlash(np.array([d]), out, play)
        outputs.append(out[0])
    outputs = np.array(outputs)
    # Forward: trailing by half the play; at the reversal the output stands
    # still until the drive has come back the whole play, then trails the
    # other way.
    assert outputs[10] == pytest.approx(0.01 - play / 2)
    assert np.all(outputs[10:15] == pytest.approx(0.01 - play / 2))
    assert outputs[-1] == pytest.approx(0.0 + play / 2)


def _plant_after_a_trial(text: str, seed: int = 2):
    from activeeye_drake.trial import build_trial, run_trial
    trial = build_trial(load_scenario(None, "{sensor: {fidelity: projected}}", text))
    seen = {}
    record = run_trial(trial, seed, on_context=lambda t, c: seen.update(context=c))
    return trial, seen["context"], record


def test_on_the_plant_the_joints_stand_at_the_command_plus_their_offsets():
    sigma_deg = 0.05
    trial, context, record = _plant_after_a_trial(
        f"{{arm_effects: {{joint_offset_deg: {sigma_deg}}}}}")
    assert record["converged"]
    plant, effects = trial.rig.plant, trial.arm_effects
    q_plant = plant.GetPositions(plant.GetMyContextFromRoot(context), trial.rig.models.arm)
    q_command = trial.diff_ik.GetOutputPort("joint_positions").Eval(
        trial.diff_ik.GetMyContextFromRoot(context))
    offsets = effects.joint_offsets(effects.GetMyContextFromRoot(context))
    np.testing.assert_array_equal(offsets, joint_offsets_rad(2, sigma_deg, 7))
    # The arm at rest (gravity compensated, PD at its set point).
    np.testing.assert_allclose(q_plant - q_command, offsets, atol=2e-6)
    assert np.abs(offsets).max() > np.radians(0.02)


def test_on_the_plant_a_joint_trails_its_drive_by_at_most_half_its_play():
    play_deg = 0.05
    trial, context, record = _plant_after_a_trial(f"{{arm_effects: {{backlash_deg: {play_deg}}}}}")
    assert record["converged"]
    plant = trial.rig.plant
    q_plant = plant.GetPositions(plant.GetMyContextFromRoot(context), trial.rig.models.arm)
    q_command = trial.diff_ik.GetOutputPort("joint_positions").Eval(
        trial.diff_ik.GetMyContextFromRoot(context))
    lag = np.degrees(np.abs(q_plant - q_command))
    assert np.all(lag <= play_deg / 2 + 1e-4)
    # A joint that moved further than the play since it last reversed trails
    # by the whole half play.
    assert lag.max() == pytest.approx(play_deg / 2, abs=1e-4)


@pytest.mark.parametrize("motion", ["dynamic", "ideal"])
def test_on_the_plant_the_flange_ends_where_the_scatter_put_its_last_command(motion):
    rp_mm = 0.15
    trial, context, record = _plant_after_a_trial(
        f"{{arm_effects: {{repeatability_mm: {rp_mm}}}, motion: {motion}}}")
    assert record["converged"]
    command = trial.supervisor.GetOutputPort("X_WE_desired").Eval(
        trial.supervisor.GetMyContextFromRoot(context)).translation()
    flange = trial.rig.plant.GetFrameByName("iiwa_link_ee").CalcPoseInWorld(
        trial.rig.plant.GetMyContextFromRoot(context)).translation()
    expected = repeatability_offset_m(2, command, rp_mm)
    assert np.linalg.norm(expected) > 1e-5
    np.testing.assert_allclose(flange - command, expected, atol=5e-6)
    # The encoders do not see it: the controller's model puts the flange at its command.
    measured = trial.supervisor.GetInputPort("arm_state").Eval(
        trial.supervisor.GetMyContextFromRoot(context))[:7]
    control = trial.control_plant
    control_context = control.CreateDefaultContext()
    control.SetPositions(control_context, measured)
    believed = control.GetFrameByName("iiwa_link_ee").CalcPoseInWorld(control_context)
    np.testing.assert_allclose(believed.translation(), command, atol=5e-6)


@pytest.mark.parametrize("motion", ["dynamic", "ideal"])
def test_large_joint_offsets_move_the_arm_but_not_what_its_controller_believes(motion):
    trial, context, record = _plant_after_a_trial(
        f"{{arm_effects: {{joint_offset_deg: 0.3}}, motion: {motion}}}", seed=0)
    # The servo closes the loop through the cameras: it converges, its arm
    # elsewhere than its model says by centimetres' worth of joint angle.
    assert record["converged"], record["reason"]
    assert np.abs(record["error_mm"]).max() < 1.0


@pytest.mark.parametrize("fraction", [0.5, -0.4])
def test_an_offset_removal_error_moves_the_final_error_by_its_share_of_the_offset(fraction):
    # The paper's named cause: the blind final move stops short (or runs
    # long) by a fraction of the approach offset; only Z moves, by that much.
    from activeeye_drake.trial import build_trial, run_trial
    text = ("{sensor: {fidelity: kinematic}, servo: {approach_offset_m: 0.002}, "
            "arm_effects: {offset_removal_error: %s}}")
    exact = run_trial(build_trial(load_scenario(scenario_text=text % 0.0)), 3)
    short = run_trial(build_trial(load_scenario(scenario_text=text % fraction)), 3)
    assert exact["converged"] and short["converged"]
    moved = np.subtract(short["error_mm"], exact["error_mm"])
    np.testing.assert_allclose(moved, [0.0, 0.0, fraction * 2.0], atol=1e-5)


def test_an_offset_removal_error_out_of_its_range_is_refused():
    with pytest.raises(ScenarioError, match="arm_effects.offset_removal_error"):
        load_scenario(scenario_text="{arm_effects: {offset_removal_error: 1.5}}")


@pytest.mark.parametrize("cause", ["approach_offset", "offset_removal"])
def test_the_lab_s_cause_sweeps_run_on_the_lab_s_arm(cause):
    from activeeye_drake.rig.resources import scenario_path
    lab = load_scenario(scenario_path("paper_lab.yaml"))
    swept = load_scenario(Path(__file__).resolve().parent.parent / "sims" / "paper_lab_causes"
                          / f"{cause}.yaml")
    assert swept.arm_effects.repeatability_mm == lab.arm_effects.repeatability_mm
    assert swept.arm_effects.joint_offset_deg == lab.arm_effects.joint_offset_deg
    assert swept.arm_effects.backlash_deg == lab.arm_effects.backlash_deg
    assert swept.disk.corner_radius_mm == lab.disk.corner_radius_mm
    assert swept.campaign.heads == lab.campaign.heads
    assert swept.campaign.focal_lengths_mm == lab.campaign.focal_lengths_mm


# ---- the goal's own contact ----------------------------------------------

def test_the_goal_s_own_touch_changes_nothing_of_the_servo():
    # At the goal the extrapolated corners coincide: sharp corners touch
    # there, and an error inside the one-pixel bound presses one disk into
    # the other in the final move. Such a touch is the goal's, not a failure:
    # the trial ends where the same seed ends with rounded corners, which the
    # goal leaves 2 (sqrt 2 - 1) 2.5 = 2.1 mm apart and which never touch (at
    # the kinematic level the radius changes nothing the trackers see).
    from activeeye_drake.referee.paper import one_pixel_error_mm
    from activeeye_drake.trial import build_trial, run_trial
    text = "{sensor: {fidelity: kinematic}, disk: {corner_radius_mm: %s}}"
    sharp, rounded = (build_trial(load_scenario(scenario_text=text % r)) for r in (0.0, 2.5))
    touched = 0
    for seed in (6, 7, 13):
        a, b = run_trial(sharp, seed), run_trial(rounded, seed)
        assert a["converged"] and b["converged"], (a["reason"], b["reason"])
        assert b["goal_contact"] is None
        np.testing.assert_allclose(a["error_mm"], b["error_mm"], atol=1e-9)
        if a["goal_contact"] is not None:
            touched += 1
            assert a["goal_contact"]["detail"] == "reference_disk with target_disk"
            assert "final" in a["stage_time_s"]
            assert np.all(np.abs(a["error_mm"]) <= one_pixel_error_mm(a["focal_mm"]))
    assert touched >= 2


def test_a_touch_in_the_final_move_that_ends_outside_the_bound_is_a_contact():
    from activeeye_drake.servo.protocol import CONTACT
    from activeeye_drake.trial import judge_final_contact
    bound = np.array([1.0, 0.5, 0.5])
    assert judge_final_contact("reference_disk with target_disk", np.array([0.2, -0.4, -0.1]),
                               bound) == (True, None, "reference_disk with target_disk")
    converged, failure, goal = judge_final_contact(
        "reference_disk with target_disk", np.array([0.2, -0.6, -0.1]), bound)
    assert not converged and goal is None and failure.code == CONTACT


def test_a_touch_before_the_final_move_still_ends_the_trial():
    # The executor lets only the final move's disk-on-disk contact go on.
    from activeeye_drake.servo.executor import LookAndMoveExecutor, Memory
    from activeeye_drake.servo.protocol import CONTACT, FAILED
    executor = LookAndMoveExecutor(load_scenario().servo, 20.0, controller=None)
    for stage, contact, ends in (("approach", "reference_disk with target_disk", True),
                                 ("final", "reference_disk with target_disk: post", True),
                                 ("final", "reference_disk with target_disk", False)):
        m = Memory(p_WE_command=np.zeros(3), pan_tilt_command={}, focal_command_mm=25.0,
                   initial_focal_mm=25.0, controller=None, stage=stage, pending="move",
                   pending_since_s=0.0)
        executor.tick(m, 0.01, None, np.zeros(7), np.zeros(7), (-np.ones(7), np.ones(7)),
                      np.zeros(3), contact=contact)
        assert (m.stage == FAILED and m.failure.code == CONTACT) == ends, (stage, contact)
        assert m.final_contact == ("" if ends else contact)


def test_the_one_pixel_bound_takes_the_pixels_width_and_height():
    # A 1/2-inch CCD read as 512 x 512: pixels 12.5 um wide, 9.375 um tall.
    from activeeye_drake.referee.paper import one_pixel_error_mm, sensor_one_pixel_error_mm
    bound = one_pixel_error_mm(25.0, 0.0125, pixel_height_mm=0.009375)
    np.testing.assert_allclose(bound, [2050 ** 2 * 0.0125 / (25 * 940), 2050 * 0.0125 / 25,
                                       2050 * 0.009375 / 25])
    sensor = load_scenario(scenario_text="{sensor: {width_px: 512, height_px: 512, "
                                         "pixel_pitch_mm: 0.0125, pixel_height_mm: 0.009375}}"
                           ).sensor
    np.testing.assert_allclose(sensor_one_pixel_error_mm(25.0, sensor), bound)
    np.testing.assert_allclose(sensor_one_pixel_error_mm(25.0, load_scenario().sensor),
                               one_pixel_error_mm(25.0))


def test_every_lab_parameter_says_where_it_comes_from():
    from activeeye_drake.analysis.lab_sources import LAB_SOURCES, lab_sources_markdown
    from activeeye_drake.rig.resources import scenario_path
    from activeeye_drake.scenario import Scenario
    lab = load_scenario(scenario_path("paper_lab.yaml"))
    defaults = Scenario()
    # Each parameter the lab sets away from the default scenario has a source.
    for section in ("arm_effects", "disk", "servo"):
        for key, value in vars(getattr(lab, section)).items():
            if isinstance(value, float) and value != getattr(getattr(defaults, section), key):
                assert (section, key) in LAB_SOURCES, (section, key)
    for (section, key), source in LAB_SOURCES.items():
        assert hasattr(getattr(defaults, section), key)
        assert source.status == "assumed" or source.status.startswith("published")
        assert source.measured_by.startswith("docs/")
    table = lab_sources_markdown({"arm_effects": {"backlash_deg": 0.0167}})
    assert any("`arm_effects.backlash_deg` | 0.0167 deg | assumed" in line for line in table)
    assert any("`arm_effects.repeatability_mm` | 0 mm (the default)" in line for line in table)


def test_the_sweep_page_counts_the_goal_s_own_contacts_apart_from_contact_failures():
    from activeeye_drake.analysis.sweeps import goal_contact_markdown
    base = dict(method="uncalibrated", focal_mm=25.0, head="static")
    touched = dict(detail="reference_disk with target_disk", time_s=4.9)
    records = [dict(base, sweep_value=0.0, converged=True, goal_contact=touched),
               dict(base, sweep_value=0.0, converged=False,
                    failure=dict(code="contact", detail="reference_disk with target_disk")),
               dict(base, sweep_value=0.0, converged=True, goal_contact=None),
               dict(base, sweep_value=2.5, converged=True, goal_contact=None)]
    rows = [line for line in goal_contact_markdown(records).splitlines()
            if line.startswith("| uncalibrated")]
    # Value 0: one touch as the goal has it, one contact failure, of three;
    # value 2.5 touched nowhere and has no row.
    assert rows == ["| uncalibrated | 25 | 0 | 1 of 3 | 1 of 3 |"]
    assert goal_contact_markdown(records[2:]) == ""

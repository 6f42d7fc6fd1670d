"""Bad input is refused with one line that names it."""

import subprocess
import sys

import pytest
from pydrake.common.yaml import yaml_dump_typed

from activeeye_drake.rig_diagram import build_rig
from activeeye_drake.rig.resources import scenario_path
from activeeye_drake.scenario import ScenarioError, load_scenario


def test_default_file_equals_built_in_defaults():
    # Compared as YAML: the plant config is a C++ object without value equality.
    assert yaml_dump_typed(load_scenario(scenario_path("default.yaml"))) == \
        yaml_dump_typed(load_scenario())


@pytest.mark.parametrize("text, named", [
    ("{bogus_key: 1}", "bogus_key"),
    ("{lens: {zoom_speed: 3}}", "zoom_speed"),
    ("{lens: {initial_focal_length_mm: -25}}", "lens.initial_focal_length_mm = -25"),
    ("{sensor: {oversampling: 0}}", "sensor.oversampling = 0"),
    ("{head: {imperfections: {focal_mismatch: 0.9}}}", "focal_mismatch = 0.9"),
    ("{iiwa: {q0_deg: [0, 0, 0]}}", "iiwa is now arm"),
    ("{sensor: {fidelity: cartoon}}", "sensor.fidelity = 'cartoon'"),
    ("{sensor: {render_region: some}}", "sensor.render_region = 'some'"),
    ("{perception: {error_model: {target: {sigma_px: [0.1, -0.1]}}}}",
     "perception.error_model.target"),
    ("{servo: {settle_position_m: 0}}", "servo.settle_position_m = 0"),
    ("{servo: {no_progress_steps: 0}}", "servo.no_progress_steps = 0"),
    ("{servo: {gain: [0.5}}", "scenario text: YAML syntax error at line 1, column 20"),
    ("{servo: {lost_track_looks: 0}}", "servo.lost_track_looks = 0"),
    ("{servo: {max_looks: -1}}", "servo.max_looks = -1"),
    ("{servo: {controller: !Calibrated {converged_m: 0}}}",
     "servo.controller !Calibrated converged_m = 0"),
    ("{servo: {controller: !Ibvs {calibration_cube_m: -0.03}}}",
     "servo.controller !Ibvs calibration_cube_m = -0.03"),
    # A law's own knob given where it used to be names where it is now.
    ("{servo: {converged_m: 0.001}}",
     "servo.converged_m is now a knob of the law that reads it: give it as servo: "
     "{controller: !Calibrated {converged_m: ...}}"),
    ("{servo: {min_settle_s: 0}}", "servo.min_settle_s = 0"),
    ("{servo: {final_focal_length_mm: 15}}", "servo.final_focal_length_mm = 15.0 is below"),
    ("{servo: {estimator: !Rls {forgetting: 1.5}}}", "!Rls forgetting = 1.5"),
    ("{servo: {estimator: !Broyden {max_relative_change: 0}}}",
     "!Broyden max_relative_change = 0"),
    ("{servo: {estimator: !Kalman {measurement_noise_px: -1}}}",
     "!Kalman measurement_noise_px = -1"),
    ("{servo: {estimator: !ReprobeOnly {max_reprobes: -1}}}", "!ReprobeOnly max_reprobes = -1"),
    ("{servo: {estimator: !Newton {}}}", "servo.estimator = !Newton is not a known tag"),
    ("{servo: {gian: 0.7}}", "servo.gian is not a key of servo .did you mean gain.."),
    ("{head: {imperfections: {focal_mismatch: 0.2}}}", "servo.zoom_travel_margin = 0.1"),
    # A value of the wrong type names its key and the type expected.
    ("{servo: {gain: abc}}", "servo.gain = 'abc' must be a number"),
    ("{sensor: {width_px: abc}}", "sensor.width_px = 'abc' must be an integer"),
    ("{sensor: {width_px: 2.5}}", "sensor.width_px = 2.5 must be an integer"),
    ("{head: {position_W_m: 5}}", "head.position_W_m = 5 must be a list of numbers"),
    ("{campaign: {sweep: {values: [abc]}}}", "campaign.sweep.values[0] = 'abc' must be a number"),
    ("{servo: {fixate: 1}}", "servo.fixate = 1 must be true or false"),
    ("{servo: {controller: 3}}", "servo.controller = 3 must be one of !Uncalibrated"),
    ("{servo: 3}", "servo = 3 must be a mapping"),
    ("{servo: {estimator: 3}}", "servo.estimator = 3 must be one of !Broyden"),
    ("{servo: {estimator: !Rls {forgetting: x}}}", "servo.estimator.forgetting = 'x' must be"),
    ("{plant_config: {time_step: abc}}", "plant_config.time_step = 'abc' must be a number"),
    ("[1, 2]", "a scenario is a mapping"),
    # Seeds are non-negative integers (numpy's generators refuse the rest).
    ("{random_seed: -3}", "random_seed = -3 must be an integer >= 0"),
    ("{campaign: {first_seed: -1}}", "campaign.first_seed = -1 must be an integer >= 0"),
    # A grid is a set: an entry named twice would write one trial's record twice.
    ("{campaign: {heads: [static, static]}}", "campaign.heads names 'static' twice"),
    ("{campaign: {sweep: {parameter: servo.gain, values: [0.5, 0.50]}}}",
     "campaign.sweep.values names 0.5 twice"),
    ("{campaign: {methods: [!Ibvs {}, !Ibvs {condition: as_calibrated}]}}",
     "campaign.methods names 'ibvs:as_calibrated' twice"),
    ("{campaign: {focal_lengths_mm: [25, 35, 25.0]}}", "campaign.focal_lengths_mm names 25 twice"),
    ("{campaign: {estimators: [!Rls {}, !Rls {forgetting: 0.9}]}}",
     "campaign.estimators names 'Rls.forgetting=0.9, min_step_m=0.0015.' twice"),
    # A YAML syntax error keeps PyYAML's line and column.
    ("{servo:\n  {gain: 0.5\n  bad: 1}", "YAML syntax error at line 3, column 6"),
])
def test_bad_scenario_values_are_named(text, named):
    with pytest.raises(ScenarioError, match=named.replace("[", r"\[")) as info:
        load_scenario(scenario_text=text)
    assert "\n" not in str(info.value)


@pytest.mark.parametrize("text, key, value", [
    ("{servo: {gain: '0.5'}}", "servo.gain", 0.5),
    ("{servo: {gain: 1e-1}}", "servo.gain", 0.1),
    ("{sensor: {width_px: 640.0}}", "sensor.width_px", 640),
])
def test_what_drakes_loader_reads_as_a_number_is_accepted_as_that_number(text, key, value):
    scenario = load_scenario(scenario_text=text)
    section, name = key.split(".")
    read = getattr(getattr(scenario, section), name)
    assert read == value and type(read) is type(value)


def test_a_syntax_error_in_a_file_names_the_file_line_and_column(tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_text("servo:\n  gain: 0.5\n   final_focal_length_mm: 35\n")
    with pytest.raises(ScenarioError, match=r"bad.yaml: YAML syntax error at line 3, column 25"):
        load_scenario(path)


def test_pose_outside_joint_limits_is_named():
    scenario = load_scenario(scenario_text="{arm: {q0_deg: [0, 125, 0, -90, 0, 0, 0]}}")
    with pytest.raises(ScenarioError, match=r"arm.q0_deg\[1\] = 125 is outside iiwa_joint_2"):
        build_rig(scenario)


def test_missing_file_is_named(tmp_path):
    with pytest.raises(ScenarioError, match="nothere.yaml"):
        load_scenario(tmp_path / "nothere.yaml")


@pytest.mark.parametrize("args, named", [
    (["--scenario", "no/such/file.yaml"], "no/such/file.yaml"),
    (["--scenario_text", "{lens: {initial_focal_length_mm: -1}}"], "initial_focal_length_mm"),
    (["--scenario_text", "{unknown_thing: 2}"], "unknown_thing"),
    (["--scenario_text", "{arm: {q0_deg: [0, 0, 0, -90, 0, 0, 200]}}"], "iiwa_joint_7"),
    (["--scenario_text", "{arm: {q0_deg: [0, 0, 0, -10, 0, 0, 0]}}"], "servo.elbow_bend_deg"),
    (["--scenario_text", "{arm: {q0_deg: [0, 0, 0]}}"], "arm.q0_deg has 3 values"),
    (["--scenario_text", "{arm: {model: ur5e, flange_frame: hand}}"], "its frames:"),
    (["--scenario_text", "{arm: {model: no_such_arm.urdf}}"], "no_such_arm.urdf"),
])
def test_command_line_exits_2_with_one_line(args, named):
    result = subprocess.run([sys.executable, "-m", "activeeye_drake.cli", "view", *args],
                            capture_output=True, text=True, timeout=120)
    assert result.returncode == 2
    errors = [line for line in result.stderr.splitlines() if line.startswith("activeeye:")]
    assert len(errors) == 1 and named in errors[0]
    assert "Traceback" not in result.stderr

"""An arm of one's own, from a model file: a six-joint URDF written here (a
small arm of the UR's layout, primitive links) runs the paper's trial from
a temporary directory; a model that cannot be the arm is one line naming
why; the UR5e shipped runs the default scenario alone."""

import re
import subprocess
import sys

import numpy as np
import pytest
from pydrake.math import RigidTransform, RollPitchYaw

from activeeye_drake.rig.arms import (DISK_REACH_FROM_FLANGE_M, arm_model,
                                      iiwa_start_flange_pose, make_arm_control_plant,
                                      servo_joint_limits)
from activeeye_drake.scenario import ScenarioError, load_scenario
from activeeye_drake.trial import build_trial, run_trial

# The test arm's DH table (standard convention: Rz(q) Tz(d) Tx(a) Rx(alpha)),
# a UR3's proportions: d, a (m), alpha (deg).
DH = ((0.15, 0.0, 90.0), (0.0, -0.30, 0.0), (0.0, -0.25, 0.0), (0.11, 0.0, 90.0),
      (0.09, 0.0, -90.0), (0.08, 0.0, 0.0))
BASE_XYZ = (0.30, 0.10, 0.35)
BASE_RPY = (0.0, 0.0, 0.0)


def _inertial(mass: float) -> str:
    i = mass * 0.002
    return (f'<inertial><mass value="{mass}"/><inertia ixx="{i}" ixy="0" ixz="0" iyy="{i}" '
            f'iyz="0" izz="{i}"/></inertial>')


def arm_urdf(effort: bool = True, velocity: bool = True) -> str:
    """The URDF of a six-joint arm from DH: link i turns about the z axis of
    DH frame i-1; joint i+1 stands at (a_i, 0, d_i), turned alpha_i about x,
    in link i; the tool link is DH frame 6."""
    links = ['<link name="base">' + _inertial(2.0)
             + '<visual><geometry><cylinder radius="0.05" length="0.1"/></geometry>'
             '</visual></link>']
    joints, parent = [], "base"
    origin = ("0 0 0", "0 0 0")
    for i, (d, a, alpha) in enumerate(DH, start=1):
        name = f"l{i}"
        length = max(abs(a), abs(d), 0.05)
        links.append(f'<link name="{name}">' + _inertial(1.0)
                     + f'<visual><origin xyz="{a / 2} 0 {d / 2}"/><geometry><cylinder '
                     f'radius="0.03" length="{length}"/></geometry></visual></link>')
        limit = (f'<limit lower="{-2 * np.pi}" upper="{2 * np.pi}"'
                 + (' effort="50"' if effort else ' effort="0"')
                 + (' velocity="3.0"' if velocity else "") + "/>")
        joints.append(f'<joint name="j{i}" type="revolute"><parent link="{parent}"/>'
                      f'<child link="{name}"/><origin xyz="{origin[0]}" rpy="{origin[1]}"/>'
                      f'<axis xyz="0 0 1"/>{limit}</joint>')
        parent, origin = name, (f"{a} 0 {d}", f"{np.radians(alpha)} 0 0")
    links.append('<link name="tool">' + _inertial(0.1) + "</link>")
    joints.append(f'<joint name="tool_weld" type="fixed"><parent link="{parent}"/>'
                  f'<child link="tool"/><origin xyz="{origin[0]}" rpy="{origin[1]}"/></joint>')
    return f'<?xml version="1.0"?>\n<robot name="bench_arm">\n{"".join(links + joints)}\n</robot>\n'


def dh_flange(q: np.ndarray) -> np.ndarray:
    T = RigidTransform(RollPitchYaw(np.radians(BASE_RPY)), BASE_XYZ).GetAsMatrix4()
    for qi, (d, a, alpha) in zip(q, DH):
        c, s, ca, sa = np.cos(qi), np.sin(qi), np.cos(np.radians(alpha)), np.sin(np.radians(alpha))
        T = T @ np.array([[c, -s * ca, s * sa, a * c], [s, c * ca, -c * sa, a * s],
                          [0, sa, ca, d], [0, 0, 0, 1]])
    return T


def _scenario(extra: str = "", base_xyz=BASE_XYZ) -> str:
    return ("{sensor: {fidelity: kinematic}, arm: {model: bench_arm.urdf, base_pose: "
            f"{{xyz_m: {list(base_xyz)}, rpy_deg: {list(BASE_RPY)}}}{extra}}}}}")


@pytest.fixture
def bench(tmp_path, monkeypatch):
    """A working directory holding the arm's file, relative paths from it."""
    (tmp_path / "bench_arm.urdf").write_text(arm_urdf())
    monkeypatch.chdir(tmp_path)
    return tmp_path


def test_a_user_s_arm_is_read_from_its_file(bench):
    scenario = load_scenario(scenario_text=_scenario())
    arm = arm_model(scenario.arm)
    assert arm.joints == tuple(f"j{i}" for i in range(1, 7)) and not arm.redundant
    assert arm.flange_frame == "tool" and arm.name == "bench_arm"
    # Gains scaled from the 50 Nm effort limits, velocity limits the file's.
    np.testing.assert_allclose(arm.kp, 12.5 * 50.0)
    np.testing.assert_allclose(arm.velocity_limits, 3.0)
    # Its start, solved by IK, puts the flange where the IIWA's start puts
    # it: checked through the DH table, not the plant that solved it.
    goal = iiwa_start_flange_pose().GetAsMatrix4()
    np.testing.assert_allclose(dh_flange(arm.q0), goal, atol=1e-5)
    # The lever bound: the chain's legs from joint 1 (d1 + |a2| + |a3| + d4
    # + d5 + d6 at most, every leg straight) and the disk's reach.
    assert arm.lever_bound_m <= sum(abs(d) + abs(a) for d, a, _ in DH) + DISK_REACH_FROM_FLANGE_M


def test_a_user_s_arm_runs_the_paper_s_trial_from_its_own_directory(bench):
    scenario = load_scenario(scenario_text=_scenario())
    trial = build_trial(scenario)
    assert trial.rig.diagram.HasOutputPort("arm.state")
    assert trial.supervisor.GetInputPort("arm_state").size() == 12
    record = run_trial(trial, seed=1)
    assert record["arm"] == "bench_arm" and len(record["q_arm"]) == 6
    assert record["converged"], record["reason"]
    bound = np.asarray(record["one_pixel_bound_mm"])
    assert np.all(np.abs(record["error_mm"]) < bound)
    # The arm ended inside the bounds the servo keeps, where its flange is.
    lower, upper = servo_joint_limits(trial.arm_model, scenario.servo)
    q = np.asarray(record["q_arm"])
    assert np.all(q >= lower - 1e-9) and np.all(q <= upper + 1e-9)
    plant = make_arm_control_plant(scenario.arm, trial.arm_model)
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, q)
    np.testing.assert_allclose(plant.GetFrameByName("tool").CalcPoseInWorld(context)
                               .GetAsMatrix4(), dh_flange(q), atol=1e-9)


def test_a_model_without_effort_limits_gets_one_gain_for_all(bench):
    (bench / "bench_arm.urdf").write_text(arm_urdf(effort=False))
    arm = arm_model(load_scenario(scenario_text=_scenario()).arm)
    assert "one gain for all" in arm.gains_from and len(set(arm.kp)) == 1


@pytest.mark.parametrize("change, named", [
    (", flange_frame: hand", "arm.flange_frame = 'hand' is not a frame of 'bench_arm.urdf' "
                             "(its frames: base, l1, l2, l3, l4, l5, l6, tool"),
    (", q0_deg: [0, 0, 0]", "arm.q0_deg has 3 values; 'bench_arm.urdf' has 6 joints"),
    (", kp_Nm_per_rad: [1, 1, 1, 1, 1, 1, 1], kd_Nms_per_rad: [1, 1, 1, 1, 1, 1, 1]",
     "arm.kp_Nm_per_rad has 7 values"),
])
def test_an_arm_that_cannot_be_is_one_line(bench, change, named):
    with pytest.raises(ScenarioError, match=re.escape(named)):
        arm_model(load_scenario(scenario_text=_scenario(change)).arm)


def test_an_arm_standing_out_of_reach_of_the_start_is_refused(bench):
    far = load_scenario(scenario_text=_scenario(base_xyz=(-1.5, 0.0, 0.0)))
    with pytest.raises(ScenarioError, match="cannot put its flange where the IIWA's start"):
        arm_model(far.arm)


def test_a_model_without_velocity_limits_is_refused(bench):
    (bench / "bench_arm.urdf").write_text(arm_urdf(velocity=False))
    with pytest.raises(ScenarioError, match="joint 'j1' has no velocity limit"):
        arm_model(load_scenario(scenario_text=_scenario()).arm)


def test_the_command_line_names_a_missing_arm_file_in_one_line(tmp_path):
    result = subprocess.run(
        [sys.executable, "-m", "activeeye_drake.cli", "trial", "--scenario_text",
         "{sensor: {fidelity: kinematic}, arm: {model: nowhere/arm.urdf}}"],
        capture_output=True, text=True, timeout=120, cwd=tmp_path)
    assert result.returncode == 2
    assert result.stderr.strip().splitlines() == [
        f"activeeye: error: arm.model = 'nowhere/arm.urdf': no such file (from {tmp_path})"]


def test_a_user_s_arm_is_found_by_its_package_url(tmp_path, monkeypatch):
    """``package://bench/...`` resolved through arm.packages (Drake's
    PackageMap), from a working directory that is not the package's."""
    (tmp_path / "pkg").mkdir()
    (tmp_path / "pkg" / "bench_arm.urdf").write_text(arm_urdf())
    (tmp_path / "elsewhere").mkdir()
    monkeypatch.chdir(tmp_path / "elsewhere")
    text = _scenario().replace("model: bench_arm.urdf", "model: 'package://bench/bench_arm.urdf', "
                               f"packages: {{bench: {tmp_path / 'pkg'}}}")
    arm = arm_model(load_scenario(scenario_text=text).arm)
    assert arm.name == "bench_arm" and arm.size == 6
    # The effort limits read from the file the URL names.
    np.testing.assert_allclose(arm.kp, 12.5 * 50.0)

"""The shipped arms' models against their makers' published kinematics: the
UR5e's forward kinematics is its DH table's at sampled joint angles."""

import numpy as np
import pytest
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant

from activeeye_drake.rig.resources import model_path

# Universal Robots' DH table for the UR5e: d, a (m), alpha (rad).
UR5E_D = (0.1625, 0.0, 0.0, 0.1333, 0.0997, 0.0996)
UR5E_A = (0.0, -0.425, -0.3922, 0.0, 0.0, 0.0)
UR5E_ALPHA = (np.pi / 2, 0.0, 0.0, np.pi / 2, -np.pi / 2, 0.0)


def dh_pose(q: np.ndarray, joints: int = 6) -> np.ndarray:
    """Frame ``joints`` in frame 0, standard DH: Rz(q) Tz(d) Tx(a) Rx(alpha)
    per joint."""
    T = np.eye(4)
    for qi, d, a, alpha in list(zip(q, UR5E_D, UR5E_A, UR5E_ALPHA))[:joints]:
        c, s, ca, sa = np.cos(qi), np.sin(qi), np.cos(alpha), np.sin(alpha)
        T = T @ np.array([[c, -s * ca, s * sa, a * c], [s, c * ca, -c * sa, a * s],
                          [0, sa, ca, d], [0, 0, 0, 1]])
    return T


@pytest.fixture(scope="module")
def ur5e():
    plant = MultibodyPlant(0.0)
    model = Parser(plant).AddModels(str(model_path("ur5e.sdf")))[0]
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("base", model))
    plant.Finalize()
    return plant, plant.CreateDefaultContext()


def test_the_ur5e_s_flange_is_where_its_dh_table_puts_it(ur5e):
    plant, context = ur5e
    rng = np.random.default_rng(5)
    for q in [np.zeros(6), *rng.uniform(-np.pi, np.pi, size=(20, 6))]:
        plant.SetPositions(context, q)
        X = plant.GetFrameByName("tool0").CalcPoseInWorld(context).GetAsMatrix4()
        np.testing.assert_allclose(X, dh_pose(q), atol=1e-9)


def test_the_ur5e_has_six_actuated_joints_with_the_published_limits(ur5e):
    plant, _ = ur5e
    assert plant.num_positions() == 6 and plant.num_actuators() == 6
    np.testing.assert_allclose(plant.GetPositionUpperLimits(), 2 * np.pi)
    np.testing.assert_allclose(plant.GetVelocityUpperLimits(), np.pi)
    np.testing.assert_allclose(plant.GetEffortUpperLimits(), [150, 150, 150, 28, 28, 28])
    masses = [plant.GetBodyByName(f"link_{i}").default_mass() for i in range(1, 7)]
    np.testing.assert_allclose(masses, [3.761, 8.058, 2.846, 1.37, 1.3, 0.365])


def test_the_ur5e_s_centres_of_mass_are_the_published_ones(ur5e):
    # UR's dynamics table gives each link's centre of mass in its DH frame i.
    com_F = [(0.0, -0.02561, 0.00193), (0.2125, 0.0, 0.11336), (0.15, 0.0, 0.0265),
             (0.0, -0.0018, 0.01634), (0.0, 0.0018, 0.01634), (0.0, 0.0, -0.001159)]
    plant, context = ur5e
    q = np.array([0.3, -1.1, 0.7, -0.4, 1.2, -2.0])
    plant.SetPositions(context, q)
    for i, p_F in enumerate(com_F, start=1):
        body = plant.GetBodyByName(f"link_{i}")
        X_WB = plant.EvalBodyPoseInWorld(context, body)
        p_W = X_WB @ body.CalcCenterOfMassInBodyFrame(context)
        np.testing.assert_allclose(p_W, (dh_pose(q, i) @ np.append(p_F, 1.0))[:3], atol=1e-9)


def test_the_ur5e_starts_where_the_iiwa_starts():
    """``arm: {model: ur5e}`` alone: its start, solved by IK, puts its flange
    where the IIWA's start puts the IIWA's, checked through the DH table
    from the UR5e's shipped base pose; its elbow bent to its rule's side."""
    from activeeye_drake.rig.arms import SHIPPED_ARMS, arm_model, iiwa_start_flange_pose
    from activeeye_drake.scenario import load_scenario
    scenario = load_scenario(scenario_text="{arm: {model: ur5e}}")
    arm = arm_model(scenario.arm)
    shipped = SHIPPED_ARMS["ur5e"]
    X_WB = RigidTransform(RollPitchYaw(np.radians(shipped.base_rpy_deg)), shipped.base_xyz_m)
    np.testing.assert_allclose(X_WB.GetAsMatrix4() @ dh_pose(arm.q0),
                               iiwa_start_flange_pose().GetAsMatrix4(), atol=1e-5)
    assert np.degrees(arm.q0[2]) > scenario.servo.elbow_bend_deg
    assert arm.size == 6 and not arm.redundant


@pytest.mark.parametrize("text", [
    "{sensor: {fidelity: kinematic}, arm: {model: ur5e}}",
    # On the plant's dynamics, with every arm effect on the UR5e's joints.
    "{sensor: {fidelity: projected}, arm: {model: ur5e}, arm_effects: {repeatability_mm: 0.05,"
    " joint_offset_deg: 0.01, backlash_deg: 0.0167}}",
])
def test_the_ur5e_runs_the_paper_s_trial(text):
    from activeeye_drake.scenario import load_scenario
    from activeeye_drake.trial import build_trial, run_trial
    trial = build_trial(load_scenario(scenario_text=text))
    record = run_trial(trial, seed=2)
    assert record["arm"] == "ur5e" and len(record["q_arm"]) == 6
    assert record["converged"], record["reason"]
    from activeeye_drake.cli import trial_summary
    assert trial_summary(record).splitlines()[0].endswith(", arm ur5e")
    assert np.all(np.abs(record["error_mm"]) < np.asarray(record["one_pixel_bound_mm"]))

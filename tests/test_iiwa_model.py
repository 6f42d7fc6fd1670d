"""The IIWA 14 model file against the published kinematics."""

import numpy as np
import pytest
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant

from activeeye_drake.rig.resources import model_path

# Published joint-origin heights at q = 0 (joints 1..7), and the flange.
HEIGHTS_M = np.array([0.1575, 0.36, 0.5645, 0.78, 0.9645, 1.18, 1.261])
FLANGE_M = 1.261 + 0.045


@pytest.fixture(scope="module")
def iiwa():
    plant = MultibodyPlant(time_step=0.0)
    Parser(plant).AddModels(str(model_path("iiwa14.sdf")))
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("iiwa_link_0"))
    plant.Finalize()
    return plant


def joint_origins(plant, q):
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, q)
    return np.array([plant.GetFrameByName(f"iiwa_link_{i}").CalcPoseInWorld(context)
                     .translation() for i in range(1, 8)]), \
        plant.GetFrameByName("iiwa_link_ee").CalcPoseInWorld(context).translation()


def test_loads_alone_with_seven_actuated_joints(iiwa):
    assert iiwa.num_positions() == 7
    assert iiwa.num_actuators() == 7
    assert iiwa.CalcTotalMass(iiwa.CreateDefaultContext()) == pytest.approx(
        5.0 + 5.76 + 6.35 + 3.5 + 3.5 + 3.5 + 1.8 + 1.2)


def test_joint_heights_at_zero(iiwa):
    origins, flange = joint_origins(iiwa, np.zeros(7))
    np.testing.assert_allclose(origins[:, :2], 0.0, atol=1e-6)
    np.testing.assert_allclose(origins[:, 2], HEIGHTS_M, atol=1e-6)
    np.testing.assert_allclose(flange, [0, 0, FLANGE_M], atol=1e-6)


@pytest.mark.parametrize("a, b", [(0.6, 0.0), (0.4, -1.1), (-0.3, 0.9)])
def test_planar_bend_matches_published_lengths(iiwa, a, b):
    # Joint 2 turns about world +y and joint 4 about world -y at q1 = q3 = 0;
    # the links above each bend swing rigidly in the x-z plane.
    origins, flange = joint_origins(iiwa, np.array([0, a, 0, b, 0, 0, 0]))
    shoulder = np.array([0, 0, HEIGHTS_M[1]])
    elbow = shoulder + (HEIGHTS_M[3] - HEIGHTS_M[1]) * np.array([np.sin(a), 0, np.cos(a)])
    expected = [np.array([0, 0, HEIGHTS_M[0]]), shoulder,
                shoulder + (HEIGHTS_M[2] - HEIGHTS_M[1]) * np.array([np.sin(a), 0, np.cos(a)]),
                elbow]
    forearm = np.array([np.sin(a - b), 0, np.cos(a - b)])
    expected += [elbow + (h - HEIGHTS_M[3]) * forearm for h in HEIGHTS_M[4:]]
    np.testing.assert_allclose(origins, np.array(expected), atol=1e-6)
    np.testing.assert_allclose(flange, elbow + (FLANGE_M - HEIGHTS_M[3]) * forearm, atol=1e-6)


def test_limits_are_the_published_ones(iiwa):
    lower = iiwa.GetPositionLowerLimits()
    velocity = iiwa.GetVelocityUpperLimits()
    effort = iiwa.GetEffortUpperLimits()
    np.testing.assert_allclose(np.degrees(-lower), [170, 120, 170, 120, 170, 120, 175],
                               atol=1e-6)
    np.testing.assert_allclose(np.degrees(velocity), [85, 85, 100, 75, 130, 135, 135],
                               atol=1e-6)
    np.testing.assert_allclose(effort, [320, 320, 176, 176, 110, 40, 40])

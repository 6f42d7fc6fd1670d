"""The servo's plain functions against hand-made linear models."""

import numpy as np
import pytest

from activeeye_drake.servo_math import (broyden_update, condition_number, gaze_jacobian,
                                        gaze_step, jacobian_from_probes, offset_goal,
                                        rescale_for_zoom, servo_displacement, zoom_factor)

J_TRUE = np.array([[30.0, 1200.0, -40.0], [50.0, -20.0, -1250.0], [-600.0, 80.0, 30.0]])


def test_probes_recover_a_linear_model_exactly():
    dF = 0.01 * np.eye(3)
    du = -J_TRUE @ dF
    np.testing.assert_allclose(jacobian_from_probes(du, dF), J_TRUE)
    # Non-orthogonal, redundant probes: least squares.
    dF = np.array([[0.01, 0, 0, 0.005], [0, 0.01, 0, 0.005], [0, 0, 0.01, -0.004]])
    np.testing.assert_allclose(jacobian_from_probes(-J_TRUE @ dF, dF), J_TRUE)


def test_broyden_moves_the_model_towards_the_truth_along_the_step():
    J = J_TRUE * 1.1
    dF = np.array([0.004, -0.002, 0.001])
    du = -J_TRUE @ dF
    updated, accepted = broyden_update(J, dF, du, min_step_m=1e-3, max_relative_change=0.5)
    assert accepted
    # After the update the model predicts the observed change exactly ...
    np.testing.assert_allclose(-updated @ dF, du)
    # ... and is nearer the truth.
    assert np.linalg.norm(updated - J_TRUE) < np.linalg.norm(J - J_TRUE)


def test_broyden_guards_short_steps_and_outliers():
    dF = np.array([0.0002, 0.0, 0.0])
    same, accepted = broyden_update(J_TRUE, dF, np.array([5.0, 5.0, 5.0]), 1e-3, 0.3)
    assert not accepted and same is J_TRUE
    dF = np.array([0.005, 0.0, 0.0])
    same, accepted = broyden_update(J_TRUE, dF, np.array([500.0, -300.0, 800.0]), 1e-3, 0.3)
    assert not accepted


def test_servo_step_reaches_the_goal_and_respects_the_step_limit():
    T, F = np.array([0.6, 0.05, 0.47]), np.array([0.6, 0.052, 0.473])
    u = J_TRUE @ (T - F)
    dF = servo_displacement(J_TRUE, u, np.zeros(3), gain=1.0, max_step_m=0.1)
    np.testing.assert_allclose(F + dF, T)
    dF = servo_displacement(J_TRUE, u, np.zeros(3), gain=1.0, max_step_m=0.001)
    assert np.linalg.norm(dF) == pytest.approx(0.001)
    offset = np.array([0.0, 0.0, 0.004])
    dF = servo_displacement(J_TRUE, u, offset_goal(J_TRUE, offset), gain=1.0, max_step_m=1.0)
    np.testing.assert_allclose(F + dF, T + offset)


def test_zoom_rescaling_and_the_measured_factor():
    np.testing.assert_allclose(rescale_for_zoom(J_TRUE, 1.8), 1.8 * J_TRUE)
    assert zoom_factor(110.0, 198.0) == pytest.approx(1.8)
    with pytest.raises(ValueError):
        zoom_factor(float("nan"), 100.0)
    assert condition_number(np.diag([1.0, 2.0, 4.0])) == pytest.approx(4.0)


def test_gaze_jacobian_and_step():
    G_true = np.array([[2400.0, 150.0], [-60.0, 2500.0]])
    dangles = np.radians([[0.5, 0.0], [0.0, 0.5]])
    G = gaze_jacobian(G_true @ dangles, dangles)
    np.testing.assert_allclose(G, G_true)
    uv, goal = np.array([30.0, -20.0]), np.array([0.0, -100.0])
    step = gaze_step(G, uv, goal, gain=1.0, max_step_rad=1.0)
    np.testing.assert_allclose(uv + G_true @ step, goal, atol=1e-9)
    step = gaze_step(G, uv, goal, gain=1.0, max_step_rad=0.001)
    assert np.abs(step).max() == pytest.approx(0.001)

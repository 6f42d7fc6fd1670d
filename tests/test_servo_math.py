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


def test_projection_fit_and_triangulation_recover_a_pinhole():
    from activeeye_drake.servo_math import fit_projection_matrix, triangulate
    rng = np.random.default_rng(1)
    # Two pinholes 0.94 m apart, 2 m from the points, looking back along -x.
    def camera(y):
        R_CW = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, -1.0], [-1.0, 0.0, 0.0]])
        t = -R_CW @ np.array([2.7, y, 0.8])
        return np.diag([2500.0, 2500.0, 1.0]) @ np.column_stack([R_CW, t])
    P_l, P_r = camera(-0.47), camera(0.47)
    def project(P, p):
        x = P @ np.append(p, 1.0)
        return x[:2] / x[2]
    points = np.array([0.7, 0.1, 0.5]) + rng.uniform(-0.02, 0.02, (9, 3))
    fit_l = fit_projection_matrix(points, [project(P_l, p) for p in points])
    fit_r = fit_projection_matrix(points, [project(P_r, p) for p in points])
    q = np.array([0.71, 0.09, 0.48])
    np.testing.assert_allclose(triangulate(fit_l, fit_r, project(P_l, q), project(P_r, q)), q,
                               atol=1e-7)
    with pytest.raises(ValueError, match="at least 6"):
        fit_projection_matrix(points[:5], np.zeros((5, 2)))


def test_huber_jacobian_outweighs_one_corrupted_step():
    """Eight steps of a known J with 0.05 px noise, one of them 5 px off (a
    look with a displaced corner): least squares is pulled by it, Huber's
    IRLS is not."""
    from activeeye_drake.servo_math import huber_jacobian
    rng = np.random.default_rng(7)
    J = np.array([[30.0, -1250.0, 10.0], [15.0, 20.0, -1250.0], [-420.0, -60.0, 5.0]])
    dF = rng.normal(size=(3, 8)) * 0.004
    du = -J @ dF + 0.05 * rng.normal(size=(3, 8))
    du[:, 5] += [0.0, 0.0, 5.0]
    plain = du @ np.linalg.pinv(-dF)
    robust = huber_jacobian(dF, du, 0.5)
    error = lambda K: np.linalg.norm(K - J) / np.linalg.norm(J)
    # Huber bounds the step's influence (it does not reject it): the closer
    # the threshold to the noise, the less it counts.
    assert error(plain) > 0.2 and error(plain) > 4 * error(robust)
    assert error(huber_jacobian(dF, du, 0.1)) < 0.02
    # Without outliers it is least squares.
    clean = -J @ dF + 0.05 * rng.normal(size=(3, 8))
    np.testing.assert_allclose(huber_jacobian(dF, clean, 10.0), clean @ np.linalg.pinv(-dF),
                               rtol=1e-9, atol=1e-9)

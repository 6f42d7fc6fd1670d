"""Image-based visual servoing beside the paper's method: its interaction
matrix is the projection's derivative, and on a pinhole head it converges
as calibrated and after a zoom the calibration does not know of."""

import dataclasses as dc

import numpy as np
import pytest
from servo_plants import PinholeHead, run_servo

from activeeye_drake.scenario import ServoConfig, load_scenario
from activeeye_drake.servo import DONE, Ibvs, IbvsController, make_controller
from activeeye_drake.servo.ibvs import ibvs_step, point_image_jacobian, stereo_interaction_matrix

TARGET = np.array([0.75, 0.0, 0.42])
START = TARGET + np.array([0.03, 0.06, 0.05])


def projection_matrix(head: PinholeHead, camera: str) -> np.ndarray:
    """The pinhole head's true 3 x 4 projection (centred px) of world points."""
    f = head.f_px(camera)
    R_CW = head.R_WC(camera).T
    return np.diag([f, f, 1.0]) @ np.column_stack([R_CW, -R_CW @ head.position[camera]])


def project(P: np.ndarray, p: np.ndarray) -> np.ndarray:
    x = P @ np.append(p, 1.0)
    return x[:2] / x[2]


def test_the_interaction_matrix_is_the_projections_derivative():
    head = PinholeHead(TARGET)
    P = {c: projection_matrix(head, c) for c in ("left_camera", "right_camera")}
    # The matrix is the pinhole's: it projects as the head does.
    np.testing.assert_allclose(project(P["left_camera"], START),
                               head.project("left_camera", START), atol=1e-9)
    step = 1e-6
    numeric = np.vstack([np.column_stack([
        (project(P[c], START + step * e) - project(P[c], START - step * e)) / (2 * step)
        for e in np.eye(3)]) for c in ("left_camera", "right_camera")])
    np.testing.assert_allclose(stereo_interaction_matrix(P, START), numeric, rtol=1e-6)
    # In the camera frame it is the classic (f/Z) [[1, 0, -x], [0, 1, -y]] R_CW.
    c = "left_camera"
    p_C = head.R_WC(c).T @ (START - head.position[c])
    x, y = p_C[:2] / p_C[2]
    classic = head.f_px(c) / p_C[2] * np.array([[1, 0, -x], [0, 1, -y]]) @ head.R_WC(c).T
    np.testing.assert_allclose(point_image_jacobian(P[c], START), classic, rtol=1e-9)


def test_a_step_is_capped_and_points_down_the_error():
    L = np.vstack([np.eye(3)[:2] * 1000.0, np.eye(3)[[0, 2]] * 1000.0])
    error = np.array([10.0, 0.0, 10.0, 0.0])
    step = ibvs_step(L, error, 0.5, 1.0)
    np.testing.assert_allclose(step, [-0.005, 0.0, 0.0], atol=1e-12)
    assert np.linalg.norm(ibvs_step(L, 1e4 * error, 1.0, 0.03)) == pytest.approx(0.03)


@pytest.mark.parametrize("condition", ["as_calibrated", "after_zoom"])
def test_ibvs_converges_as_calibrated_and_after_zoom(condition):
    config = dc.replace(ServoConfig(), controller=Ibvs(condition), final_focal_length_mm=45.0)
    head = PinholeHead(TARGET, noise_px=0.05, seed=7)
    memory = run_servo(IbvsController(config, condition, 25.0), head, config, START)
    assert memory.stage == DONE, memory.reason
    assert [z["to_mm"] for z in memory.zooms] == [45.0]
    error_mm = 1000.0 * (memory.p_WE_command - head.T)
    # Closed in the images, a zoom the calibration does not know of changes
    # the servo's rate, not where it converges in the images. Depth and
    # lateral error stay inside a pixel's worth at 45 mm (0.99, 0.46 mm).
    assert np.all(np.abs(error_mm[:2]) < [0.99, 0.46]), error_mm
    # The approach offset is not closed in the images: its image size comes
    # from the calibration, k = 45/25 too small after the zoom, so the servo
    # stops offset/k above the target, and the open-loop final move removes
    # the whole offset: it ends offset (1 - 1/k) low.
    offset_mm = 1000.0 * config.approach_offset_m
    expected_z = 0.0 if condition == "as_calibrated" else -offset_mm * (1.0 - 25.0 / 45.0)
    assert error_mm[2] == pytest.approx(expected_z, abs=0.15)


def test_the_scenario_names_ibvs_as_a_controller_and_campaign_method():
    scenario = load_scenario(scenario_text="{servo: {controller: !Ibvs {}}, campaign: {methods: "
                                           "[!Uncalibrated {}, !Ibvs {condition: after_zoom}]}}")
    assert isinstance(make_controller(scenario.servo, 25.0), IbvsController)

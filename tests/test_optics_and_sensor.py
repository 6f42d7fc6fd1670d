"""Unit tests of the plain optics and sensor functions against hand values."""

import numpy as np
import pytest

from activeeye_drake.rig.optics import (centred_from_pixel, focal_length_px, intrinsics_matrix,
                                        pan_tilt_towards, pixel_from_centred, principal_point_px,
                                        project_points, step_focal_length)
from activeeye_drake.rig.sensor import integrate_pixels, render_camera_info


def test_intrinsics_of_the_default_sensor():
    K = intrinsics_matrix(25.0, 0.010, 640, 480)
    np.testing.assert_allclose(K, [[2500, 0, 319.5], [0, 2500, 239.5], [0, 0, 1]])
    assert focal_length_px(45.0, 0.010) == pytest.approx(4500.0)
    with pytest.raises(ValueError, match="-1"):
        focal_length_px(-1.0, 0.01)


def test_principal_point_and_centring_round_trip():
    np.testing.assert_allclose(principal_point_px(641, 481), [320, 240])
    uv = np.array([[10.0, 20.0], [319.5, 239.5]])
    np.testing.assert_allclose(centred_from_pixel(uv, 640, 480)[1], [0, 0])
    np.testing.assert_allclose(pixel_from_centred(centred_from_pixel(uv, 640, 480), 640, 480), uv)


def test_projection_of_hand_placed_points():
    K = intrinsics_matrix(25.0, 0.010, 640, 480)
    # Camera at (0, 0, 1) looking down world -z, image x along world +x.
    X_WC = np.eye(4)
    X_WC[:3, :3] = np.diag([1.0, -1.0, -1.0])
    X_WC[:3, 3] = [0, 0, 1]
    uv = project_points(K, X_WC, np.array([[0.0, 0.0, 0.0], [0.1, 0.05, -1.0], [0, 0, 2.0]]))
    np.testing.assert_allclose(uv[0], [319.5, 239.5])
    # 2 m away: u = 319.5 + 2500 * 0.1 / 2, v = 239.5 - 2500 * 0.05 / 2.
    np.testing.assert_allclose(uv[1], [444.5, 177.0])
    assert np.isnan(uv[2]).all()  # behind the camera


def test_zoom_motor_moves_at_its_rate_and_stays_in_range():
    assert step_focal_length(25.0, 45.0, 20.0, 0.01, 12.5, 75.0) == pytest.approx(25.2)
    assert step_focal_length(25.0, 25.1, 20.0, 0.01, 12.5, 75.0) == pytest.approx(25.1)
    assert step_focal_length(25.0, 5.0, 20.0, 0.01, 12.5, 75.0) == pytest.approx(24.8)
    assert step_focal_length(74.9, 200.0, 20.0, 0.01, 12.5, 75.0) == pytest.approx(75.0)


def test_pan_tilt_towards_points():
    pan, tilt = pan_tilt_towards(np.array([2.0, 2.0, 0.11]), 0.11)
    assert pan == pytest.approx(np.pi / 4) and tilt == pytest.approx(0.0)
    pan, tilt = pan_tilt_towards(np.array([1.0, 0.0, 0.11 - 1.0]), 0.11)
    assert pan == pytest.approx(0.0) and tilt == pytest.approx(np.pi / 4)  # looks down


def test_integrate_pixels_is_a_box_average():
    fine = np.zeros((6, 9, 3), np.uint8)
    fine[0, 0] = 255          # one of nine fine pixels lit: mean 28.33 -> 28
    fine[3:6, 6:9] = 90       # a whole block
    fine[3, 3:6] = 200        # a third of a block: mean 66.67 -> 67
    image = integrate_pixels(fine, 3)
    assert image.shape == (2, 3, 3)
    np.testing.assert_array_equal(image[:, :, 0], [[28, 0, 0], [0, 67, 90]])


def test_render_camera_info_corrects_the_renderer_half_pixel():
    K = intrinsics_matrix(25.0, 0.010, 640, 480)
    info = render_camera_info(K, 640, 480, 1)
    # The renderer draws the optical axis at CameraInfo's centre minus 0.5.
    assert (info.center_x(), info.center_y()) == (320.0, 240.0)
    info = render_camera_info(K, 640, 480, 3)
    assert (info.width(), info.height()) == (1920, 1440)
    assert (info.center_x(), info.center_y()) == (960.0, 720.0)
    assert info.focal_x() == pytest.approx(7500.0)

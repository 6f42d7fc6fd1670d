"""The rsd and the pseudo-image against pinhole projections placed by hand.

The stereo head here is written in the test (look-at cameras, imperfections
applied as rotations and offsets), independent of the package's optics."""

import numpy as np
import pytest

from activeeye_drake.rig.pseudo_image import (COMMON_SCALE, PAPER, compute_pseudo_image,
                                              pseudo_image_vector, relative_stereo_disparity,
                                              relative_stereo_disparity_common_scale)


def rot(axis: str, angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return {"x": np.array([[1, 0, 0], [0, c, -s], [0, s, c]]),
            "y": np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]]),
            "z": np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])}[axis]


def look_at(position, target) -> np.ndarray:
    """R_WC of a camera at ``position`` looking at ``target`` (z forward, x
    right, y down; world z up)."""
    z = np.asarray(target, float) - position
    z /= np.linalg.norm(z)
    x = np.cross(z, [0.0, 0.0, 1.0])
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(z, x), z])


class Camera:
    def __init__(self, position, aim, f_px, roll=0.0, tilt=0.0):
        self.p = np.asarray(position, float)
        self.R = look_at(self.p, aim) @ rot("z", roll) @ rot("x", -tilt)
        self.f = f_px

    def __call__(self, p_W):
        p_C = self.R.T @ (np.asarray(p_W, float) - self.p)
        return self.f * p_C[:2] / p_C[2]


def head(aim=(0.6, 0.05, 0.32), f_px=2500.0, cyclotorsion=0.0, tilt_difference=0.0,
         vertical_offset=0.0, focal_mismatch=0.0, right_aim=None):
    left = Camera([2.6, -0.47, 0.86], aim, f_px)
    right = Camera([2.6, 0.47, 0.86 + vertical_offset], right_aim or aim,
                   f_px * (1 + focal_mismatch), cyclotorsion, tilt_difference)
    return left, right


def rsd_of(left, right, T, F):
    return relative_stereo_disparity(left(T), left(F), right(T), right(F))


T0 = np.array([0.62, 0.05, 0.47])   # the target corner, 0.15 m above the aim


HEADS = [dict(), dict(f_px=4500.0), dict(cyclotorsion=np.radians(1.0),
                                         tilt_difference=np.radians(0.5),
                                         vertical_offset=0.005, focal_mismatch=0.02),
         dict(aim=(0.5, -0.1, 0.2), cyclotorsion=np.radians(-0.7), focal_mismatch=-0.02),
         dict(right_aim=(0.7, 0.2, 0.3), tilt_difference=np.radians(-0.4))]


@pytest.mark.parametrize("config", HEADS)
def test_zero_when_the_points_coincide(config):
    left, right = head(**config)
    for T in (T0, T0 + [0.03, -0.04, 0.02]):
        assert rsd_of(left, right, T, T) == pytest.approx(0.0, abs=1e-9)
        u = compute_pseudo_image(left(T), left(T), right(T), right(T)).u
        np.testing.assert_allclose(u, 0.0, atol=1e-9)
        u = compute_pseudo_image(left(T), left(T), right(T), right(T), method=COMMON_SCALE,
                                 vertical_scale=1.03).u
        np.testing.assert_allclose(u, 0.0, atol=1e-9)


@pytest.mark.parametrize("config", HEADS)
@pytest.mark.parametrize("offset", [[0.005, 0, 0], [0, 0.005, 0], [0, 0, 0.005],
                                    [-0.002, 0.001, -0.003]])
def test_nonzero_when_the_points_differ_along_any_axis(config, offset):
    left, right = head(**config)
    F = T0 + np.array(offset)
    u = compute_pseudo_image(left(T0), left(F), right(T0), right(F)).u
    # Some component of the pseudo-image sees a 5 mm separation by > 1 px.
    assert np.abs(u).max() > 1.0


def test_sign_tells_which_is_nearer_and_magnitude_grows_along_a_line_of_sight():
    left, right = head(cyclotorsion=np.radians(0.5), focal_mismatch=0.01)
    ray = T0 - left.p
    ray /= np.linalg.norm(ray)
    values = []
    for depth_offset in (-0.02, -0.01, -0.003, 0.003, 0.01, 0.02):
        F = T0 + depth_offset * ray  # positive: F farther from the left camera
        u = compute_pseudo_image(left(T0), left(F), right(T0), right(F)).u
        np.testing.assert_allclose(u[:2], 0.0, atol=1e-9)  # same left line of sight
        values.append(u[2])
    signs = np.sign(values)
    assert np.all(signs[:3] == signs[0]) and np.all(signs[3:] == -signs[0])
    assert np.all(np.diff(values) * -signs[0] > 0)  # monotonic in relative depth


# With a tilt difference beta the ratio v_l / v_r itself is off by about
# beta * Z / Y (7 % for beta = 0.6 deg at Y/Z = 0.15, measured with this
# set-up), an error eq. (2)'s cos(beta) does not carry; so eq. (2) is checked
# where it holds to first order, at beta = 0, for any vergence.
@pytest.mark.parametrize("gamma_deg, beta_deg", [(0.0, 0.0), (-25.0, 0.0), (10.0, 0.0)])
def test_matches_eq_2_to_first_order(gamma_deg, beta_deg):
    # Left camera at the origin looking along +z; the right one at (d_x, 0,
    # d_z) in the left frame, turned by gamma about +y (negative gamma verges
    # it towards the left camera's axis) and tilted by a small beta. For T and
    # F on one left line of sight, eq. (2) reads
    # |rsd| = f n |Z_t - Z_f| / (Z_f Z_t), n = d_x cos(gamma)/cos(beta) - d_z sin(gamma).
    f, d_x, d_z = 2500.0, 0.94, 0.05
    gamma, beta = np.radians(gamma_deg), np.radians(beta_deg)
    R_right = rot("y", gamma) @ rot("x", -beta)
    t_right = np.array([d_x, 0.0, d_z])

    def project_left(p):
        return f * p[:2] / p[2]

    def project_right(p):
        q = R_right.T @ (p - t_right)
        return f * q[:2] / q[2]

    direction = np.array([0.12, 0.15, 1.0])
    Z_f = 2.0
    for dZ in (0.002, -0.004):
        F, T = direction * Z_f, direction * (Z_f + dZ)
        rsd = relative_stereo_disparity(project_left(T), project_left(F), project_right(T),
                                        project_right(F), min_abs_v_px=1.0)
        n = d_x * np.cos(gamma) / np.cos(beta) - d_z * np.sin(gamma)
        expected = f * n * abs(dZ) / (Z_f * (Z_f + dZ))
        assert abs(rsd) == pytest.approx(expected, rel=0.02)


@pytest.mark.parametrize("config", HEADS[:3])
def test_right_focal_length_leaves_rsd_unchanged_and_zoom_scales_u(config):
    F = T0 + np.array([-0.004, -0.006, -0.01])
    left, right = head(**config)
    base = compute_pseudo_image(left(T0), left(F), right(T0), right(F)).u
    right.f *= 1.07
    changed = compute_pseudo_image(left(T0), left(F), right(T0), right(F)).u
    np.testing.assert_allclose(changed, base, rtol=1e-9, atol=1e-9)
    left.f *= 1.8
    right.f *= 1.8
    zoomed = compute_pseudo_image(left(T0), left(F), right(T0), right(F)).u
    np.testing.assert_allclose(zoomed, 1.8 * base, rtol=1e-9)


def test_guard_trips_where_it_should_and_nowhere_else():
    lt, lf = (10.0, -100.0), (12.0, -120.0)
    for v_rt, v_rf, trips in [(-40.1, -60.0, None), (-39.9, -60.0, "v_lt/v_rt"),
                              (-60.0, 39.0, "v_lf/v_rf"), (-60.0, 0.0, "v_lf/v_rf"),
                              (80.0, 41.0, None)]:
        args = (lt, lf, (8.0, v_rt), (9.0, v_rf))
        if trips is None:
            assert np.isfinite(relative_stereo_disparity(*args, min_abs_v_px=40.0))
        else:
            with pytest.raises(ValueError, match=trips):
                relative_stereo_disparity(*args, min_abs_v_px=40.0)
            result = compute_pseudo_image(*args, method=PAPER, min_abs_v_px=40.0)
            assert not result.valid and trips in result.reason
            assert np.all(np.isnan(result.u))
    # The threshold is the caller's.
    assert np.isfinite(relative_stereo_disparity(lt, lf, (8.0, -5.0), (9.0, -60.0),
                                                 min_abs_v_px=2.0))


def test_common_scale_form_and_pseudo_image_vector_by_hand():
    rsd = relative_stereo_disparity_common_scale((10, 5), (4, 1), (7, 3), (2, 0), 1.1)
    assert rsd == pytest.approx((10 - 4) - 1.1 * (7 - 2))
    np.testing.assert_allclose(pseudo_image_vector((10, 5), (4, 1), rsd), [6, 4, rsd])
    with pytest.raises(ValueError, match="vertical scale"):
        relative_stereo_disparity_common_scale((0, 0), (0, 0), (0, 0), (0, 0), float("nan"))


def test_common_scale_from_an_edge_matches_the_paper_where_both_are_sound():
    # Away from the principal-point row, the two forms agree to first order.
    left, right = head(cyclotorsion=np.radians(0.3), focal_mismatch=0.01)
    edge_top, edge_bottom = T0, T0 - [0.0, 0.0, 0.094]
    scale = (left(edge_bottom)[1] - left(edge_top)[1]) / (right(edge_bottom)[1]
                                                          - right(edge_top)[1])
    F = T0 + np.array([-0.003, 0.002, 0.004])
    paper = rsd_of(left, right, T0, F)
    common = relative_stereo_disparity_common_scale(left(T0), left(F), right(T0), right(F),
                                                    scale)
    assert common == pytest.approx(paper, abs=0.05 * abs(paper) + 0.05)

"""The paper's calculated bounds: a pixel of error triangulated through two
cameras, against the parallel-stereo figures worked by hand, and the page's
reading of what makes the vertical bound the smaller."""

import numpy as np

from activeeye_drake.analysis.paper_bounds import geometry_rows, stereo_one_pixel_error_mm
from activeeye_drake.rig.optics import intrinsics_matrix


def test_a_pixel_triangulated_through_parallel_cameras_moves_the_point_as_worked_by_hand():
    # Two cameras along +z, B apart on x, a point on the midline at depth Z:
    # one pixel in one camera's u moves the point Z^2 / (f B) in depth and
    # half a pixel's span, Z / 2f, across; one camera's v, Z / 2f up or down
    # (the other camera holds the rest). All four at once: a pixel's span
    # across and up, two pixels of disparity in depth.
    f_px, B, Z = 2500.0, 0.94, 2.05
    K = intrinsics_matrix(25.0, 0.010, 640, 480)
    cameras = []
    for x in (-B / 2, B / 2):
        X_WC = np.eye(4)
        X_WC[0, 3] = x
        cameras.append((K, X_WC))
    one, every = stereo_one_pixel_error_mm(cameras, np.array([0.0, 0.0, Z]))
    np.testing.assert_allclose(one, 1000 * np.array([Z / (2 * f_px), Z / (2 * f_px),
                                                      Z ** 2 / (f_px * B)]), rtol=0.03)
    np.testing.assert_allclose(every, 1000 * np.array([Z / f_px, Z / f_px,
                                                        2 * Z ** 2 / (f_px * B)]), rtol=0.03)


def test_only_short_pixels_put_the_vertical_bound_well_below_the_horizontal():
    rows = geometry_rows()
    formula = {name: b for name, _, _, reading, b in rows if reading == "the paper's formula"}
    square, grabbed = (b for name, b in formula.items())
    assert square[2] == square[1]
    np.testing.assert_allclose(grabbed[2] / grabbed[1], 0.009375 / 0.0125)
    for name, where, tilt, reading, b in rows:
        if name.startswith("square") and reading != "the paper's formula":
            # Square pixels: never more than a few per cent below, and above
            # once the head looks down with every coordinate off.
            assert b[2] / b[1] > 0.95, (where, reading, b)
            if tilt > 5 and "all four" in reading:
                assert b[2] > b[1], (where, reading, b)

"""Finely integrated windows: the turned window camera and its homography."""

import numpy as np
import pytest
from pydrake.common.value import AbstractValue

from activeeye_drake.rig_diagram import build_rig
from activeeye_drake.referee.ground_truth import frame_pixel
from activeeye_drake.rig.optics import intrinsics_matrix, project_points
from activeeye_drake.scenario import load_scenario
from activeeye_drake.rig.sensor import (ImageLine, PixelWindow, composite_windows, window_camera,
                                        window_sample_map, window_sampling)

ALONG_X = ImageLine((0.0, 0.0), (1.0, 0.0))


@pytest.mark.parametrize("window, along", [
    (PixelWindow(0, 0, 40, 30), None), (PixelWindow(590, 420, 50, 60), None),
    (PixelWindow(300, 220, 40, 40), None),
    # Coarse along x (an edge along x), and along y (a tilted edge near y).
    (PixelWindow(20, 400, 40, 15, ALONG_X), 1),
    (PixelWindow(500, 30, 14, 40, ImageLine((0.0, 0.0), (0.2, 0.98))), 1)])
def test_window_camera_sees_the_same_rays(window, along):
    K = intrinsics_matrix(45.0, 0.010, 640, 480)
    s = 4
    camera = window_camera(K, window, s, along)
    sampling = window_sampling(window, s, along)
    np.testing.assert_allclose(np.diag(camera.K)[:2], np.array(sampling) * K[0, 0])
    # Its principal point is inside its own image and the window's samples land
    # inside it too.
    map_x, map_y = window_sample_map(K, camera, window, s)
    assert map_x.shape == (s * window.height, s * window.width)
    assert 0 < map_x.min() and map_x.max() < camera.width_px - 1
    assert 0 < map_y.min() and map_y.max() < camera.height_px - 1
    # A world point seen by C at a window pixel is seen by V where the map says.
    rng = np.random.default_rng(0)
    for _ in range(5):
        u = window.x0 + rng.uniform(0, window.width - 1)
        v = window.y0 + rng.uniform(0, window.height - 1)
        p_C = 1.7 * np.linalg.solve(K, [u, v, 1.0])
        X_CV = np.eye(4)
        X_CV[:3, :3] = camera.R_CV
        in_V = project_points(camera.K, X_CV, p_C)
        # The map's sample (i, j) sits at u = x0 - 0.5 + (j + 0.5) / s.
        j = (u - window.x0 + 0.5) * s - 0.5
        i = (v - window.y0 + 0.5) * s - 0.5
        j0, i0 = int(j), int(i)
        a, b = j - j0, i - i0
        interp = lambda m: ((1 - a) * (1 - b) * m[i0, j0] + a * (1 - b) * m[i0, j0 + 1]
                            + (1 - a) * b * m[i0 + 1, j0] + a * b * m[i0 + 1, j0 + 1])
        np.testing.assert_allclose([interp(map_x), interp(map_y)], in_V, atol=1e-3)


def test_window_pixels_equal_a_finely_oversampled_full_frame():
    fine = 6
    coarse_rig = build_rig(load_scenario(
        scenario_text=f"{{sensor: {{oversampling: 1, window_oversampling: {fine}}}}}"))
    fine_rig = build_rig(load_scenario(scenario_text=f"{{sensor: {{oversampling: {fine}}}}}"))
    frames = []
    for rig, with_windows in ((coarse_rig, True), (fine_rig, False)):
        context = rig.diagram.CreateDefaultContext()
        camera = rig.cameras["left_camera"]
        camera_context = camera.GetMyMutableContextFromRoot(context)
        if with_windows:
            windows = tuple(
                PixelWindow(int(p[0]) - 24, int(p[1]) - 24, 48, 48)
                for p in (frame_pixel(rig, context, "left_camera", name, centred=False)
                          for name in ("target_corner", "reference_corner")))
            camera.GetInputPort("windows").FixValue(camera_context, AbstractValue.Make(windows))
        # The reference: every pixel rendered 6x finer, no windows.
        frames.append(camera.render(camera_context, full_frame=True,
                                    windows=None if with_windows else ()))
    windowed, reference = frames
    assert len(windowed.windows) == 2
    for w in windowed.windows:
        a = windowed.rgb[w.y0:w.y0 + w.height, w.x0:w.x0 + w.width].astype(float)
        b = reference.rgb[w.y0:w.y0 + w.height, w.x0:w.x0 + w.width].astype(float)
        assert np.abs(a - b).mean() < 0.5       # grey levels of 255
        assert np.abs(a - b).max() <= 12        # edge pixels: bilinear resampling
    # Outside the windows the frame is the coarse (point-sampled) render.
    assert windowed.rgb.shape == reference.rgb.shape


@pytest.mark.parametrize("direction, along, expected", [
    ((1.0, 0.0), 1, (1, 6)),           # along x: one sample a pixel along it
    ((0.0, -1.0), 1, (6, 1)),          # along y
    ((0.96, 0.28), 1, (2, 6)),         # tan 0.29: ceil(6 x 0.29) = 2 along x
    ((0.6, 0.8), 1, (6, 5)),           # nearer y, tan 0.75: ceil(4.5) = 5
    ((0.7071, 0.7071), 1, (6, 6)),     # 45 degrees: no axis to spare
    ((1.0, 0.0), 3, (3, 6)),           # never fewer than asked for
    ((1.0, 0.0), 6, (6, 6)),           # as fine as window_oversampling: both axes
    (None, 1, (6, 6)),                 # a window on no edge
])
def test_window_sampling_along_the_nearest_axis_follows_the_edge_s_tilt(direction, along,
                                                                       expected):
    edge = None if direction is None else ImageLine((10.0, 10.0), direction)
    assert window_sampling(PixelWindow(0, 0, 40, 15, edge), 6, along) == expected
    # Between two samples along that axis the edge moves across it by no more
    # than the spacing of the samples across it (1/6 px).
    if direction is not None and min(expected) < 6:
        du, dv = map(abs, direction)
        tangent, coarse = min(du, dv) / max(du, dv), min(expected)
        assert tangent / coarse <= 1 / 6 + 1e-9


def test_overlapping_windows_give_each_pixel_the_one_finest_across_its_nearest_edge():
    image = np.zeros((20, 20, 3), np.uint8)
    # A corner at (5, 5): a window along its row (edge along x) and one along
    # its column (edge along y), both coarse along their edges; and a window
    # fine on both axes over the corner itself.
    row = PixelWindow(0, 2, 20, 7, ImageLine((5.0, 5.0), (1.0, 0.0)))
    column = PixelWindow(2, 0, 7, 20, ImageLine((5.0, 5.0), (0.0, 1.0)))
    fill = lambda w, grey: np.full((w.height, w.width, 3), grey, np.uint8)  # noqa: E731
    composite_windows(image, [row, column], [fill(row, 100), fill(column, 200)], 6, 1)
    assert image[3, 15, 0] == 100        # on the row's strip, clear of the column's
    assert image[5, 8, 0] == 100         # 0 px from the row's edge, 3 from the column's
    assert image[8, 5, 0] == 200         # 3 px from the row's edge, 0 from the column's
    assert image[4, 3, 0] == 100         # 1 from the row's edge, 2 from the column's
    assert image[15, 4, 0] == 200        # the column's strip alone
    assert image[0, 0, 0] == 0           # neither
    # Sampled as finely on both axes (the default), windows are pasted in turn.
    pasted = np.zeros_like(image)
    composite_windows(pasted, [row, column], [fill(row, 100), fill(column, 200)], 6, 6)
    assert pasted[5, 8, 0] == 200 and pasted[3, 15, 0] == 100
    # A window fine on both axes takes every pixel it covers but those on a
    # later window's own edge (as fine there); between two windows fine on
    # both axes the later one wins, as whole windows pasted in turn.
    corner = PixelWindow(3, 3, 5, 5)
    composite_windows(image, [row, corner, column],
                      [fill(row, 100), fill(corner, 50), fill(column, 200)], 6, 1)
    assert (image[3:8, [3, 4, 6, 7], 0] == 50).all() and (image[3:8, 5, 0] == 200).all()
    assert image[10, 5, 0] == 200 and image[2, 4, 0] == 200 and image[3, 1, 0] == 100
    composite_windows(image, [corner, PixelWindow(5, 5, 5, 5)],
                      [fill(corner, 10), fill(corner, 20)], 6, 1)
    assert image[6, 6, 0] == 20 and image[3, 3, 0] == 10


def test_windows_coarse_along_their_edges_keep_the_edge_of_a_fine_full_frame():
    """The target's two edge windows sampled once a pixel along their edges:
    beside the tracked edge the pixels are those of a frame rendered six
    times finer on both axes, for a sixth of the rendered pixels or less."""
    frames, pixels = {}, {}
    for along, text in ((1, "{sensor: {oversampling: 1, window_along_edge_oversampling: 1}}"),
                        (None, "{sensor: {oversampling: 6}}")):
        rig = build_rig(load_scenario(scenario_text=text))
        camera = rig.cameras["left_camera"]
        camera_context = camera.GetMyContextFromRoot(rig.diagram.CreateDefaultContext())
        frames[along] = camera.render(camera_context, full_frame=True,
                                      windows=None if along else ())
        K = camera.intrinsics(camera_context)
        pixels[along] = [(window_camera(K, w, 6, along), window_camera(K, w, 6))
                         for w in frames[along].windows]
    windowed, reference = frames[1], frames[None]
    target_windows = windowed.windows[:2]
    assert [w.edge is not None for w in target_windows] == [True, True]
    for w in target_windows:
        u, v = np.meshgrid(np.arange(w.x0, w.x0 + w.width), np.arange(w.y0, w.y0 + w.height))
        beside = w.edge.distance_px(u, v) <= 2.0
        a = windowed.rgb[w.y0:w.y0 + w.height, w.x0:w.x0 + w.width].astype(float)[beside]
        b = reference.rgb[w.y0:w.y0 + w.height, w.x0:w.x0 + w.width].astype(float)[beside]
        assert np.abs(a - b).mean() < 1.5       # grey levels of 255
        assert np.abs(a - b).max() <= 32
    coarse = sum(c.width_px * c.height_px for c, _ in pixels[1])
    fine = sum(f.width_px * f.height_px for _, f in pixels[1])
    assert coarse <= fine / 6 * 1.2   # a sixth, and the margins

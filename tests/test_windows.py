"""Finely integrated windows: the turned window camera and its homography."""

import numpy as np
import pytest
from pydrake.common.value import AbstractValue

from activeeye_drake.diagram import build_rig
from activeeye_drake.ground_truth import frame_pixel
from activeeye_drake.optics import intrinsics_matrix, project_points
from activeeye_drake.scenario import load_scenario
from activeeye_drake.sensor import PixelWindow, window_camera, window_sample_map


@pytest.mark.parametrize("window", [PixelWindow(0, 0, 40, 30), PixelWindow(590, 420, 50, 60),
                                    PixelWindow(300, 220, 40, 40)])
def test_window_camera_sees_the_same_rays(window):
    K = intrinsics_matrix(45.0, 0.010, 640, 480)
    s = 4
    camera = window_camera(K, window, s)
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

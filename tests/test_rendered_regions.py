"""Which pixels a frame renders: the tracked disks' rectangles and the fine
windows on each corner's edges, and that the tracker measures the same there
as in a frame rendered whole."""

import numpy as np
import pytest

from activeeye_drake.rig.corner_tracking import observe_image, tracker_config_for
from activeeye_drake.referee.ground_truth import frame_pixel
from activeeye_drake.rig.scene import CAMERA_NAMES
from activeeye_drake.rig.optics import intrinsics_matrix
from activeeye_drake.rig.sensor import (PixelWindow, TrackedFace, bounding_window, edge_windows,
                                        project_tracked_face, render_regions)
from rig_helpers import random_tracking_view


def test_edge_windows_hold_each_edge_where_the_tracker_samples_it():
    corner = np.array([100.3, 200.7])
    neighbours = np.array([[20.0, 202.0], [101.0, 300.0]])  # left, and down
    windows = edge_windows(corner, neighbours, start_fraction=0.06, reach_px=30.0,
                           margin_px=6.0)
    assert len(windows) == 2
    for w, n in zip(windows, neighbours):
        length = np.linalg.norm(n - corner)
        direction = (n - corner) / length
        normal = np.array([-direction[1], direction[0]])
        # Every sample of every profile: 6 % of the edge out to 30 px along it,
        # 4 px either side of it.
        for d in np.linspace(0.06 * length, 30.0, 10):
            for k in (-4.0, 4.0):
                p = corner + d * direction + k * normal
                assert w.x0 <= p[0] <= w.x0 + w.width - 1
                assert w.y0 <= p[1] <= w.y0 + w.height - 1
        # A thin strip along the edge, not the square the two edges span.
        assert min(w.width, w.height) <= 16 and max(w.width, w.height) <= 44


def test_a_face_square_on_projects_by_the_pinhole():
    # Camera at the origin looking along +z; a 90 x 94 mm face 2 m away, its
    # tracked corner 45 mm right of and 47 mm above the axis (v is down).
    K = intrinsics_matrix(25.0, 0.010, 640, 480)   # f = 2500 px
    face = TrackedFace(p_B_corner=np.array([0.045, -0.047, 0.0]),
                       p_B_neighbours=np.array([[-0.045, -0.047, 0.0], [0.045, 0.047, 0.0]]),
                       p_B_outline=np.array([[0.045, -0.047, 0.0]]))
    X_WB = np.eye(4)
    X_WB[2, 3] = 2.0
    seen = project_tracked_face(K, np.eye(4), X_WB, face)
    f, c = 2500.0, np.array([319.5, 239.5])
    np.testing.assert_allclose(seen.corner_px, c + f * np.array([0.045, -0.047]) / 2.0)
    np.testing.assert_allclose(seen.face_px[2], c + f * np.array([-0.045, 0.047]) / 2.0)
    assert seen.depth_m == pytest.approx(2.0)


def test_render_regions_cover_every_box_and_hold_the_principal_point():
    centre = np.array([319.5, 239.5])
    boxes = [PixelWindow(40, 30, 100, 90), PixelWindow(400, 300, 120, 100), None,
             PixelWindow(600, 450, 100, 100)]  # the last one is cut by the border
    regions = render_regions(boxes, centre, 640, 480)
    covered = np.zeros((480, 640), bool)
    for r in regions:
        assert r.x0 <= 319 and r.x0 + r.width >= 321 and r.y0 <= 239 and r.y0 + r.height >= 241
        assert r.x0 >= 0 and r.y0 >= 0 and r.x0 + r.width <= 640 and r.y0 + r.height <= 480
        covered[r.y0:r.y0 + r.height, r.x0:r.x0 + r.width] = True
    for b in boxes:
        if b is not None:
            b = b.clipped(640, 480)
            assert covered[b.y0:b.y0 + b.height, b.x0:b.x0 + b.width].all()
    # Two boxes on either side of the centre are cheaper as one rectangle.
    merged = render_regions([PixelWindow(250, 200, 60, 60), PixelWindow(330, 200, 60, 60)],
                            centre, 640, 480)
    assert len(merged) == 1


def test_bounding_window_ignores_points_behind_the_camera():
    assert bounding_window(np.full((3, 2), np.nan), 2.0) is None
    w = bounding_window(np.array([[10.2, 5.5], [np.nan, np.nan], [20.0, 9.0]]), 1.0)
    assert (w.x0, w.y0, w.x0 + w.width - 1, w.y0 + w.height - 1) == (9, 4, 21, 10)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_tracked_regions_frame_measures_what_a_whole_frame_does(rig, seed):
    """The tracker reads only the tracked disks' rectangles, so a frame that
    renders just those gives the same corners (to 0.01 px: a few edge pixels
    of a point-sampled render fall differently when the principal point
    shifts) and sizes as a frame rendered whole, and its corners are as
    accurate against the ground truth."""
    context = rig.diagram.CreateDefaultContext()
    random_tracking_view(rig, context, np.random.default_rng(300 + seed))
    perception = rig.scenario.perception
    config = tracker_config_for(perception.min_area_px, perception.window_half_size_px)
    for camera in CAMERA_NAMES:
        system = rig.cameras[camera]
        camera_context = system.GetMyContextFromRoot(context)
        observations = []
        for full in (False, True):
            frame = system.render(camera_context, full_frame=full)
            first = observe_image(frame.rgb, 0.0, frame.principal_point_px, config)
            observations.append(observe_image(frame.rgb, 0.0, frame.principal_point_px,
                                              config, first))
            if not full:
                total = sum(r.width * r.height for r in frame.regions)
                assert total < 0.75 * 640 * 480
        regions, whole = observations
        assert regions.valid and whole.valid
        for a, b in ((regions.target, whole.target), (regions.reference, whole.reference)):
            np.testing.assert_allclose(a.corner_px, b.corner_px, atol=0.01)
            if np.isfinite(b.size_px):
                assert a.size_px == pytest.approx(b.size_px, rel=1e-3)
        truth = frame_pixel(rig, context, camera, "target_corner")
        assert np.abs(regions.target_uv - truth).max() < 0.5


@pytest.mark.parametrize("effects", ["{sensor: {blur_sigma_px: 3.0}}",
                                     "{sensor: {read_noise_grey: 8.0, shot_noise_grey: 2.0}}"])
def test_a_blurred_or_noisy_frame_renders_only_the_tracked_rectangles_and_measures_alike(effects):
    """Blur and noise need no whole frame: the rectangles are grown by the
    blur's reach, so the trackers see what a blurred whole frame shows (the
    same noise draws: frame n of a seeded camera), and the frame renders a
    fraction of the pixels. Around each face the two frames' pixels agree
    but for a few that point sampling puts differently when the principal
    point shifts (with the rectangles not grown, about 10 % of them differ
    at 3 px of blur)."""
    from activeeye_drake.rig_diagram import build_rig
    from activeeye_drake.rig.resources import scenario_path
    from activeeye_drake.scenario import load_scenario
    rig = build_rig(load_scenario(scenario_path("default.yaml"), effects))
    context = rig.diagram.CreateDefaultContext()
    random_tracking_view(rig, context, np.random.default_rng(301))
    perception = rig.scenario.perception
    config = tracker_config_for(perception.min_area_px, perception.window_half_size_px)
    for camera in CAMERA_NAMES:
        system = rig.cameras[camera]
        camera_context = system.GetMyContextFromRoot(context)
        system.SetSeed(camera_context, 5)
        observations, frames = [], []
        for full in (False, True):
            frame = system.render(camera_context, full_frame=full)
            first = observe_image(frame.rgb, 0.0, frame.principal_point_px, config)
            observations.append(observe_image(frame.rgb, 0.0, frame.principal_point_px,
                                              config, first))
            frames.append(frame.rgb.astype(int))
            if not full:
                assert sum(r.width * r.height for r in frame.regions) < 0.75 * 640 * 480
        for face in frame.truth.tracked:
            box = bounding_window(face.outline_px, 2.0)
            rows, columns = slice(box.y0, box.y0 + box.height), slice(box.x0, box.x0 + box.width)
            differ = np.abs(frames[0][rows, columns] - frames[1][rows, columns]).max(axis=2)
            assert (differ > 0).mean() < 0.01
        regions, whole = observations
        assert regions.valid and whole.valid
        for a, b in ((regions.target, whole.target), (regions.reference, whole.reference)):
            np.testing.assert_allclose(a.corner_px, b.corner_px, atol=0.01)
            assert a.size_px == pytest.approx(b.size_px, rel=1e-3)

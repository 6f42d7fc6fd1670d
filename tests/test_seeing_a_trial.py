"""Watching a trial: the video (one frame per look, both views), the Meshcat
replay's first view and frustums, and the replay opened in a real browser."""

import json
import shutil
import subprocess
import sys

import cv2
import numpy as np
import pytest

from activeeye_drake.scenario import load_scenario
from activeeye_drake.systems.frustum_visualizer import frustum_segments
from activeeye_drake.views.viewing import framing_camera_pose, in_view, scene_points

PROJECTED = "{sensor: {fidelity: projected}}"


def run_cli(*args, timeout=600):
    result = subprocess.run([sys.executable, "-m", "activeeye_drake.cli", *args],
                            capture_output=True, text=True, timeout=timeout)
    assert result.returncode == 0, result.stderr
    return result


@pytest.fixture(scope="module")
def video_trial(tmp_path_factory):
    out = tmp_path_factory.mktemp("video")
    run_cli("trial", "--seed", "1", "--focal", "35", "--scenario_text", PROJECTED,
            "--video", str(out / "trial.mp4"), "--json", str(out / "trial.json"))
    return out, json.loads((out / "trial.json").read_text())


def test_the_video_has_one_frame_per_look_and_both_views(video_trial):
    out, record = video_trial
    capture = cv2.VideoCapture(str(out / "trial.mp4"))
    frames = []
    while True:
        ok, frame = capture.read()
        if not ok:
            break
        frames.append(frame)
    assert len(frames) == record["looks"]
    height, width = frames[0].shape[:2]
    # Each view over its legend strip (42 px), over the caption bar (46 px).
    assert width == 2 * 640 + 4 and height == 480 + 42 + 46
    # Both views are images of the scene, not blank: each half has structure,
    # and the two halves differ (two cameras 0.94 m apart).
    left, right = frames[-1][:480, :640].astype(float), frames[-1][:480, 644:].astype(float)
    assert left.std() > 10 and right.std() > 10
    assert np.abs(left - right).mean() > 2
    # The zoom shows: the last look sees the target larger than the first.
    assert not np.array_equal(frames[0], frames[-1])


def test_a_gif_video_is_written_too(tmp_path):
    from PIL import Image
    path = tmp_path / "trial.gif"
    run_cli("trial", "--seed", "2", "--scenario_text", PROJECTED, "--video", str(path),
            "--json", str(tmp_path / "trial.json"))
    looks = json.loads((tmp_path / "trial.json").read_text())["looks"]
    with Image.open(path) as gif:
        assert gif.n_frames == looks


def test_a_video_file_that_is_not_mp4_or_gif_is_refused(tmp_path):
    result = subprocess.run([sys.executable, "-m", "activeeye_drake.cli", "trial", "--video",
                             str(tmp_path / "trial.avi")], capture_output=True, text=True,
                            timeout=120)
    assert result.returncode == 2 and "trial.avi" in result.stderr
    assert "Traceback" not in result.stderr


def test_the_first_view_frames_the_arm_the_disks_and_the_head():
    points = scene_points(load_scenario())
    camera, target = framing_camera_pose(points)
    assert np.all(in_view(points, camera, target))
    # Not from afar: the scene fills the view (some point near its edge).
    assert not np.all(in_view(points, camera, target, margin=0.6))


def test_a_frustum_spans_the_field_of_view_of_its_focal_length():
    # A 6.4 x 4.8 mm sensor behind a 25 mm lens sees +-7.3 deg across.
    starts, ends = frustum_segments(25.0, 6.4, 4.8, 2.0)
    edge = ends[:, 0]
    assert np.allclose(starts[:, :4], 0.0)
    assert np.degrees(np.arctan2(edge[0], edge[2])) == pytest.approx(
        np.degrees(np.arctan(3.2 / 25.0)))
    assert np.degrees(np.arctan2(edge[1], edge[2])) == pytest.approx(
        np.degrees(np.arctan(2.4 / 25.0)))


def test_a_replay_draws_a_scene_in_a_real_browser(tmp_path):
    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    if chromium is None:
        pytest.skip("Chromium is not installed (.ci/run installs Debian's chromium)")
    replay = tmp_path / "replay.html"
    run_cli("trial", "--seed", "0", "--scenario_text", PROJECTED, "--record", str(replay))
    assert replay.stat().st_size > 100_000
    shot = tmp_path / "replay.png"
    subprocess.run([chromium, "--headless=new", "--no-sandbox", "--use-gl=swiftshader",
                    "--enable-unsafe-swiftshader", "--disable-background-networking",
                    "--disable-component-update", "--disable-sync", "--no-first-run",
                    f"--user-data-dir={tmp_path / 'profile'}", "--window-size=1280,720",
                    # --virtual-time-budget hung now and then on this page (its
                    # render loop never idles); --timeout takes the shot anyway.
                    "--disable-quic", "--timeout=8000", f"--screenshot={shot}",
                    replay.as_uri()], stdin=subprocess.DEVNULL, capture_output=True,
                   timeout=180)
    image = cv2.imread(str(shot))
    assert image is not None, "Chromium wrote no screenshot"
    # A blank page is one colour; the scene has the arm, the disks, the head.
    assert image.std() > 15
    # More than a handful of colours: shaded geometry, not a flat background.
    assert len(np.unique(image.reshape(-1, 3) // 16, axis=0)) > 20


class RecordingMeshcat:
    """Stands in for Meshcat: keeps what a visualiser sends it."""

    def __init__(self):
        self.calls = []

    def SetLineSegments(self, path, starts, ends, width, rgba):
        self.calls.append(("lines", path, np.array(starts), np.array(ends)))

    def SetTransform(self, path, X, time_in_recording=None):
        self.calls.append(("transform", path, X.GetAsMatrix4(), time_in_recording))

    def SetProperty(self, path, name, value, time_in_recording=None):
        self.calls.append(("property", path, name, list(value), time_in_recording))


def test_each_frustum_follows_its_cameras_pose_and_zoom():
    from pydrake.math import RigidTransform, RollPitchYaw
    from pydrake.systems.framework import DiagramBuilder

    from activeeye_drake.systems.frustum_visualizer import FrustumVisualizer
    meshcat = RecordingMeshcat()
    X_TC = RigidTransform(RollPitchYaw(0.1, -0.2, 0.3), [0.01, 0.02, 0.03])
    builder = DiagramBuilder()
    frustums = builder.AddSystem(FrustumVisualizer(
        meshcat, {"left_camera": (1, X_TC, (0, 0, 1, 1))}, (6.4, 4.8), 25.0))
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    own = frustums.GetMyContextFromRoot(context)
    X_WT = RigidTransform(RollPitchYaw(0.0, 0.0, 0.5), [2.75, 0.47, 0.75])
    frustums.GetInputPort("body_poses").FixValue(own, [RigidTransform(), X_WT])
    frustums.GetInputPort("left_camera.focal_length_mm").FixValue(own, [45.0])
    context.SetTime(1.5)
    diagram.ForcedPublish(context)
    transform = next(c for c in meshcat.calls if c[0] == "transform")
    np.testing.assert_allclose(transform[2], (X_WT @ X_TC).GetAsMatrix4(), atol=1e-12)
    assert transform[3] == 1.5                               # into the recording, at t
    scale = next(c for c in meshcat.calls if c[0] == "property")
    assert scale[2] == "scale" and scale[3] == pytest.approx([25.0 / 45.0, 25.0 / 45.0, 1.0])

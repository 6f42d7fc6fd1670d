"""`activeeye view --record` writes a self-contained Meshcat replay and the images."""

import subprocess
import sys

import cv2


def test_view_records_a_replay_and_writes_both_images(tmp_path):
    html = tmp_path / "rig.html"
    result = subprocess.run(
        [sys.executable, "-m", "activeeye_drake.cli", "view", "--duration", "0.35",
         "--record", str(html), "--images", str(tmp_path)],
        capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    # A replay is recorded, nothing served: no address announced to watch.
    assert "http://" not in result.stdout + result.stderr
    text = html.read_text()
    # Self-contained: the viewer's script is inlined and the recording is in it.
    assert "<script" in text and "animation" in text.lower()
    assert "src=\"http" not in text
    assert "pseudo-image u = [" in result.stdout
    for name in ("left_camera", "right_camera"):
        image = cv2.imread(str(tmp_path / f"{name}.png"))
        assert image.shape == (480, 640, 3)
        assert image.std() > 10  # a real scene, not a blank frame
        tracked = cv2.imread(str(tmp_path / f"{name}_tracked.png"))
        # The view with its overlay, over a legend strip.
        view = tracked[:image.shape[0]]
        assert view.shape == image.shape and (view != image).any()
        assert tracked.shape[0] > image.shape[0]

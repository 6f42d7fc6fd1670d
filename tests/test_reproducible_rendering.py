"""A rendered trial is a pure function of (scenario, seed): the same record and
the same pixels whatever ran before it in the process, with either render
engine and either motion."""

import hashlib
import json
import subprocess
import sys

import numpy as np
import pytest

from activeeye_drake.scenario import load_scenario
from activeeye_drake.systems.camera import ZoomCamera
from activeeye_drake.trial import build_trial, run_trial

SCENARIOS = ["{servo: {final_focal_length_mm: 35}}",
             "{servo: {final_focal_length_mm: 35}, sensor: {renderer: gl}, motion: ideal}"]


def _run_with_render_hashes(trial, seed, monkeypatch) -> tuple[dict, list[str]]:
    """The trial's record and a hash of every image the renderer returned."""
    hashes = []
    render = ZoomCamera._rendered

    def hashed(self, *args):
        image = render(self, *args)
        hashes.append(hashlib.sha1(np.ascontiguousarray(image).tobytes()).hexdigest())
        return image

    with monkeypatch.context() as patch:
        patch.setattr(ZoomCamera, "_rendered", hashed)
        record = run_trial(trial, seed)
    return record, hashes


@pytest.mark.parametrize("scenario_text", SCENARIOS, ids=["vtk", "gl_ideal_motion"])
def test_first_trial_of_a_rig_equals_the_same_seed_run_later(monkeypatch, tmp_path,
                                                             scenario_text):
    trial = build_trial(load_scenario(scenario_text=scenario_text))
    first, first_frames = _run_with_render_hashes(trial, 7, monkeypatch)
    run_trial(trial, 2)
    again, again_frames = _run_with_render_hashes(trial, 7, monkeypatch)
    assert first["converged"] and again["converged"]
    assert first["looks"] == again["looks"]
    assert len(first_frames) == len(again_frames) > 20
    differing = [i for i, (a, b) in enumerate(zip(first_frames, again_frames)) if a != b]
    assert differing == []
    assert first["error_mm"] == again["error_mm"]
    # And in a process of its own (the command line, as a user reruns one trial).
    path = tmp_path / "trial.json"
    subprocess.run([sys.executable, "-m", "activeeye_drake.cli", "trial", "--seed", "7",
                    "--scenario_text", scenario_text, "--json", str(path)],
                   check=True, capture_output=True, timeout=300)
    alone = json.loads(path.read_text())
    assert alone["looks"] == first["looks"]
    assert alone["error_mm"] == first["error_mm"]

"""Seeded end-to-end trials: the paper's task, scored against ground truth."""

import json
import subprocess
import sys

import numpy as np
import pytest

from activeeye_drake.referee.paper import one_pixel_error_mm
from activeeye_drake.scenario import load_scenario
from activeeye_drake.trial import build_trial, run_trial


def test_one_pixel_bound_is_the_papers_geometry():
    # Baseline 940 mm, depth 2050 mm, 10 um pixels, 25 mm: a pixel spans
    # 2050 * 0.01 / 25 = 0.82 mm across, and 2050^2 * 0.01 / (25 * 940) mm deep.
    np.testing.assert_allclose(one_pixel_error_mm(25.0), [1.7883, 0.82, 0.82], atol=1e-4)
    np.testing.assert_allclose(one_pixel_error_mm(45.0), one_pixel_error_mm(25.0) * 25 / 45)


@pytest.mark.parametrize("focal, fixate, seed", [(25, False, 3), (45, True, 4)])
def test_trial_converges_inside_the_one_pixel_bound(focal, fixate, seed):
    trial = build_trial(load_scenario(scenario_text=(
        f"{{servo: {{final_focal_length_mm: {focal}, fixate: {str(fixate).lower()}}}}}")))
    record = run_trial(trial, seed)
    assert record["converged"], record["reason"]
    # The score is the ground truth: the corners' world positions.
    error = np.array(record["p_W_reference_corner"]) - np.array(record["p_W_target_corner"])
    np.testing.assert_allclose(record["error_mm"], 1000 * error)
    assert np.all(np.abs(record["error_mm"]) <= one_pixel_error_mm(focal))
    # Zooming, k measured from the images within 1 % of the lens's true ratio.
    assert len(record["k_measured"]) == (0 if focal == 25 else 2)
    for measured, true in zip(record["k_measured"], record["k_true"]):
        assert measured == pytest.approx(true, rel=0.01)
    if fixate:
        assert record["stage_time_s"]["fixate"] > 0
    # The start the seed drew, 80-150 mm from the target corner (the default
    # randomisation), and the corner got there.
    start = np.array(record["p_W_reference_start"])
    assert 0.08 - 1e-9 <= np.linalg.norm(start - record["p_W_target_corner"]) <= 0.15 + 1e-9
    # Where the wall time went: the parts add up to it, and renders were made.
    parts = record["timing_s"]
    assert set(parts) == {"setup", "physics", "render", "sensor", "tracking", "control",
                          "other"}
    assert all(v >= 0 for v in parts.values())
    assert sum(parts.values()) == pytest.approx(record["wall_time_s"], rel=0.05)
    # ...and the measured parts, not the remainder, account for it.
    assert parts["other"] < 0.05 * record["wall_time_s"]
    assert parts["render"] > 0 and record["render_calls"] > 0
    # At most two tracked rectangles and two edge windows a corner, a camera a look.
    assert record["render_calls"] <= 2 * (2 + 2 * 2) * record["looks"]
    # The render's split between the tracked rectangles and the edge windows
    # (the trial's counters) accounts for every call, pixel and second of it.
    counters = trial.timing.counters
    kinds = ("region", "window")
    assert sum(counters[f"{k}_render_calls"] for k in kinds) == record["render_calls"]
    assert sum(counters[f"{k}_pixels_rendered"] for k in kinds) == record["pixels_rendered"]
    assert sum(counters[f"{k}_render_s"] for k in kinds) == pytest.approx(parts["render"])
    assert counters["region_render_calls"] <= 2 * 2 * record["looks"]
    assert counters["window_render_calls"] <= 2 * 2 * 2 * record["looks"]
    # The rectangles rendered cover the disks' boxes (at sensor.oversampling 1,
    # a pixel rendered a pixel): they hold at least the boxes' pixels.
    assert 0 < counters["region_box_pixels"] <= counters["region_pixels_rendered"]


def test_a_trial_is_a_pure_function_of_scenario_and_seed(tmp_path):
    runs = []
    for _ in range(2):
        out = tmp_path / f"trial_{len(runs)}.json"
        result = subprocess.run(
            [sys.executable, "-m", "activeeye_drake.cli", "trial", "--seed", "7", "--json",
             str(out)], capture_output=True, text=True, timeout=600)
        assert result.returncode == 0, result.stderr
        assert "error, reference corner minus target corner" in result.stdout
        runs.append(json.loads(out.read_text()))
    for key in ("error_mm", "q_arm", "X_W_target", "iterations", "reason", "converged",
                "p_W_reference_corner", "sim_time_s"):
        assert runs[0][key] == runs[1][key], key
    for key in ("seed", "focal_mm", "fixate", "wall_time_s", "k_measured", "k_true",
                "jacobian_condition", "stage_time_s"):
        assert key in runs[0]


@pytest.mark.parametrize("args, named", [
    (["--focal", "100"], "servo.final_focal_length_mm = 100.0 is outside the zoom range"),
    (["--focal", "20"], "servo.final_focal_length_mm = 20.0 is below"),
    (["--scenario_text", "{servo: {estimator: !Newton {}}}"], "!Newton is not a known tag"),
    (["--scenario", "missing.yaml"], "missing.yaml"),
    (["--scenario_text", "{servo: {zoom_speed: 1}}"], "zoom_speed"),
])
def test_bad_trial_command_line_exits_2(args, named):
    result = subprocess.run([sys.executable, "-m", "activeeye_drake.cli", "trial", *args],
                            capture_output=True, text=True, timeout=120)
    assert result.returncode == 2
    lines = [l for l in result.stderr.splitlines() if l.startswith("activeeye:")]
    assert len(lines) == 1 and named in lines[0] and "Traceback" not in result.stderr


def test_a_simulation_that_fails_exits_1_with_one_line():
    # SAP does not converge at a 50 ms step with the arm's collision geometry.
    result = subprocess.run(
        [sys.executable, "-m", "activeeye_drake.cli", "trial", "--focal", "45",
         "--scenario_text", "{plant_config: {time_step: 0.05}, collision_geometry: true}"],
        capture_output=True, text=True, timeout=300)
    assert result.returncode == 1
    lines = [line for line in result.stderr.splitlines() if line.startswith("activeeye:")]
    assert len(lines) == 1 and "simulation failed" in lines[0]
    assert "Traceback" not in result.stderr


def test_the_scenarios_random_seed_is_the_trials_default_seed(tmp_path):
    out = tmp_path / "trial.json"
    result = subprocess.run(
        [sys.executable, "-m", "activeeye_drake.cli", "trial", "--json", str(out),
         "--scenario_text", "{random_seed: 5, sensor: {fidelity: projected}}"],
        capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    assert json.loads(out.read_text())["seed"] == 5


def test_the_heads_own_imperfections_add_to_what_a_seed_draws():
    from activeeye_drake.trial import draw_setup
    plain = draw_setup(build_trial(load_scenario()), 3).imperfections
    skewed = draw_setup(build_trial(load_scenario(scenario_text=(
        "{head: {imperfections: {focal_mismatch: 0.05, cyclotorsion_deg: 0.5}}}"))),
        3).imperfections
    assert skewed.focal_mismatch == pytest.approx(plain.focal_mismatch + 0.05)
    assert skewed.cyclotorsion_deg == pytest.approx(plain.cyclotorsion_deg + 0.5)
    assert skewed.vertical_offset_mm == plain.vertical_offset_mm


def test_readme_shows_what_its_first_command_prints(tmp_path):
    """README's sample output is the main job's (seed 0 of the default
    scenario), line for line, wall times aside."""
    import re
    from pathlib import Path
    readme = (Path(__file__).resolve().parent.parent / "README.md").read_text()
    shown = readme.split("## What a trial prints", 1)[1].split("```")[1].strip("\n")
    out = tmp_path / "out" / "trial.json"
    result = subprocess.run([sys.executable, "-m", "activeeye_drake.cli", "trial", "--scenario",
                             "sims/default.yaml", "--seed", "0", "--json", str(out)],
                            capture_output=True, text=True, timeout=600,
                            cwd=Path(__file__).resolve().parent.parent)
    assert result.returncode == 0, result.stderr
    printed = result.stdout.replace(str(out), "out/trial.json")

    def without_wall_times(text: str) -> list[str]:
        text = re.sub(r"[\d.]+ s of wall time", "T s of wall time", text)
        return [line for line in text.splitlines() if not line.startswith("  wall time, s:")]

    assert without_wall_times(printed.strip("\n")) == without_wall_times(shown)

"""The fidelity levels as two choices (what the trackers see, how the rig
moves), and Drake's two render engines: what each level builds, that the
kinematic shorthand is the same experiment as its spelled-out form, that
published campaigns keep their names, and the GL engine's display: started
where none is set, one a process, gone with it, refused in one line where
the machine has none."""

import json
import multiprocessing
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from activeeye_drake.diagram import build_trial
from activeeye_drake.rig_diagram import RENDERER_NAME, build_rig
from activeeye_drake.fidelity.levels import Level, level_of, level_of_tree
from activeeye_drake.campaigns.provenance import (campaign_scenario_yaml, read_manifest,
                                                  scenario_hash)
from activeeye_drake.scenario import load_scenario
from activeeye_drake.trial import run_trial

ROOT = Path(__file__).resolve().parents[1]
CLI = [sys.executable, "-m", "activeeye_drake.cli"]

LEVELS = {
    "{}": ("rendered", "dynamic"),
    "{sensor: {fidelity: projected}}": ("projected", "dynamic"),
    "{sensor: {fidelity: kinematic}}": ("projected", "ideal"),
    "{sensor: {fidelity: projected}, motion: ideal}": ("projected", "ideal"),
    "{motion: ideal}": ("rendered", "ideal"),
}


@pytest.mark.parametrize("text", list(LEVELS))
def test_each_level_builds_what_its_two_choices_need(text):
    observations, motion = LEVELS[text]
    scenario = load_scenario(scenario_text=text)
    level = level_of(scenario)
    assert (level.observations, level.motion) == (observations, motion)
    trial = build_trial(scenario)
    # Differential IK and the joint servos' command ports only on dynamic motion.
    assert (trial.diff_ik is None) == (motion == "ideal")
    assert trial.rig.diagram.HasInputPort("arm.position_command") == (motion == "dynamic")
    # A renderer wherever images are rendered, or the plant moves (for pictures).
    assert trial.rig.scene_graph.HasRenderer(RENDERER_NAME) == (
        observations == "rendered" or motion == "dynamic")
    tracker = trial.rig.trackers["left_camera"]
    assert (tracker._error_model is None) == (observations == "rendered")


def test_the_kinematic_shorthand_is_the_same_experiment_spelled_out():
    short = run_trial(build_trial(load_scenario(scenario_text="{sensor: {fidelity: kinematic}}")), 3)
    spelled = run_trial(build_trial(load_scenario(
        scenario_text="{sensor: {fidelity: projected}, motion: ideal}")), 3)
    for key in ("converged", "error_mm", "looks", "iterations", "sim_time_s", "final_u"):
        assert short[key] == spelled[key], key


def test_level_names_and_a_manifests_level():
    assert Level("rendered", "dynamic").name == "rendered"
    assert Level("rendered", "ideal", "gl").name == "rendered (gl), ideal motion"
    assert Level("projected", "ideal", "gl").name == "kinematic"
    # A manifest written before motion and renderer were keys.
    assert level_of_tree({"sensor": {"fidelity": "kinematic"}}) == Level("projected", "ideal")
    assert level_of_tree({}) == Level("rendered", "dynamic")


def test_spelling_out_the_new_keys_at_their_defaults_keeps_a_campaigns_name():
    plain = campaign_scenario_yaml(load_scenario(scenario_text="{}"))
    spelled = campaign_scenario_yaml(load_scenario(
        scenario_text="{motion: dynamic, sensor: {renderer: vtk}}"))
    assert scenario_hash(plain) == scenario_hash(spelled)
    other = campaign_scenario_yaml(load_scenario(scenario_text="{sensor: {renderer: gl}}"))
    assert scenario_hash(other) != scenario_hash(plain)


def test_every_published_campaign_keeps_the_name_its_records_carry():
    manifests = [read_manifest(p.parent) for p in sorted((ROOT / "docs").rglob("campaign.json"))]
    assert len(manifests) >= 20
    for manifest in manifests:
        # The hash stored when the campaign ran (or was migrated) is the one
        # today's code gives its scenario: a rerun resumes it.
        assert scenario_hash(manifest["scenario"]) == manifest["scenario_hash"]


# ---- the GL engine and its display ------------------------------------------
def _left_frame(engine: str, motion_text: str = "") -> np.ndarray:
    rig = build_rig(load_scenario(scenario_text=f"{{sensor: {{renderer: {engine}}}{motion_text}}}"))
    context = rig.diagram.CreateDefaultContext()
    rig.hold_commands(context)
    camera = rig.cameras["left_camera"]
    return camera.render(camera.GetMyContextFromRoot(context), full_frame=True).rgb.astype(int)


def test_both_engines_render_the_same_scene_in_one_process():
    # VTK's EGL context, left current, would make the GL engine's GLX
    # context fail (an X error ends the process): both in turn, twice.
    vtk, gl, vtk_again, gl_again = (_left_frame(e) for e in ("vtk", "gl", "vtk", "gl"))
    assert np.array_equal(vtk, vtk_again) and np.array_equal(gl, gl_again)
    differs = np.abs(vtk - gl).max(axis=2)
    # The same lights and colours: the engines differ only along silhouettes,
    # where a pixel's centre falls on one side of an edge or the other.
    assert differs.mean() < 1.0
    assert (differs > 10).mean() < 0.02
    # The disks' faces, the wall and the floor have the same grey levels.
    assert np.median(differs) == 0


_CHILD = """
import json, os, sys
from activeeye_drake.rig_diagram import build_rig
from activeeye_drake.rig.display import virtual_display_pid
from activeeye_drake.scenario import load_scenario
rig = build_rig(load_scenario(scenario_text="{sensor: {renderer: gl}}"))
context = rig.diagram.CreateDefaultContext()
rig.hold_commands(context)
camera = rig.cameras["left_camera"]
image = camera.render(camera.GetMyContextFromRoot(context), full_frame=True).rgb
print(json.dumps(dict(xvfb=virtual_display_pid(), display=os.environ["DISPLAY"],
                      mean=float(image.mean()))), flush=True)
if sys.argv[1] == "raise":
    raise RuntimeError("a failure after rendering")
"""


def _is_running_xvfb(pid: int) -> bool:
    try:
        status = Path(f"/proc/{pid}/status").read_text()
    except FileNotFoundError:
        return False
    return "Xvfb" in status and "State:\tZ" not in status


@pytest.mark.parametrize("ending", ["exit", "raise"])
def test_without_a_display_a_process_starts_its_own_and_it_ends_with_it(ending):
    env = {k: v for k, v in os.environ.items() if k != "DISPLAY"}
    result = subprocess.run([sys.executable, "-c", _CHILD, ending], env=env,
                            capture_output=True, text=True, timeout=120)
    # A server stopped under a live engine would end it with "XIO: fatal IO
    # error" and status 1 where it should end with 0.
    assert result.returncode == (0 if ending == "exit" else 1), result.stderr
    assert "XIO" not in result.stderr
    seen = json.loads(result.stdout.splitlines()[-1])
    assert seen["xvfb"] is not None and seen["mean"] > 20
    deadline = 50
    while _is_running_xvfb(seen["xvfb"]) and deadline:
        import time
        time.sleep(0.1)
        deadline -= 1
    assert not _is_running_xvfb(seen["xvfb"])


_GROUP_CHILD = """
import os, signal, time
from activeeye_drake.rig_diagram import build_rig
from activeeye_drake.scenario import load_scenario
signal.signal(signal.SIGINT, signal.SIG_IGN)
rig = build_rig(load_scenario(scenario_text="{sensor: {renderer: gl}}"))
context = rig.diagram.CreateDefaultContext()
rig.hold_commands(context)
camera = rig.cameras["left_camera"]
camera.render(camera.GetMyContextFromRoot(context), full_frame=True)
os.killpg(0, signal.SIGINT)       # Ctrl-C, as a terminal sends it to its group
time.sleep(0.5)
image = camera.render(camera.GetMyContextFromRoot(context), full_frame=True).rgb
print(float(image.mean()), flush=True)
"""


def test_a_signal_to_the_process_group_does_not_stop_its_virtual_display():
    env = {k: v for k, v in os.environ.items() if k != "DISPLAY"}
    result = subprocess.run([sys.executable, "-c", _GROUP_CHILD], env=env,
                            capture_output=True, text=True, timeout=120,
                            start_new_session=True)
    assert result.returncode == 0, result.stderr[-2000:]
    assert float(result.stdout.split()[-1]) > 20


def _display_of_a_child(queue) -> None:
    from activeeye_drake.rig.display import ensure_gl_display, virtual_display_pid
    queue.put((ensure_gl_display(), virtual_display_pid()))


def test_a_worker_of_a_process_with_a_virtual_display_gets_its_own():
    env = {k: v for k, v in os.environ.items() if k != "DISPLAY"}
    code = ("import multiprocessing as mp, sys\n"
            "sys.path.insert(0, %r)\n"
            "from test_levels_and_engines import _display_of_a_child\n"
            "from activeeye_drake.rig.display import ensure_gl_display, virtual_display_pid\n"
            "mine = (ensure_gl_display(), virtual_display_pid())\n"
            "q = mp.get_context('spawn').Queue()\n"
            "p = mp.get_context('spawn').Process(target=_display_of_a_child, args=(q,))\n"
            "p.start(); theirs = q.get(timeout=60); p.join()\n"
            "print(mine[0], mine[1], theirs[0], theirs[1])\n") % str(Path(__file__).parent)
    result = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                            text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    display, pid, child_display, child_pid = result.stdout.split()
    assert pid != "None" and child_pid != "None"
    assert child_display != display and child_pid != pid


def test_gl_without_xvfb_or_a_display_is_one_line_before_any_work(tmp_path):
    env = {k: v for k, v in os.environ.items() if k != "DISPLAY"}
    env["PATH"] = str(tmp_path)   # no Xvfb on it
    for args in (["trial", "--scenario_text", "{sensor: {renderer: gl}}"],
                 ["campaign", "--out", str(tmp_path / "c"), "--scenario_text",
                  "{sensor: {renderer: gl}, campaign: {trials_per_cell: 1}}"]):
        result = subprocess.run([*CLI, *args], env=env, capture_output=True, text=True,
                                timeout=120)
        assert result.returncode == 2, result.stderr
        lines = [line for line in result.stderr.splitlines() if line.startswith("activeeye:")]
        assert len(lines) == 1 and "sensor.renderer: gl needs an X display" in lines[0]
        assert "Traceback" not in result.stderr
    assert not (tmp_path / "c").exists()
    # The kinematic level renders nothing: it needs no display.
    result = subprocess.run([*CLI, "trial", "--scenario_text",
                             "{sensor: {fidelity: kinematic, renderer: gl}}"],
                            env=env, capture_output=True, text=True, timeout=120)
    assert result.returncode in (0, 1), result.stderr

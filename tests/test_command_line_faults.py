"""Every mistake on the command line is one line and exit 2, before any work;
Ctrl-C in a campaign is one line and exit 130, its finished trials kept."""

import json
import os
import signal
import subprocess
import sys
import time

import pytest

from activeeye_drake.campaigns.results import RESULTS_FILE

CLI = [sys.executable, "-m", "activeeye_drake.cli"]
PROJECTED_CELL = ("{sensor: {fidelity: projected}, "
                  "campaign: {heads: [static], focal_lengths_mm: [25.0], trials_per_cell: %d}}")


def run_cli(*args, timeout=120):
    started = time.perf_counter()
    result = subprocess.run([*CLI, *args], capture_output=True, text=True, timeout=timeout)
    return result, time.perf_counter() - started


# What the command prints if it builds a Diagram under run_cli_without_diagrams.
DIAGRAM_BUILT = "a Diagram was built"
# The command line with Drake's DiagramBuilder replaced before any module of
# the package imports it: building a Diagram stops the process.
WITHOUT_DIAGRAMS = f"""
import runpy, sys
import pydrake.systems.framework as framework

class NoDiagrams:
    def __init__(self, *args, **kwargs):
        sys.exit({DIAGRAM_BUILT!r})

framework.DiagramBuilder = NoDiagrams
sys.argv = ["activeeye", *sys.argv[1:]]
runpy.run_module("activeeye_drake.cli", run_name="__main__")
"""


def run_cli_without_diagrams(*args, timeout=120):
    return subprocess.run([sys.executable, "-c", WITHOUT_DIAGRAMS, *args], capture_output=True,
                          text=True, timeout=timeout)


def assert_one_line(result, named, code=2):
    assert result.returncode == code, result.stderr
    assert "Traceback" not in result.stderr
    lines = [line for line in result.stderr.splitlines() if line.startswith("activeeye:")]
    assert len(lines) == 1 and named in lines[0], result.stderr


@pytest.fixture
def a_file(tmp_path):
    path = tmp_path / "a_file"
    path.write_text("")
    return path


@pytest.mark.parametrize("args, named", [
    (["trial", "--json", "/proc/no_such_dir/trial.json"], "--json /proc/no_such_dir"),
    (["trial", "--video", "/proc/no_such_dir/trial.gif"], "--video /proc/no_such_dir"),
    (["trial", "--record", "/proc/no_such_dir/replay.html"], "--record /proc/no_such_dir"),
    (["trial", "--images", "/proc/no_such_dir"], "--images /proc/no_such_dir"),
    (["trial", "--json", "{tmp}"], "is a directory"),
    (["trial", "--images", "{file}"], "is a file"),
    (["trial", "--json", "{file}/x.json"], "is a file, not a directory"),
    (["trial", "--seed", "-1"], "--seed -1 must be an integer >= 0"),
    (["trial", "--scenario_text", "{servo: {gain: abc}}"], "servo.gain = 'abc'"),
    (["view", "--record", "/proc/no_such_dir/replay.html"], "--record /proc/no_such_dir"),
    (["view", "--scenario_text", "{head: {position_W_m: 5}}"], "head.position_W_m = 5"),
    (["campaign", "--out", "{file}"], "--out {file} is a file"),
    (["campaign", "--out", "/proc/no_such_dir/c"], "--out /proc/no_such_dir/c"),
    (["report", "{tmp}", "--out", "{file}"], "--out {file} is a file"),
    (["trial", "--scenario_text", "{sensor: {fidelity: kinematic}}", "--video", "{tmp}/t.gif"],
     "--video needs motion: dynamic"),
    (["trial", "--scenario_text", "{motion: ideal}", "--meshcat"],
     "--meshcat needs motion: dynamic: on ideal motion (rendered, ideal motion)"),
    (["trial", "--scenario_text", "{sensor: {fidelity: kinematic}}", "--images", "{tmp}/im"],
     "--images needs rendered images or the plant's dynamics"),
    (["view", "--scenario_text", "{sensor: {fidelity: kinematic}}"],
     "activeeye view needs motion: dynamic"),
    (["trial", "--scenario_text", "{sensor: {fidelity: kinematic}, motion: dynamic}"],
     "motion = 'dynamic' contradicts sensor.fidelity = 'kinematic'"),
    (["trial", "--scenario_text", "{sensor: {renderer: opengl}}"], "sensor.renderer"),
])
def test_a_bad_argument_is_one_line_before_any_work(args, named, tmp_path, a_file):
    def place(text):
        return text.replace("{tmp}", str(tmp_path)).replace("{file}", str(a_file))
    result = run_cli_without_diagrams(*map(place, args))
    assert_one_line(result, place(named))
    # Refused before any Diagram was built: the command ran with Drake's
    # DiagramBuilder replaced by one that stops the process, saying so.
    assert DIAGRAM_BUILT not in result.stderr


def test_an_unreachable_scheduler_is_refused_leaving_nothing(tmp_path):
    out = tmp_path / "campaign"
    result = run_cli_without_diagrams("campaign", "--out", str(out), "--scheduler",
                                      "tcp://127.0.0.1:1", "--scenario_text", PROJECTED_CELL % 1)
    assert_one_line(result, "--scheduler tcp://127.0.0.1:1")
    assert DIAGRAM_BUILT not in result.stderr
    assert not out.exists()


def test_the_wait_for_a_scheduler_is_bounded(monkeypatch):
    """The campaign gives Dask's Client a deadline (SCHEDULER_TIMEOUT_S), and
    a Client that gives up within it is one line naming the scheduler."""
    distributed = pytest.importorskip("distributed")
    from activeeye_drake.campaigns import dask_cluster
    from activeeye_drake.scenario import ScenarioError
    asked = []

    def client(address, timeout=None):
        asked.append(timeout)
        raise OSError(f"Timed out trying to connect to {address} after {timeout}")

    monkeypatch.setattr(distributed, "Client", client)
    with pytest.raises(ScenarioError, match=r"--scheduler tcp://10.0.0.1:8786: no Dask "
                                            r"scheduler answered in 5 s"):
        dask_cluster.connect("tcp://10.0.0.1:8786")
    assert asked == [f"{dask_cluster.SCHEDULER_TIMEOUT_S}s"] and dask_cluster.SCHEDULER_TIMEOUT_S == 5


def test_a_corrupt_results_line_says_which_and_what_to_do(tmp_path):
    first, _ = run_cli("campaign", "--out", str(tmp_path), "--workers", "1",
                       "--scenario_text", PROJECTED_CELL % 1, timeout=300)
    assert first.returncode == 0, first.stderr
    results = tmp_path / RESULTS_FILE
    results.write_text("garbage\n" + results.read_text())
    result, _ = run_cli("campaign", "--out", str(tmp_path), "--workers", "1",
                        "--scenario_text", PROJECTED_CELL % 2)
    assert_one_line(result, "line 1 is not a JSON record; delete that line")


@pytest.mark.parametrize("stop", ["ctrl_c", "kill"])
def test_ctrl_c_or_kill_stops_a_campaign_in_one_line_keeping_its_trials(tmp_path, stop):
    command = [*CLI, "campaign", "--out", str(tmp_path), "--workers", "2",
               "--scenario_text", PROJECTED_CELL % 8]
    # A session of its own: Ctrl-C reaches the whole process group, workers too.
    # SIGINT as a terminal leaves it: a shell that runs this in the background
    # without job control has it ignored, and the interpreter keeps it so.
    process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                               text=True, start_new_session=True,
                               preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    results = tmp_path / RESULTS_FILE
    deadline = time.time() + 300
    while time.time() < deadline and not (results.exists() and results.read_text().count("\n")):
        time.sleep(0.1)
    if stop == "ctrl_c":
        os.killpg(process.pid, signal.SIGINT)     # the terminal's whole group
    else:
        process.terminate()                       # SIGTERM to the command alone
    _, stderr = process.communicate(timeout=60)
    assert process.returncode == 130, stderr
    assert "Traceback" not in stderr and "KeyboardInterrupt" not in stderr
    lines = [line for line in stderr.splitlines() if line.startswith("activeeye:")]
    done = len(results.read_text().splitlines())
    assert lines == [f"activeeye: interrupted after {done} of 8 trials; the same command resumes"]
    # No worker left running: the process group empties.
    for _ in range(100):
        try:
            os.killpg(process.pid, 0)
        except ProcessLookupError:
            break
        time.sleep(0.1)
    else:
        pytest.fail("a worker of the interrupted campaign is still running")
    # The same command resumes: every trial once.
    finished = subprocess.run(command, capture_output=True, text=True, timeout=600)
    assert finished.returncode == 0, finished.stderr
    seeds = sorted(json.loads(line)["seed"] for line in results.read_text().splitlines())
    assert seeds == list(range(8))


@pytest.mark.parametrize("name, named", [
    (RESULTS_FILE, "trials.jsonl is a directory, not a campaign's results file"),
    ("campaign.lock", "campaign.lock is a directory, not a campaign's lock file"),
])
def test_a_directory_where_a_campaign_keeps_a_file_is_one_line(tmp_path, name, named):
    (tmp_path / "c" / name).mkdir(parents=True)
    result = run_cli_without_diagrams("campaign", "--out", str(tmp_path / "c"),
                                      "--scenario_text", PROJECTED_CELL % 1)
    assert_one_line(result, named)
    assert DIAGRAM_BUILT not in result.stderr
    assert sorted(p.name for p in (tmp_path / "c").iterdir()) == [name]

"""A campaign directory under real use: one writer at a time, one record a
trial, workers that end with their driver, every cell checked before work."""

import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from activeeye_drake.campaigns.results import RESULTS_FILE, read_results
from activeeye_drake.campaigns.campaign import run_campaign
from activeeye_drake.campaigns.campaign_lock import LOCK_FILE, CampaignLock
from activeeye_drake.campaigns.provenance import MANIFEST_FILE
from activeeye_drake.scenario import ScenarioError, load_scenario

CLI = [sys.executable, "-m", "activeeye_drake.cli"]
PROJECTED_CELL = ("{sensor: {fidelity: projected}, "
                  "campaign: {heads: [static], focal_lengths_mm: [25.0], trials_per_cell: %d}}")
KINEMATIC_CELL = PROJECTED_CELL.replace("projected", "kinematic")


def campaign_command(out: Path, cell: str = KINEMATIC_CELL % 2, workers: int = 1) -> list[str]:
    return [*CLI, "campaign", "--out", str(out), "--workers", str(workers),
            "--scenario_text", cell]


def error_lines(stderr: str) -> list[str]:
    return [line for line in stderr.splitlines() if line.startswith("activeeye:")]


def keys(path: Path) -> list[tuple]:
    return [tuple(json.loads(line)["campaign_key"]) for line in path.read_text().splitlines()]


def test_a_second_writer_is_refused_naming_the_first_and_writes_nothing(tmp_path):
    lock = CampaignLock(tmp_path).acquire()
    try:
        before = sorted(p.name for p in tmp_path.iterdir())
        result = subprocess.run(campaign_command(tmp_path), capture_output=True, text=True,
                                timeout=120)
        assert result.returncode == 2, result.stderr
        lines = error_lines(result.stderr)
        assert len(lines) == 1 and f"pid {os.getpid()} on {socket.gethostname()}" in lines[0]
        assert "started 20" in lines[0] and "Traceback" not in result.stderr
        assert sorted(p.name for p in tmp_path.iterdir()) == before == [LOCK_FILE]
    finally:
        lock.release()


def test_a_second_writer_is_refused_on_a_dask_scheduler_too(tmp_path):
    distributed = pytest.importorskip("distributed")
    scenario = load_scenario(scenario_text=KINEMATIC_CELL % 1)
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                                  dashboard_address=None) as cluster:
        with CampaignLock(tmp_path):
            with pytest.raises(ScenarioError, match=f"pid {os.getpid()}"):
                run_campaign(scenario, tmp_path, scheduler=cluster.scheduler_address,
                             progress=False)
    assert not (tmp_path / RESULTS_FILE).exists()


def test_two_campaigns_started_together_write_each_trial_once(tmp_path):
    both = [subprocess.Popen(campaign_command(tmp_path), stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, text=True) for _ in range(2)]
    outcomes = [(p.wait(timeout=600), p.stderr.read()) for p in both]
    codes = sorted(code for code, _ in outcomes)
    assert codes == [0, 2], outcomes
    refused = next(err for code, err in outcomes if code == 2)
    assert "is being written by another campaign" in error_lines(refused)[0]
    assert sorted(keys(tmp_path / RESULTS_FILE)) == sorted(set(keys(tmp_path / RESULTS_FILE)))
    assert len(keys(tmp_path / RESULTS_FILE)) == 2


def test_a_stale_lock_is_taken_over_and_said(tmp_path):
    # A lock file left by a process that is gone: its pid names no process
    # (a child that has exited and been reaped), and no flock is held.
    gone = subprocess.Popen([sys.executable, "-c", "pass"])
    gone.wait()
    (tmp_path / LOCK_FILE).write_text(json.dumps(dict(
        pid=gone.pid, host=socket.gethostname(), started="2026-01-01T00:00:00+00:00")))
    result = subprocess.run(campaign_command(tmp_path, KINEMATIC_CELL % 1), capture_output=True,
                            text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    said = error_lines(result.stderr)
    assert len(said) == 1 and f"from pid {gone.pid}" in said[0] and "gone" in said[0]
    assert len(keys(tmp_path / RESULTS_FILE)) == 1
    assert (tmp_path / LOCK_FILE).read_text() == ""          # released on exit


def test_a_line_written_twice_is_refused_by_report_naming_both_lines(tmp_path):
    run_campaign(load_scenario(scenario_text=KINEMATIC_CELL % 2), tmp_path, workers=1,
                 progress=False)
    results = tmp_path / RESULTS_FILE
    lines = results.read_text().splitlines()
    results.write_text("\n".join([*lines, lines[0]]) + "\n")
    result = subprocess.run([*CLI, "report", str(tmp_path), "--out", str(tmp_path.parent / "r")],
                            capture_output=True, text=True, timeout=120)
    assert result.returncode == 2
    [line] = error_lines(result.stderr)
    seed = json.loads(lines[0])["seed"]
    assert "lines 1 and 3" in line and f"seed {seed}" in line and "head static" in line
    assert not (tmp_path.parent / "r").exists()


def test_a_crashed_trial_is_retried_and_its_record_replaced(tmp_path):
    scenario = load_scenario(scenario_text=KINEMATIC_CELL % 2)
    run_campaign(scenario, tmp_path, workers=1, progress=False)
    results = tmp_path / RESULTS_FILE
    records = [json.loads(line) for line in results.read_text().splitlines()]
    # Seed 1's trial as a crash would have left it.
    crashed = dict(records[1], status="crashed", converged=False, reason="crashed (boom)",
                   traceback="Traceback: boom")
    results.write_text("".join(json.dumps(r) + "\n" for r in (records[0], crashed)))
    again = run_campaign(scenario, tmp_path, workers=1, progress=False)
    after = read_results(results)
    assert len(again) == len(after) == 2
    assert sorted(keys(results)) == sorted(tuple(r["campaign_key"]) for r in records)
    assert all(r["status"] == "finished" for r in after)
    assert after[0] == records[0]                  # the finished trial untouched
    assert after[1]["error_mm"] == records[1]["error_mm"]      # the same trial, run again
    run_log = json.loads((tmp_path / MANIFEST_FILE).read_text())["runs"][-1]
    assert run_log["retried"] == [dict(campaign_key=records[1]["campaign_key"],
                                       reason="crashed (boom)", traceback="Traceback: boom",
                                       source_revision=records[1]["source_revision"])]


def _children(pid: int) -> list[int]:
    """The pids whose parent is ``pid`` (from /proc)."""
    found = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                stat = (entry / "stat").read_text()
            except OSError:
                continue
            # pid (comm) state ppid ...: comm may hold spaces, so split after ')'.
            if int(stat.rsplit(")", 1)[1].split()[1]) == pid:
                found.append(int(entry.name))
    return found


def _alive(pid: int) -> bool:
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return False
    return stat.rsplit(")", 1)[1].split()[0] != "Z"


@pytest.mark.skipif(not Path("/proc").is_dir(), reason="reads process parents from /proc")
def test_workers_exit_within_10_s_of_their_driver_killed_outright(tmp_path):
    command = campaign_command(tmp_path, PROJECTED_CELL % 8, workers=2)
    driver = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    results = tmp_path / RESULTS_FILE
    deadline = time.time() + 300
    while time.time() < deadline and not (results.exists() and results.read_text().count("\n")):
        time.sleep(0.1)
    helpers = _children(driver.pid)
    # Two workers and multiprocessing's resource tracker, all busy or waiting.
    assert len(helpers) >= 3, helpers
    driver.send_signal(signal.SIGKILL)
    driver.wait()
    killed = time.time()
    while time.time() < killed + 10 and any(map(_alive, helpers)):
        time.sleep(0.1)
    assert not [pid for pid in helpers if _alive(pid)]
    # The rerun resumes: every trial once.
    finished = subprocess.run(command, capture_output=True, text=True, timeout=600)
    assert finished.returncode == 0, finished.stderr
    assert sorted(json.loads(line)["seed"] for line in results.read_text().splitlines()) \
        == list(range(8))


def _marked(marker: str) -> list[int]:
    """The live pids whose environment holds ``marker`` (a process and all
    it started, Xvfb included, inherit it)."""
    found = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit() and int(entry.name) != os.getpid():
            try:
                environment = (entry / "environ").read_bytes()
            except OSError:
                continue
            if marker.encode() in environment.split(b"\0") and _alive(int(entry.name)):
                found.append(int(entry.name))
    return found


def _kill_at(command: list[str], after_s: float, marker: str) -> list[int]:
    """Kills a campaign's driver outright ``after_s`` after it starts; the
    processes it left that are still alive 15 s later."""
    environment = dict(os.environ, ACTIVEEYE_TEST_MARK=marker)
    driver = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                              env=environment)
    time.sleep(after_s)
    driver.send_signal(signal.SIGKILL)
    driver.wait()
    deadline = time.time() + 15
    while time.time() < deadline and _marked(f"ACTIVEEYE_TEST_MARK={marker}"):
        time.sleep(0.2)
    return _marked(f"ACTIVEEYE_TEST_MARK={marker}")


@pytest.mark.skipif(not Path("/proc").is_dir(), reason="reads process environments from /proc")
@pytest.mark.parametrize("after_s", [0.4, 0.8, 1.6, 2.6])
def test_nothing_outlives_a_driver_killed_while_its_workers_start(tmp_path, after_s):
    # Killed while its workers import, run their initializer or take their
    # first trial: they (and the resource tracker) end within seconds, not
    # after running their queues.
    left = _kill_at(campaign_command(tmp_path, PROJECTED_CELL % 8, workers=2), after_s,
                    f"start-{after_s}-{os.getpid()}")
    assert left == []


GL_CELL = ("{sensor: {renderer: gl}, motion: ideal, "
           "campaign: {heads: [static], focal_lengths_mm: [25.0], trials_per_cell: 4}}")


@pytest.mark.skipif(not Path("/proc").is_dir() or shutil.which("Xvfb") is None,
                    reason="needs /proc and Xvfb")
@pytest.mark.parametrize("after_s", [3.0, 6.0])
def test_nothing_outlives_a_driver_killed_while_gl_workers_start_xvfb_included(tmp_path,
                                                                                after_s):
    left = _kill_at(campaign_command(tmp_path, GL_CELL, workers=2), after_s,
                    f"gl-{after_s}-{os.getpid()}")
    assert left == []


def test_every_cell_is_checked_before_the_first_trial(tmp_path):
    out = tmp_path / "sweep"
    sweep = ("{sensor: {fidelity: kinematic}, campaign: {heads: [static, fixating], "
             "focal_lengths_mm: [25.0, 45.0], trials_per_cell: 2, "
             "sweep: {parameter: servo.gain, values: [0.5, 2.0]}}}")
    started = time.perf_counter()
    result = subprocess.run([*CLI, "campaign", "--out", str(out), "--scenario_text", sweep],
                            capture_output=True, text=True, timeout=120)
    assert result.returncode == 2, result.stderr
    [line] = error_lines(result.stderr)
    assert "head static, 25 mm, servo.gain = 2" in line and "(0, 1]" in line, line
    assert not out.exists()
    assert time.perf_counter() - started < 60


@pytest.fixture(scope="module")
def two_campaigns(tmp_path_factory):
    """A directory of two small kinematic campaigns (a collection)."""
    root = tmp_path_factory.mktemp("collection")
    for name in ("a", "b"):
        run_campaign(load_scenario(scenario_text=KINEMATIC_CELL % 2), root / name, workers=1,
                     progress=False)
    return root


def _copy_campaigns(source: Path, to: Path) -> Path:
    import shutil
    shutil.copytree(source, to)
    return to


def test_a_report_that_fails_leaves_nothing(two_campaigns, tmp_path):
    campaigns = _copy_campaigns(two_campaigns, tmp_path / "campaigns")
    damaged = campaigns / "b" / RESULTS_FILE
    lines = damaged.read_text().splitlines()
    damaged.write_text("\n".join([lines[0], "not a record", *lines[1:]]) + "\n")
    out = tmp_path / "pages"
    result = subprocess.run([*CLI, "report", str(campaigns), "--out", str(out)],
                            capture_output=True, text=True, timeout=300)
    assert result.returncode == 2
    [line] = error_lines(result.stderr)
    assert "line 2 is not a JSON record" in line
    # Campaign a's page was made before b's failed: none of it is left.
    assert not out.exists() and sorted(p.name for p in tmp_path.iterdir()) == ["campaigns"]
    # Whole, the same command writes both pages and the index.
    damaged.write_text("\n".join(lines) + "\n")
    result = subprocess.run([*CLI, "report", str(campaigns), "--out", str(out)],
                            capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    assert {p.relative_to(out).as_posix() for p in out.rglob("report.md")} \
        == {"report.md", "a/report.md", "b/report.md"}


def test_a_report_inside_a_campaign_directory_is_refused(two_campaigns, tmp_path):
    campaign = _copy_campaigns(two_campaigns / "a", tmp_path / "a")
    before = sorted(p.name for p in campaign.iterdir())
    for out in (campaign / "report", campaign / "deep" / "report", campaign):
        result = subprocess.run([*CLI, "report", str(campaign), "--out", str(out)],
                                capture_output=True, text=True, timeout=120)
        assert result.returncode == 2
        [line] = error_lines(result.stderr)
        assert f"inside the campaign directory {campaign}" in line
    assert sorted(p.name for p in campaign.iterdir()) == before


def test_a_partial_last_line_is_reported_not_dropped_silently(two_campaigns, tmp_path):
    campaign = _copy_campaigns(two_campaigns / "a", tmp_path / "a")
    with (campaign / RESULTS_FILE).open("a") as f:
        f.write('{"seed": 2, "campaign_key": ["uncalibrated", "Bro')
    result = subprocess.run([*CLI, "report", str(campaign), "--out", str(tmp_path / "page")],
                            capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    assert error_lines(result.stderr) == [
        f"activeeye: {campaign / RESULTS_FILE}: 1 partial line at the end ignored: a run was "
        "killed while writing; rerunning the campaign completes it"]
    assert ", 2 trials" in (tmp_path / "page" / "report.md").read_text()


# A plugin that makes one trial's worker die of a segfault, once.
_SEGFAULT_PLUGIN = '''
import os, signal
from pathlib import Path
import activeeye_drake.trial as trial_module

_draw_setup = trial_module.draw_setup
MARK = Path(__file__).with_suffix(".fired")


def draw_setup(trial, seed):
    if seed == 1 and not MARK.exists():
        MARK.write_text("")
        os.kill(os.getpid(), signal.SIGSEGV)
    return _draw_setup(trial, seed)


trial_module.draw_setup = draw_setup
'''


def test_a_worker_that_dies_under_a_trial_is_replaced_and_the_campaign_goes_on(tmp_path):
    plugin = tmp_path / "segfault_once.py"
    plugin.write_text(_SEGFAULT_PLUGIN)
    out = tmp_path / "c"
    command = [*campaign_command(out, KINEMATIC_CELL % 6, workers=2), "--plugin", str(plugin)]
    result = subprocess.run(command, capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, result.stderr
    records = read_results(out / RESULTS_FILE)
    assert sorted(r["seed"] for r in records) == list(range(6))
    crashed = [r for r in records if r.get("status") == "crashed"]
    assert [r["seed"] for r in crashed] == [1]
    assert "the worker process died while running it (killed by SIGSEGV)" in crashed[0]["reason"]
    assert sum(r["converged"] for r in records) == 5
    # The rerun runs the crashed trial again (the plugin lets it live now).
    again = subprocess.run(command, capture_output=True, text=True, timeout=600)
    assert again.returncode == 0, again.stderr
    records = read_results(out / RESULTS_FILE)
    assert sorted(r["seed"] for r in records) == list(range(6))
    assert all(r["converged"] for r in records)


_PID_PLUGIN = '''
import os
from pathlib import Path

with Path(__file__).with_suffix(".pids").open("a") as f:
    f.write(f"{os.getpid()}\\n")
'''


def test_a_worker_process_is_replaced_after_its_share_of_trials(tmp_path):
    from activeeye_drake.campaigns.campaign import (_execute, campaign_scenario_yaml,
                                                    trials_per_process_for)
    from activeeye_drake.campaigns.local_pool import WorkerLimits
    from activeeye_drake.campaigns.grid import campaign_tasks
    plugin = tmp_path / "pids.py"
    plugin.write_text(_PID_PLUGIN)
    scenario = load_scenario(scenario_text=KINEMATIC_CELL % 7)
    tasks = campaign_tasks(scenario)
    records = list(_execute(campaign_scenario_yaml(scenario), tasks, 2, None, (str(plugin),),
                            WorkerLimits(trials_per_process=2)))
    assert sorted(r["seed"] for r in records) == list(range(7))
    assert all(r["status"] == "finished" for r in records)
    # Each process imports the plugin once: 7 trials on 2 workers, 2 a
    # process, take 4 processes (4 + 3 trials a worker: 2 + 2 and 2 + 1).
    pids = plugin.with_suffix(".pids").read_text().split()
    assert len(pids) == len(set(pids)) == 4
    # One worker in a process of its own when it has a share: the driver
    # does not run trials itself.
    plugin.with_suffix(".pids").unlink()
    records = list(_execute(campaign_scenario_yaml(scenario), tasks[:3], 1, None,
                            (str(plugin),), WorkerLimits(trials_per_process=2)))
    pids = plugin.with_suffix(".pids").read_text().split()
    assert len(records) == 3 and len(set(pids)) == 2 and str(os.getpid()) not in pids
    # The GL engine's processes get a share; the others none.
    assert trials_per_process_for(load_scenario(
        scenario_text="{sensor: {renderer: gl}, motion: ideal}")) == 100
    assert trials_per_process_for(load_scenario(scenario_text="{sensor: {renderer: gl, "
                                                "fidelity: projected}}")) is None
    assert trials_per_process_for(load_scenario(scenario_text="{}")) is None

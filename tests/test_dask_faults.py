"""A Dask cluster that fails under a campaign: a scheduler that dies, or one
left with no worker, is one line and a non-zero exit within a bounded time,
every finished trial kept, and the same command resumes."""

import json
import os
import shutil
import signal
import subprocess
import sys
import time

import pytest

distributed = pytest.importorskip("distributed")

from activeeye_drake.campaigns import dask_cluster  # noqa: E402
from activeeye_drake.campaigns.campaign import run_campaign  # noqa: E402
from activeeye_drake.campaigns.dask_cluster import ClusterFailed  # noqa: E402
from activeeye_drake.campaigns.results import RESULTS_FILE, read_results  # noqa: E402
from activeeye_drake.scenario import load_scenario  # noqa: E402

CELL = ("{sensor: {fidelity: %s}, "
        "campaign: {heads: [static], focal_lengths_mm: [25.0], trials_per_cell: %d}}")


def test_a_cluster_with_no_worker_is_given_up_on_within_its_patience(tmp_path, monkeypatch):
    monkeypatch.setattr(dask_cluster, "CLUSTER_PATIENCE_S", 3.0)
    with distributed.LocalCluster(n_workers=0, processes=False,
                                  dashboard_address=None) as cluster:
        start = time.monotonic()
        with pytest.raises(ClusterFailed, match=r"stopped running trials \(no worker for 3 s\) "
                                                r"after 0 of this run's 2"):
            run_campaign(load_scenario(scenario_text=CELL % ("kinematic", 2)), tmp_path,
                         scheduler=cluster.scheduler_address, progress=False)
        assert time.monotonic() - start < 30


def _free_port() -> int:
    import socket
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.mark.skipif(shutil.which("dask") is None and not os.path.exists(
    os.path.join(os.path.dirname(sys.executable), "dask")), reason="needs the dask command")
def test_a_scheduler_that_dies_mid_campaign_is_one_line_and_the_rerun_resumes(tmp_path):
    dask = os.path.join(os.path.dirname(sys.executable), "dask")
    address = f"tcp://127.0.0.1:{_free_port()}"
    out = tmp_path / "c"
    quiet = dict(stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    scheduler = subprocess.Popen([dask, "scheduler", "--port", address.rsplit(":", 1)[1],
                                  "--no-dashboard"], **quiet)
    worker = None
    try:
        time.sleep(3)
        worker = subprocess.Popen([dask, "worker", address, "--nworkers", "1", "--nthreads",
                                   "1", "--no-dashboard"], **quiet)
        command = [sys.executable, "-m", "activeeye_drake.cli", "campaign", "--out", str(out),
                   "--scheduler", address, "--scenario_text", CELL % ("projected", 20)]
        driver = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                  text=True)
        results = out / RESULTS_FILE
        deadline = time.time() + 240
        while time.time() < deadline and not (results.exists()
                                               and results.read_text().count("\n") >= 2):
            time.sleep(0.2)
        scheduler.send_signal(signal.SIGKILL)
        _, stderr = driver.communicate(timeout=120)
        assert driver.returncode == 1
        said = [line for line in stderr.replace("\r", "\n").splitlines()
                if line.strip() and not line.startswith("trials")]
        assert len(said) == 1, said
        assert said[0].startswith(f"activeeye: error: the Dask cluster at {address} stopped "
                                  "running trials (")
        kept = read_results(results)
        assert 2 <= len(kept) < 20
        assert all(json.loads(line) for line in results.read_text().splitlines())
    finally:
        for process in (scheduler, worker):
            if process is not None and process.poll() is None:
                process.kill()
                process.wait()
    # The same command, on a pool now (no scheduler), finishes it.
    rest = run_campaign(load_scenario(scenario_text=CELL % ("projected", 20)), out, workers=1,
                        progress=False)
    assert sorted(r["seed"] for r in rest) == list(range(20))

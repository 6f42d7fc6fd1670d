"""The same campaign trials on 1 and 2 local worker processes and on a Dask
LocalCluster with 2 workers: wall time of each and the speed-ups.

The trials are the first seeds of the paper's grid (static and fixating head,
25 and 45 mm), each run into a fresh results directory. Every worker renders
on its share of the cores (one render thread each with 2 workers on 2 cores);
the single worker is run twice, with one render thread (a 2-worker campaign's
worker, alone) and with one per core (what it gets on its own).

    python analysis/benchmarks/campaign_scaling.py [--trials 40] [--fidelity rendered]
"""

import argparse
import os
import subprocess
import sys
import tempfile
import time


def run(trials_per_cell: int, fidelity: str, workers: int, dask: bool,
        render_threads: int) -> float:
    """Wall time of one campaign run in a fresh process (so that the render
    thread count is read afresh), s."""
    code = f"""
import os, sys, time
from pathlib import Path
from activeeye_drake.campaigns.campaign import run_campaign
from activeeye_drake.rig.resources import scenario_path
from activeeye_drake.scenario import load_scenario
scenario = load_scenario(scenario_path("paper_experiment.yaml"),
    "{{sensor: {{fidelity: {fidelity}}}, campaign: {{focal_lengths_mm: [25.0, 45.0]}}}}")
out = Path(sys.argv[1])
start = time.perf_counter()
if {dask}:
    from distributed import LocalCluster
    with LocalCluster(n_workers={workers}, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster:
        records = run_campaign(scenario, out, trials={trials_per_cell}, scheduler=cluster,
                               progress=False)
else:
    records = run_campaign(scenario, out, trials={trials_per_cell}, workers={workers},
                           progress=False)
wall = time.perf_counter() - start
assert all(r.get("status") == "finished" for r in records), records
print(len(records), sum(r["converged"] for r in records), wall)
"""
    env = dict(os.environ, LP_NUM_THREADS=str(render_threads))
    with tempfile.TemporaryDirectory() as out:
        result = subprocess.run([sys.executable, "-c", code, out], env=env, text=True,
                                capture_output=True, check=True)
    n, converged, wall = result.stdout.split()[-3:]
    print(f"  {n} trials, {converged} converged", end="")
    return float(wall)


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--trials", type=int, default=40, help="in all (a multiple of 4)")
    parser.add_argument("--fidelity", default="rendered")
    args = parser.parse_args()
    per_cell = args.trials // 4
    cores = os.cpu_count() or 1
    print(f"{4 * per_cell} trials (static and fixating x 25 and 45 mm x {per_cell} seeds), "
          f"{args.fidelity}, {cores} cores")
    runs = [("1 worker, 1 render thread", 1, False, 1),
            (f"1 worker, {cores} render threads", 1, False, cores),
            ("2 worker processes", 2, False, max(1, cores // 2)),
            ("Dask LocalCluster, 2 workers", 2, True, max(1, cores // 2))]
    walls = {}
    for name, workers, dask, threads in runs:
        start = time.perf_counter()
        walls[name] = run(per_cell, args.fidelity, workers, dask, threads)
        print(f": {name}: {walls[name]:.1f} s in the campaign "
              f"({time.perf_counter() - start:.1f} s with start-up)")
    base = walls[runs[0][0]]
    for name in walls:
        print(f"  speed-up of {name} over 1 worker with 1 render thread: "
              f"{base / walls[name]:.2f}x; over 1 worker with {cores} render threads: "
              f"{walls[runs[1][0]] / walls[name]:.2f}x")


if __name__ == "__main__":
    main()

"""Seeds 0-9 at each final focal length, static and fixating head: how many
converge, and each axis's error against the one-pixel bound.

    python benchmarks/servo_sweep.py [--seeds 10] [--out results.jsonl]
"""

import argparse
import json
import time

import numpy as np

from activeeye_drake.paper import one_pixel_error_mm
from activeeye_drake.scenario import load_scenario
from activeeye_drake.trial import build_trial, run_trial


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--out", default=None)
    parser.add_argument("--focals", default="25,35,45")
    parser.add_argument("--heads", default="static,fixating")
    parser.add_argument("--scenario_text", default="{}", help="YAML applied to every trial")
    args = parser.parse_args()
    records = []
    start = time.perf_counter()
    heads = args.heads.split(",")
    for fixate in [h == "fixating" for h in heads]:
        for focal in [float(f) for f in args.focals.split(",")]:
            scenario = load_scenario(scenario_text=args.scenario_text)
            scenario.servo.final_focal_length_mm = focal
            scenario.servo.fixate = fixate
            trial = build_trial(scenario)
            cell = [run_trial(trial, seed) for seed in range(args.seeds)]
            records += cell
            ok = [r for r in cell if r["converged"]]
            bound = one_pixel_error_mm(focal)
            e = np.array([r["error_mm"] for r in ok]) if ok else np.zeros((0, 3))
            inside = int(np.sum(np.all(np.abs(e) <= bound, axis=1)))
            k_err = [abs(m / t - 1) for r in ok for m, t in zip(r["k_measured"], r["k_true"])]
            signed = e.mean(axis=0) if len(e) else np.full(3, np.nan)
            print(f"{'fixating' if fixate else 'static  '} {focal:g} mm: {len(ok)}/{len(cell)} "
                  f"converged, {inside} inside the one-pixel bound "
                  f"({bound[0]:.2f}/{bound[1]:.2f}/{bound[2]:.2f} mm X/Y/Z); "
                  f"max |error| X {np.abs(e[:, 0]).max() if len(e) else np.nan:.3f} "
                  f"Y {np.abs(e[:, 1]).max() if len(e) else np.nan:.3f} "
                  f"Z {np.abs(e[:, 2]).max() if len(e) else np.nan:.3f} mm; "
                  f"RMS X {np.sqrt(np.mean(e[:, 0] ** 2)) if len(e) else np.nan:.3f} "
                  f"Y {np.sqrt(np.mean(e[:, 1] ** 2)) if len(e) else np.nan:.3f} "
                  f"Z {np.sqrt(np.mean(e[:, 2] ** 2)) if len(e) else np.nan:.3f} mm; "
                  f"mean X {signed[0]:+.3f} Y {signed[1]:+.3f} Z {signed[2]:+.3f} mm; "
                  f"max |k/k_true - 1| {max(k_err) if k_err else 0:.4f}; "
                  f"failures {[r['reason'] for r in cell if not r['converged']]}", flush=True)
    wall = time.perf_counter() - start
    print(f"{len(records)} trials in {wall:.0f} s ({len(records) / wall * 60:.1f} per minute)")
    if args.out:
        with open(args.out, "w") as f:
            for r in records:
                f.write(json.dumps(r) + "\n")


if __name__ == "__main__":
    main()

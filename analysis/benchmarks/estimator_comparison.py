"""Paired differences between Jacobian estimators on the same seeds.

For each cell (head, focal) of an estimator-comparison campaign, compares
every estimator with the first one trial by trial (the same seed: the same
target, start and head imperfections): the difference of the depth (X) RMS
error with a 95 % bootstrap interval over seeds, the share of seeds where the
other's final Jacobian error is lower, and the mean looks of each.

    python analysis/benchmarks/estimator_comparison.py runs/estimators [--resamples 2000]
"""

import argparse
import json
from pathlib import Path

import numpy as np

from activeeye_drake.analysis.statistics import record_estimator


def rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(x))))


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("results", type=Path)
    parser.add_argument("--resamples", type=int, default=2000)
    args = parser.parse_args()
    records = [json.loads(line) for line in (args.results / "trials.jsonl").read_text()
               .splitlines() if line.strip()]
    records = [r for r in records if r.get("method", "uncalibrated") == "uncalibrated"]
    estimators = list(dict.fromkeys(record_estimator(r) for r in records))
    name = {e: e.split("(")[0] for e in estimators}
    by = {}
    for r in records:
        by.setdefault((record_estimator(r), r["head"], float(r["focal_mm"])), {})[r["seed"]] = r
    cells = sorted({(h, f) for _, h, f in by}, key=lambda c: (c[0], c[1]))
    rng = np.random.default_rng(0)
    first = estimators[0]
    print(f"every estimator against {name[first]}, converged on both, same seeds")
    print("| head | focal | estimator | X RMS, first - this (mm) [95 % CI] | "
          "this J error lower (% of seeds) | looks, first / this |")
    print("|---|---|---|---|---|---|")
    for head, focal in cells:
        a = by.get((first, head, focal), {})
        for other in estimators[1:]:
            b = by.get((other, head, focal), {})
            seeds = sorted(s for s in set(a) & set(b) if a[s]["converged"] and b[s]["converged"])
            if not seeds:
                continue
            xa = np.array([a[s]["error_mm"][0] for s in seeds])
            xb = np.array([b[s]["error_mm"][0] for s in seeds])
            picks = rng.integers(0, len(seeds), (args.resamples, len(seeds)))
            diffs = [rms(xa[i]) - rms(xb[i]) for i in picks]
            lo, hi = np.percentile(diffs, [2.5, 97.5])
            lower = np.mean([b[s]["jacobian_error"] < a[s]["jacobian_error"] for s in seeds])
            looks = (np.mean([a[s]["looks"] for s in seeds]),
                     np.mean([b[s]["looks"] for s in seeds]))
            print(f"| {head} | {focal:g} mm | {name[other]} | {rms(xa) - rms(xb):+.3f} "
                  f"[{lo:+.3f}, {hi:+.3f}] | {100 * lower:.0f} | {looks[0]:.1f} / {looks[1]:.1f} |")


if __name__ == "__main__":
    main()

"""Two campaigns of the same grid side by side, cell by cell: convergence and
RMS error per axis, the change, the campaigns' wall times per trial; e.g.
the rendered and the projected fidelity level on the same seeds, or a
campaign before and after a change.

    python analysis/benchmarks/campaign_comparison.py RUN_A RUN_B [--names rendered,projected]

Prints a Markdown table.
"""

import argparse
from pathlib import Path

import numpy as np

from activeeye_drake.referee.paper import one_pixel_error_mm
from activeeye_drake.analysis.report import load_campaign
from activeeye_drake.analysis.statistics import campaign_statistics


def _rms(cell) -> str:
    return " / ".join(f"{v:.3f}" for v in cell.rms_mm)


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("a", type=Path)
    parser.add_argument("b", type=Path)
    parser.add_argument("--names", default="A,B")
    args = parser.parse_args()
    name_a, name_b = args.names.split(",")
    runs = [load_campaign(args.a), load_campaign(args.b)]
    cells = [{(c.head, c.focal_mm): c for c in campaign_statistics(r)} for r in runs]
    print(f"| cell | converged {name_a} / {name_b} | RMS X / Y / Z, {name_a} (mm) | "
          f"RMS X / Y / Z, {name_b} (mm) | {name_b} − {name_a} (mm) | all inside the "
          f"bound {name_a} / {name_b} |")
    print("|---|---|---|---|---|---|")
    for key in sorted(set(cells[0]) & set(cells[1])):
        a, b = cells[0][key], cells[1][key]
        bound = one_pixel_error_mm(key[1])
        inside = []
        for records in runs:
            ok = [r for r in records if r.get("converged") and r.get("head") == key[0]
                  and abs(r["focal_mm"] - key[1]) < 1e-9]
            inside.append(sum(bool(np.all(np.abs(r["error_mm"]) <= bound)) for r in ok))
        diff = " / ".join(f"{v:+.3f}" for v in b.rms_mm - a.rms_mm)
        print(f"| {key[0]}, {key[1]:g} mm | {a.converged}/{a.trials} / {b.converged}/{b.trials}"
              f" | {_rms(a)} | {_rms(b)} | {diff} | {inside[0]} / {inside[1]} |")
    for name, records in zip((name_a, name_b), runs):
        walls = [r["wall_time_s"] for r in records if "wall_time_s" in r]
        failures = [(r["head"], r["focal_mm"], r["seed"], r["reason"]) for r in records
                    if not r.get("converged")]
        print(f"\n{name}: {len(records)} trials, median trial {np.median(walls):.2f} s, "
              f"mean {np.mean(walls):.2f} s (inside a worker); failures: {failures}")


if __name__ == "__main__":
    main()

"""Control laws side by side on a study page: what each law is, in its own
words, what its records show, and their figure."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from activeeye_drake.analysis.formatting import AXIS_NAMES
from activeeye_drake.analysis.pages import scenario_number
from activeeye_drake.analysis.statistics import (AXES, record_method, learns_jacobian,
                                                 method_order, primary_method)
from activeeye_drake.referee.paper import one_pixel_error_mm
from activeeye_drake.scenario import law_of_method, law_variant


def methods_findings(records: list[dict], comparison: dict, manifest: dict | None) -> list[str]:
    lines = ["## What the records show", ""]
    for method, cells in comparison.items():
        converged = sum(c.converged for c in cells)
        trials = sum(c.trials for c in cells)
        outside = [(c.focal_mm, c.outside_bound) for c in cells if c.outside_bound]
        where = ("every converged trial inside the one-pixel bound on every axis" if not outside
                 else "converged trials outside the bound: " + ", ".join(
                     f"{n} of {next(c.converged for c in cells if c.focal_mm == f)} at {f:g} mm"
                     for f, n in outside))
        reasons = sorted({r.get("reason", "").split(" (")[0] for r in records
                          if record_method(r) == method and not r.get("converged")})
        apart = sum(c.final_check_apart for c in cells)
        seen = f"; {apart} seen apart at the final check" if apart else ""
        lines.append(f"- `{method}`: {converged} of {trials} converged"
                     + (f" (failures: {', '.join(reasons)})" if reasons else "")
                     + f"; {where}{seen}.")
    offset = scenario_number(manifest, "servo", "approach_offset_m")
    f0 = scenario_number(manifest, "lens", "initial_focal_length_mm")
    zoomed = [m for m in comparison
              if (variant := law_variant(m)) is not None and variant.calibrated_before_zoom]
    if zoomed and offset and f0:
        lines += ["", f"After a zoom without re-calibration a calibrated method measures the "
                  f"image at the calibration's scale, k = f / {f0:g} mm too small: it stops "
                  f"where the measured approach offset ({1000 * offset:g} mm above the target "
                  "corner) is reached, the true one 1/k of it, and its one-shot final move "
                  "removes the whole offset, so it should end offset x (1 - 1/k) low. "
                  "Predicted against measured vertical (Z) error:", "",
                  "| method | focal | predicted Z (mm) | measured mean Z (mm) | range (mm) |",
                  "|---|---|---|---|---|"]
        for method in zoomed:
            for c in comparison[method]:
                if c.focal_mm <= f0 or not c.converged:
                    continue
                z = [r["error_mm"][2] for r in records if record_method(r) == method
                     and r.get("converged") and float(r["focal_mm"]) == c.focal_mm]
                predicted = -1000 * offset * (1 - f0 / c.focal_mm)
                lines.append(f"| {method} | {c.focal_mm:g} mm | {predicted:+.3f} | "
                             f"{np.mean(z):+.3f} | {min(z):+.3f} to {max(z):+.3f} |")
        learner = primary_method(records)
        for c in (comparison.get(learner, []) if any(map(learns_jacobian, records)) else []):
            if c.focal_mm > f0 and c.converged:
                z = [r["error_mm"][2] for r in records if record_method(r) == learner
                     and r.get("converged") and float(r["focal_mm"]) == c.focal_mm]
                lines.append(f"| {learner} (k measured in the images) | {c.focal_mm:g} mm | "
                             f"0 | {np.mean(z):+.3f} | {min(z):+.3f} to {max(z):+.3f} |")
    return lines + [""]


def method_figure(comparison: dict, path: Path) -> None:
    import matplotlib.pyplot as plt
    methods = list(comparison)
    focals = sorted({c.focal_mm for cells in comparison.values() for c in cells})
    fig, axes = plt.subplots(1, 3, figsize=(13, 4))
    width = 0.8 / len(methods)
    x = np.arange(len(focals))
    for i, axis in enumerate(AXES):
        ax = axes[i]
        for j, method in enumerate(methods):
            values = [next((c.rms_mm[i] for c in comparison[method] if c.focal_mm == f), np.nan)
                      for f in focals]
            ax.bar(x + (j - (len(methods) - 1) / 2) * width, values, width, label=method)
        ax.plot(x, [one_pixel_error_mm(f)[i] for f in focals], "k--", marker="_",
                markersize=20, label="one-pixel error")
        ax.set_xticks(x, [f"{f:g} mm" for f in focals])
        ax.set_title(AXIS_NAMES[axis])
        ax.set_ylabel("RMS error (mm)")
        ax.grid(axis="y", alpha=0.3)
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=min(len(labels), 4), fontsize=8)
    fig.suptitle("Uncalibrated (rsd) versus calibrated control (triangulation, IBVS), "
                 "static head")
    fig.tight_layout(rect=(0, 0.06 * (1 + (len(labels) - 1) // 4), 1, 1))
    fig.savefig(path, dpi=110)
    plt.close(fig)


def laws_described(records: list[dict]) -> str:
    """What each control law of the records is, as the law itself says
    (``ControlLaw.description``), a bullet each, and what its configurations
    mean; a law not registered here (a plugin the report was not given) by
    its method names alone."""
    laws, unknown = [], []
    for method in sorted({record_method(r) for r in records}, key=method_order):
        law = law_of_method(method)
        if law is None:
            unknown.append(f"`{method}`")
        elif law not in laws:
            laws.append(law)
    bullets = [f"- {law.description or law.__name__}" for law in laws]
    bullets += [f"- {name} (a law this report does not know: give its --plugin)"
                for name in unknown]
    notes = list(dict.fromkeys(law.variants_note for law in laws if law.variants_note))
    return "\n".join(bullets) + ("\n\n" + " ".join(notes) if notes else "")

"""The campaign report: the paper's Figs. 3-6, convergence, and a Markdown
summary that says which of the paper's findings this run reproduces."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from activeeye_drake.analysis.statistics import (AXES, CellStatistics, cell_statistics,
                                                 group_statistics, record_estimator,
                                                 record_method)
from activeeye_drake.analysis.workspace import (is_workspace_campaign, workspace_bins,
                                              workspace_markdown, write_workspace_figures)
from activeeye_drake.campaign import RESULTS_FILE, read_results
from activeeye_drake.provenance import scenarios_in
from activeeye_drake.paper import one_pixel_error_mm
from activeeye_drake.scenario import HEADS, ScenarioError

FIGURES = (
    ("fig3_max_positive_error", "max_positive_mm", "Largest positive error (overshoot)", +1),
    ("fig4_max_negative_error", "max_negative_mm", "Largest negative error", -1),
    ("fig5_mean_error", "mean_mm", "Mean error", 0),
    ("fig6_std_error", "std_mm", "Standard deviation of the error", +1),
)
AXIS_NAMES = {"X": "X (depth)", "Y": "Y (lateral)", "Z": "Z (vertical)"}

# What a swept scenario number is, with its unit, for a figure's axis (a key
# not listed gets its name and the unit its suffix says).
PARAMETER_LABELS = {
    "trial.head_turn.turn_deg[0]": "pan turn of one camera behind the method's back, deg",
    "trial.head_turn.turn_deg[1]": "tilt turn of one camera behind the method's back, deg",
    "head.imperfections.focal_mismatch": "right lens focal length error (f_right / f - 1)",
    "perception.latency_frames": "tracker latency, frames (20 ms each)",
    "perception.outlier_fraction": "looks with one corner displaced 5 px, fraction",
    "perception.size_bias_px": "bias on every apparent size, px",
    "sensor.blur_sigma_px": "blur (Gaussian PSF sigma), px",
    "sensor.distortion_k1": "radial distortion k1 (normalised coordinates)",
    "sensor.read_noise_grey": "read noise, grey levels (of 255)",
    "servo.fixation_goal_v_px": "fixation goal: target row above the image centre, px",
    "servo.gain": "servo gain (fraction of the remaining move per step)",
}
UNIT_SUFFIXES = {"_deg": "deg", "_px": "px", "_mm": "mm", "_m": "m", "_s": "s",
                 "_grey": "grey levels", "_rad": "rad"}


def parameter_label(key: str) -> str:
    """A swept scenario key as a figure's axis reads it: what it is and its unit."""
    if key in PARAMETER_LABELS:
        return PARAMETER_LABELS[key]
    name = key.split(".")[-1]
    bare = name.split("[")[0]
    for suffix, unit in UNIT_SUFFIXES.items():
        if bare.endswith(suffix):
            return f"{name.replace(suffix, '').replace('_', ' ')}, {unit} ({key})"
    return key


def load_campaign(results_dir: Path) -> list[dict]:
    path = Path(results_dir) / RESULTS_FILE
    if not path.is_file():
        raise ScenarioError(f"no campaign results at {path}")
    records = read_results(path)
    if not records:
        raise ScenarioError(f"{path} holds no trial records")
    scenarios = scenarios_in(records)
    if len(scenarios) > 1:
        named = ", ".join(f"{'no hash (older records)' if h is None else h}: {n} records"
                          for h, n in scenarios.items())
        raise ScenarioError(f"{path} holds records of {len(scenarios)} scenarios ({named}); "
                            "a report is of one campaign")
    for number, r in enumerate(records, start=1):
        missing = [k for k in ("head", "focal_mm", "converged") if k not in r]
        if missing or (r.get("converged") and "error_mm" not in r):
            raise ScenarioError(f"{path}: record {number} lacks {missing or ['error_mm']}")
    return records


def estimators_in(records: list[dict]) -> list[str]:
    """The Jacobian estimators the uncalibrated trials ran, in campaign order."""
    seen = []
    for r in records:
        if record_method(r) == "uncalibrated" and record_estimator(r) not in seen:
            seen.append(record_estimator(r))
    return seen


def campaign_statistics(records: list[dict], method: str = "uncalibrated",
                        estimator: str | None = None) -> list[CellStatistics]:
    """Per (head, focal) cell of one method; for the uncalibrated method, of
    one estimator (default: the campaign's first)."""
    records = [r for r in records if record_method(r) == method]
    if method == "uncalibrated" and records:
        estimator = estimator if estimator is not None else estimators_in(records)[0]
        records = [r for r in records if record_estimator(r) == estimator]
    focals = sorted({float(r["focal_mm"]) for r in records})
    heads = [h for h in HEADS if any(r["head"] == h for r in records)]
    return [cell_statistics(records, head, focal, one_pixel_error_mm(focal), method)
            for head in heads for focal in focals]


def method_comparison(records: list[dict]) -> dict[str, list[CellStatistics]]:
    """Static-head statistics per method, when the campaign ran more than one."""
    methods = sorted({record_method(r) for r in records},
                     key=lambda m: (m != "uncalibrated", m))
    return {m: [c for c in campaign_statistics(records, m) if c.head == "static"]
            for m in methods}


def write_report(results_dir: Path, out_dir: Path) -> Path:
    """Writes the figures (PNG) and report.md; returns the report's path."""
    import matplotlib
    matplotlib.use("Agg")
    records = load_campaign(results_dir)
    swept = [r for r in records if r.get("sweep_value") is not None]
    if swept and len(swept) == len(records):
        # A sweep only: Figs. 3-6 are of its first value.
        first = swept[0]["sweep_value"]
        records = [r for r in records if r["sweep_value"] == first]
    else:
        records = [r for r in records if r.get("sweep_value") is None]
    cells = campaign_statistics(records)
    if not cells:
        raise ScenarioError(f"{results_dir}: no trials of the uncalibrated method to report")
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    for name, field, title, bound_sign in FIGURES:
        _error_figure(cells, field, title, bound_sign, out_dir / f"{name}.png")
    _convergence_figure(cells, out_dir / "fig_convergence_iterations.png")
    comparison = method_comparison(records)
    if len(comparison) > 1:
        _method_figure(comparison, out_dir / "fig_methods_rms.png")
    estimators = estimator_comparison(records)
    if len(estimators) > 1:
        _estimator_figure(estimators, out_dir / "fig_estimators.png")
    sweeps = sweep_statistics(swept)
    for (parameter, focal), curves in sweeps.items():
        _sweep_figure(parameter, focal, curves, out_dir / sweep_figure_name(parameter, focal))
    text = _markdown(records, cells, comparison, estimators) + _sweep_markdown(sweeps)
    if is_workspace_campaign(records):
        bins = workspace_bins(records)
        write_workspace_figures(bins, out_dir)
        text += workspace_markdown(records, bins)
    report = out_dir / "report.md"
    report.write_text(text)
    return report


def sweep_figure_name(parameter: str, focal_mm: float) -> str:
    safe = "".join(ch if ch.isalnum() else "_" for ch in parameter).strip("_")
    return f"fig_sweep_{safe}_{focal_mm:g}mm.png"


def sweep_statistics(records: list[dict]) -> dict:
    """(parameter, focal) -> {(method, head): [(value, CellStatistics), ...]}
    for the records of a swept campaign (methods as labelled by
    ``record_method``; the uncalibrated one per estimator if several ran)."""
    out: dict = {}
    several = len({record_estimator(r) for r in records
                   if record_method(r) == "uncalibrated"}) > 1
    groups: dict = {}
    for r in records:
        label = record_method(r)
        if several and label == "uncalibrated":
            label = f"uncalibrated {record_estimator(r).split('(')[0]}"
        key = (r["sweep_parameter"], float(r["focal_mm"]), label, r["head"])
        groups.setdefault(key, []).append(r)
    for (parameter, focal, label, head), group in sorted(groups.items()):
        values = sorted({float(r["sweep_value"]) for r in group})
        curve = []
        for value in values:
            at = [x for x in group if float(x["sweep_value"]) == value]
            curve.append((value, group_statistics(at, head, focal, one_pixel_error_mm(focal))))
        out.setdefault((parameter, focal), {})[(label, head)] = curve
    return out


def _sweep_figure(parameter: str, focal: float, curves: dict, path: Path) -> None:
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(3, 3, figsize=(14, 10))
    bound = one_pixel_error_mm(focal)
    for (label, head), curve in curves.items():
        values = [v for v, _ in curve]
        name = f"{label}, {head} head"
        for i, axis in enumerate(AXES):
            axes[0, i].plot(values, [c.rms_mm[i] for _, c in curve], "o-", label=name)
            worst = [max(abs(c.max_positive_mm[i]), abs(c.max_negative_mm[i])) for _, c in curve]
            axes[1, i].plot(values, worst, "o-", label=name)
        axes[2, 0].plot(values, [100 * c.convergence_rate for _, c in curve], "o-", label=name)
    for row, what in ((0, "RMS error"), (1, "worst |error|")):
        for i, axis in enumerate(AXES):
            ax = axes[row, i]
            ax.axhline(bound[i], color="k", linestyle="--",
                       label=f"one-pixel error at {focal:g} mm")
            ax.set_title(f"{what}, {AXIS_NAMES[axis]} (mm)", fontsize=10)
            ax.set_xlabel(parameter_label(parameter))
            ax.grid(alpha=0.3)
    axes[2, 0].set_ylim(0, 105)
    axes[2, 0].set_title("trials converged (%)", fontsize=10)
    axes[2, 0].set_xlabel(parameter_label(parameter))
    axes[2, 0].grid(alpha=0.3)
    handles, labels = axes[0, 0].get_legend_handles_labels()
    axes[2, 1].legend(handles, labels, loc="center", fontsize=9)
    axes[2, 1].axis("off")
    axes[2, 2].axis("off")
    fig.suptitle(f"Sweep of the {parameter_label(parameter).split(',')[0]}, final focal length "
                 f"{focal:g} mm")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def _sweep_markdown(sweeps: dict) -> str:
    if not sweeps:
        return ""
    lines = ["", "## Sweeps", ""]
    for (parameter, focal), curves in sweeps.items():
        lines += [f"### {parameter}, {focal:g} mm", "",
                  f"![sweep]({sweep_figure_name(parameter, focal)})", "",
                  "| method | head | value | converged | RMS X | RMS Y | RMS Z | inside bound "
                  "X / Y / Z |", "|---|---|---|---|---|---|---|---|"]
        for (label, head), curve in curves.items():
            for value, c in curve:
                lines.append(f"| {label} | {head} | {value:g} | {c.converged}/{c.trials} | "
                             f"{_rms_and_inside(c)} |")
        lines.append("")
    return "\n".join(lines) + "\n"


def estimator_comparison(records: list[dict]) -> dict[str, list[CellStatistics]]:
    """Per Jacobian estimator, the uncalibrated method's cells."""
    return {e: campaign_statistics(records, "uncalibrated", e) for e in estimators_in(records)}


def short_names(labels: list[str]) -> dict[str, str]:
    """``Rls(forgetting=0.9, ...)`` -> ``Rls``, unless two labels share a class."""
    classes = [label.split("(")[0] for label in labels]
    return {label: (c if classes.count(c) == 1 else label) for label, c in zip(labels, classes)}


def _estimator_figure(estimators: dict, path: Path) -> None:
    import matplotlib.pyplot as plt
    names = short_names(list(estimators))
    cells = [(c.head, c.focal_mm) for c in next(iter(estimators.values()))]
    panels = [("trials converged (%)", lambda c: 100 * c.convergence_rate),
              ("mean looks", lambda c: c.mean_looks),
              ("final |J - J_true| / |J_true| (median)", lambda c: c.median_jacobian_error)]
    panels += [(f"RMS error {AXIS_NAMES[a]} (mm)", lambda c, i=i: c.rms_mm[i])
               for i, a in enumerate(AXES)]
    fig, axes = plt.subplots(2, 3, figsize=(15, 7.5))
    x = np.arange(len(cells))
    width = 0.8 / len(estimators)
    for ax, (label, value) in zip(axes.ravel(), panels):
        for j, (estimator, stats) in enumerate(estimators.items()):
            by_cell = {(c.head, c.focal_mm): c for c in stats}
            ax.bar(x + (j - (len(estimators) - 1) / 2) * width,
                   [value(by_cell[k]) if k in by_cell else np.nan for k in cells], width,
                   label=names[estimator])
        if label.startswith("RMS"):
            i = [f"RMS error {AXIS_NAMES[a]} (mm)" for a in AXES].index(label)
            ax.plot(x, [one_pixel_error_mm(f)[i] for _, f in cells], "k_", markersize=25,
                    label="one-pixel error")
        ax.set_xticks(x, [f"{h}\n{f:g} mm" for h, f in cells], fontsize=8)
        ax.set_title(label, fontsize=10)
        ax.grid(axis="y", alpha=0.3)
    axes[0, 0].set_ylim(0, 105)
    handles, labels = axes[1, 0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=len(labels), fontsize=9)
    fig.suptitle("Jacobian estimators compared on the same seeds (uncalibrated method)")
    fig.tight_layout(rect=(0, 0.05, 1, 1))
    fig.savefig(path, dpi=100)
    plt.close(fig)


def _method_figure(comparison: dict, path: Path) -> None:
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


def _focals(cells):
    return sorted({c.focal_mm for c in cells})


def _error_figure(cells, field, title, bound_sign, path):
    import matplotlib.pyplot as plt
    focals = _focals(cells)
    heads = [h for h in HEADS if any(c.head == h for c in cells)]
    fig, axes = plt.subplots(1, 3, figsize=(12, 3.8), sharey=False)
    width = 0.8 / max(len(heads), 1)
    x = np.arange(len(focals))
    for i, axis in enumerate(AXES):
        ax = axes[i]
        for j, head in enumerate(heads):
            values = [next(getattr(c, field)[i] for c in cells
                           if c.head == head and c.focal_mm == f) for f in focals]
            ax.bar(x + (j - (len(heads) - 1) / 2) * width, values, width,
                   label=f"{head} head", color=("tab:blue", "tab:orange", "tab:green")[j])
        bound = np.array([one_pixel_error_mm(f)[i] for f in focals])
        for sign in ((+1,) if bound_sign > 0 else (-1,) if bound_sign < 0 else (+1, -1)):
            ax.plot(x, sign * bound, "k--", marker="_", markersize=20,
                    label="one-pixel error" if sign == (bound_sign or 1) else None)
        ax.axhline(0.0, color="grey", linewidth=0.8)
        ax.set_xticks(x, [f"{f:g} mm" for f in focals])
        ax.set_title(AXIS_NAMES[axis])
        ax.set_ylabel("error (mm)")
        ax.grid(axis="y", alpha=0.3)
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=len(labels), fontsize=8)
    fig.suptitle(f"{title} for various final focal lengths")
    fig.tight_layout(rect=(0, 0.07, 1, 1))
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _convergence_figure(cells, path):
    import matplotlib.pyplot as plt
    focals = _focals(cells)
    heads = [h for h in HEADS if any(c.head == h for c in cells)]
    fig, (a, b) = plt.subplots(1, 2, figsize=(10, 3.6))
    x = np.arange(len(focals))
    width = 0.8 / max(len(heads), 1)
    for j, head in enumerate(heads):
        row = [next(c for c in cells if c.head == head and c.focal_mm == f) for f in focals]
        offset = (j - (len(heads) - 1) / 2) * width
        a.bar(x + offset, [100 * c.convergence_rate for c in row], width, label=f"{head} head")
        b.bar(x + offset, [c.mean_iterations for c in row], width, label=f"{head} head")
    for ax, label in ((a, "trials converged (%)"), (b, "mean servo steps")):
        ax.set_xticks(x, [f"{f:g} mm" for f in focals])
        ax.set_ylabel(label)
        ax.grid(axis="y", alpha=0.3)
    a.set_ylim(0, 105)
    handles, labels = a.get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=len(labels), fontsize=8)
    fig.suptitle("Convergence and servo iterations")
    fig.tight_layout(rect=(0, 0.08, 1, 1))
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _fmt(v) -> str:
    return "n/a" if not np.isfinite(v) else f"{v:+.3f}"


def findings(cells: list[CellStatistics]) -> list[tuple[str, str, str]]:
    """(finding of the paper, verdict, evidence) for each of its claims."""
    focals = _focals(cells)
    out = []
    lo, hi = focals[0], focals[-1]
    improved = []
    for head in [h for h in HEADS if any(c.head == h for c in cells)]:
        a = next(c for c in cells if c.head == head and c.focal_mm == lo)
        b = next(c for c in cells if c.head == head and c.focal_mm == hi)
        improved += [(head, axis, a.rms_mm[i], b.rms_mm[i]) for i, axis in enumerate(AXES)]
    # A head with no converged trial at one of the two focal lengths has no
    # RMS there: it cannot count for or against the finding.
    unmeasured = sorted({h for h, _, p, q in improved if not (np.isfinite(p) and np.isfinite(q))})
    improved = [x for x in improved if x[0] not in unmeasured]
    better = [x for x in improved if x[3] < x[2]]
    verdict = ("reproduced" if len(better) == len(improved)
               else "partly reproduced" if better else "not reproduced")
    out.append(("Accuracy improves as the focal length grows", verdict,
                f"RMS error lower at {hi:g} mm than at {lo:g} mm for {len(better)} of "
                f"{len(improved)} (head, axis) pairs: " + "; ".join(
                    f"{h} {ax} {p:.3f} -> {q:.3f} mm" for h, ax, p, q in improved)
                + "".join(f"; {h} head: no converged trial at {lo:g} or {hi:g} mm"
                          for h in unmeasured)))
    if {"static", "fixating"} <= {c.head for c in cells}:
        gaps = []
        for f in focals:
            s = next(c for c in cells if c.head == "static" and c.focal_mm == f)
            x = next(c for c in cells if c.head == "fixating" and c.focal_mm == f)
            for i, axis in enumerate(AXES):
                gaps.append((f, axis, abs(s.rms_mm[i] - x.rms_mm[i]),
                             max(s.rms_mm[i], x.rms_mm[i])))
        small = [g for g in gaps if g[2] <= 0.5 * g[3]]
        out.append(("Fixation has a negligible effect", "reproduced" if len(small) == len(gaps)
                    else "partly reproduced" if small else "not reproduced",
                    f"static and fixating RMS errors differ by at most half the larger in "
                    f"{len(small)} of {len(gaps)} (focal, axis) pairs; largest difference "
                    f"{max(g[2] for g in gaps):.3f} mm"))
    for name, index, claim in (("depth (X)", [0], "Depth error within the one-pixel bound"),
                               ("lateral and vertical (Y, Z)", [1, 2],
                                "Lateral and vertical errors within the one-pixel bound "
                                "(the paper's were not: rounded corners)")):
        fractions = [c.inside_bound[i] for c in cells for i in index if c.converged]
        inside = min(fractions) if fractions else float("nan")
        out.append((claim, "yes" if inside == 1.0 else "no",
                    f"{name}: the worst cell has {100 * inside:.0f} % of converged trials "
                    "inside the bound"))
    return out


def _rms_and_inside(c: CellStatistics) -> str:
    """``RMS X | RMS Y | RMS Z | inside X / Y / Z`` table cells."""
    inside = " / ".join(f"{100 * v:.0f} %" for v in c.inside_bound)
    return " | ".join(f"{v:.3f}" for v in c.rms_mm) + f" | {inside}"


def _markdown(records, cells, comparison=None, estimators=None) -> str:
    lines = ["# Campaign report", ""]
    total = len(records)
    converged = sum(1 for r in records if r.get("converged"))
    crashed = sum(1 for r in records if r.get("status") == "crashed")
    lines += [f"{total} trials, {converged} converged, {crashed} crashed. Errors are the "
              "reference corner minus the target corner in the robot frame (X depth towards "
              "the head, Y lateral, Z up), over converged trials, in mm. The one-pixel bound "
              "is the paper's geometry (baseline 940 mm, depth 2050 mm, 10 um pixels).", ""]
    lines += ["## Findings of the paper", "", "| finding | this run | evidence |", "|---|---|---|"]
    lines += [f"| {a} | **{b}** | {c} |" for a, b, c in findings(cells)]
    lines += ["", "## Figures", ""]
    for name, _, title, _ in FIGURES:
        lines += [f"![{title}]({name}.png)", ""]
    lines += ["![Convergence and iterations](fig_convergence_iterations.png)", ""]
    lines += ["## Numbers behind every figure", "",
              "| head | focal | trials | converged | steps | axis | max + | max − | mean | "
              "std | RMS | one-pixel bound | inside bound |",
              "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for c in cells:
        bound = one_pixel_error_mm(c.focal_mm)
        for i, axis in enumerate(AXES):
            lines.append(
                f"| {c.head} | {c.focal_mm:g} mm | {c.trials} | {c.converged} | "
                f"{c.mean_iterations:.1f} | {axis} | {_fmt(c.max_positive_mm[i])} | "
                f"{_fmt(c.max_negative_mm[i])} | {_fmt(c.mean_mm[i])} | {_fmt(c.std_mm[i])} | "
                f"{_fmt(c.rms_mm[i])} | ±{bound[i]:.3f} | {100 * c.inside_bound[i]:.0f} % |")
    if comparison and len(comparison) > 1:
        lines += ["", "## Uncalibrated versus calibrated control (static head)", "",
                  "The calibrated methods fit a projection matrix per camera to the reference "
                  "corner's images at known arm positions. `calibrated` triangulates both "
                  "corners (`cv2.triangulatePoints`) and servos on their 3D difference; `ibvs` "
                  "servos both cameras' image errors with the interaction matrix the "
                  "projections give (image-based visual servoing). Conditions: "
                  "`as_calibrated` (calibrated again after zooming: the head as calibrated), "
                  "`after_zoom` (calibrated at the initial focal length, then zoomed), "
                  "`after_fixation` (calibrated, then the cameras turn to fixate).", "",
                  "![methods](fig_methods_rms.png)", "",
                  "| method | focal | converged | RMS X | RMS Y | RMS Z | inside bound X / Y / Z |",
                  "|---|---|---|---|---|---|---|"]
        for method, method_cells in comparison.items():
            for c in method_cells:
                lines.append(f"| {method} | {c.focal_mm:g} mm | {c.converged}/{c.trials} | "
                             f"{_rms_and_inside(c)} |")
    if estimators and len(estimators) > 1:
        names = short_names(list(estimators))
        lines += ["", "## Jacobian estimators compared", "",
                  "Every estimator ran the same seeds. Figures 3-6 above are of the first: "
                  f"{next(iter(estimators))}. The Jacobian error is the final estimate's "
                  "|J - J_true| / |J_true|, J_true from the ground-truth projection by finite "
                  "differences (a diagnostic the method never sees). `turned` is the static "
                  "head with `trial.head_turn` applied mid-servo.", "",
                  "![estimators](fig_estimators.png)", "",
                  "| estimator | head | focal | converged | looks | RMS X | RMS Y | RMS Z | "
                  "inside bound X / Y / Z | Jacobian error (median) |",
                  "|---|---|---|---|---|---|---|---|---|---|"]
        for estimator, stats in estimators.items():
            for c in stats:
                lines.append(f"| {names[estimator]} | {c.head} | {c.focal_mm:g} mm | "
                             f"{c.converged}/{c.trials} | {c.mean_looks:.1f} | "
                             f"{_rms_and_inside(c)} | {c.median_jacobian_error:.3f} |")
        lines += ["", "Estimators: " + "; ".join(f"{names[e]} = `{e}`" for e in estimators)]
    failures = [r for r in records if not r.get("converged")]
    if failures:
        lines += ["", "## Failed trials", "",
                  "| method | estimator | head | focal | seed | reason |",
                  "|---|---|---|---|---|---|"]
        lines += [f"| {record_method(r)} | {record_estimator(r).split('(')[0]} | {r['head']} | "
                  f"{float(r['focal_mm']):g} mm | {r.get('seed')} | {r.get('reason', '')} |"
                  for r in failures]
    return "\n".join(lines) + "\n"

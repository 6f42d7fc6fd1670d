"""The campaign report: the study's page (the paper's Figs. 3-6, convergence,
the findings of the paper with their verdicts, the failures) written from a
campaign's records, with the sections of its kind of study (``sweeps``,
``estimator_study``, ``level_comparison``, ``methods_study``, ``workspace``)."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from activeeye_drake.analysis.estimator_study import (JACOBIAN_TRACE_FIGURE, estimator_figure,
                                                      estimators_legend,
                                                      estimator_findings_compared,
                                                      estimator_pairs_markdown,
                                                      jacobian_trace_figure,
                                                      jacobian_trace_markdown, jacobian_traces,
                                                      short_names)
from activeeye_drake.analysis.formatting import (AXIS_NAMES, apart_note, converged_cell,
                                                 extreme_mm, one_decimal, page_text, percent,
                                                 rms_and_inside, signed_mm, unsigned_mm)
from activeeye_drake.analysis.level_comparison import (ARM_LABELS, level_comparison,
                                                       recheck_differences)
from activeeye_drake.analysis.methods_study import laws_described, method_figure, methods_findings
from activeeye_drake.analysis.lab_sources import lab_sources_markdown
from activeeye_drake.analysis.paper_findings import findings_along_sweep, findings_markdown
from activeeye_drake.analysis.pages import (campaign_arm, fidelity_level, records_provenance,
                                            scenario_tree, written_by)
from activeeye_drake.analysis.statistics import (AXES, record_bound_mm, record_estimator,
                                                 record_method, learns_jacobian,
                                                 record_estimator_name, record_estimator_tag,
                                                 record_final_check, seen_apart,
                                                 campaign_statistics,
                                                 estimator_comparison, estimators_in,
                                                 method_comparison, method_order, primary_method)
from activeeye_drake.analysis.sweeps import (curve_outcome, focal_length_markdown, parameter_label,
                                             sweep_figure, sweep_figure_name, sweep_findings,
                                             sweep_intro, paper_reading_markdown, sweep_markdown,
                                             sweep_statistics, validation_markdown,
                                             goal_contact_markdown)
from activeeye_drake.analysis.workspace import (is_workspace_campaign, workspace_bins,
                                                workspace_markdown, write_workspace_figures)
from activeeye_drake.campaigns.results import PARTIAL_LINE_NOTE, RESULTS_FILE, read_results_file
from activeeye_drake.campaigns.campaign import say_on_stderr
from activeeye_drake.campaigns.campaign_lock import running_writer
from activeeye_drake.durable_files import staged_directory
from activeeye_drake.referee.paper import one_pixel_error_mm
from activeeye_drake.campaigns.provenance import MANIFEST_FILE, read_manifest, scenarios_in
from activeeye_drake.scenario import HEADS, ScenarioError


FIGURES = (
    # Errors are the reference corner minus the target's: + on Z is above the
    # target (short of the final move down), which the paper's "positive:
    # overshoot" does not say.
    ("fig3_max_positive_error", "max_positive_mm",
     "Largest positive error (the reference on the + side; on Z, above the target)", +1),
    ("fig4_max_negative_error", "max_negative_mm", "Largest negative error", -1),
    ("fig5_mean_error", "mean_mm", "Mean error", 0),
    ("fig6_std_error", "std_mm", "Standard deviation of the error", +1),
)


def load_campaign(results_dir: Path, say=None) -> list[dict]:
    """A campaign's records, checked to be one campaign's; ``say`` hears of
    a partial last line set aside (a run killed while writing it)."""
    path = Path(results_dir) / RESULTS_FILE
    if not path.is_file():
        raise ScenarioError(f"no campaign results at {path}")
    results = read_results_file(path)
    records = results.records
    if results.partial_last_line and say is not None:
        say(f"{path}: {PARTIAL_LINE_NOTE}")
    writer = running_writer(results_dir)
    if writer is not None and say is not None:
        say(f"{results_dir} is still being written by a campaign ({writer}): the page shows "
            f"the {len(records)} trials finished so far, and says so")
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


def study_kind(records: list[dict]) -> str:
    """What a campaign studies, from its records: ``sweep``, ``workspace``,
    ``estimators`` (several Jacobian estimators), ``methods`` (several
    control laws), ``paper`` (the paper's grid: static and fixating heads at
    several focal lengths) or ``campaign``."""
    if any(r.get("sweep_value") is not None for r in records):
        return "sweep"
    # Several estimators make an estimator study, whatever a trial's start
    # (one of thousands may search wide).
    if len(estimators_in(records)) > 1:
        return "estimators"
    if is_workspace_campaign(records):
        return "workspace"
    if len({record_method(r) for r in records}) > 1:
        return "methods"
    heads = {r["head"] for r in records}
    if {"static", "fixating"} <= heads and len({float(r["focal_mm"]) for r in records}) > 1:
        return "paper"
    return "campaign"


STUDY_TITLES = {
    "paper": "The paper's experiment",
    "methods": "The calibrated methods beside the paper's",
    "estimators": "Jacobian estimators compared",
    "workspace": "Workspace: far starts, searched for wide",
    "campaign": "Campaign report",
}


STUDY_INTROS = {
    "paper": (
        "The paper's campaign: the static and the fixating head, each final focal length, "
        "every seed a target placement, reference start and head imperfections drawn "
        "within the scenario's ranges, run in every cell. The findings below are the "
        "paper's claims, each with the verdict these records give."),
    "methods": (
        "Control laws side by side on the same seeds (the same target placements, starts "
        "and head imperfections), each ending with a one-shot final move, visual feedback "
        "off:\n\n{laws}"),
    "estimators": (
        "The uncalibrated method with each Jacobian estimator, on the same seeds (the "
        "same target placements, starts and head imperfections). `turned` is the static "
        "head with the right camera's pan-tilt unit turned behind the method's back as "
        "the refine stage starts (`trial.head_turn`), so that the estimator must follow "
        "a Jacobian that changed. The Jacobian error is the final estimate's "
        "|J - J_true| / |J_true|, J_true by finite differences of the ground-truth "
        "projection: a diagnostic the method never sees."),
    "workspace": (
        "The paper's headline claim is a larger workspace at the same accuracy: search "
        "wide, then zoom in without losing sight. The reference starts far from the "
        "target in many directions; the active head (static or fixating) goes to its "
        "widest focal length when a corner is missing, gazes at the pair and learns J "
        "afresh before each zoom stage; the `passive` head is fixed, as a calibrated rig "
        "would be."),
    "campaign": "A campaign of {methods}.",
}


def write_report(results_dir: Path, out_dir: Path, compare_dir: Path | None = None,
                 command: str = "activeeye report",
                 recheck: tuple[Path, Path] | None = None, say=None) -> Path:
    """Writes the study's page (``report.md``) and its figures (PNG) into
    ``out_dir``; returns the page's path. ``compare_dir``: the same campaign
    at another fidelity level (or a subset of its seeds), compared cell by
    cell on the seeds both ran; ``recheck``, the same two campaigns on other
    seeds, on which the differences that held are tested again. A directory of campaigns (each a
    subdirectory with ``trials.jsonl``) gets a page each and an index.

    Everything is written into a temporary directory beside ``out_dir`` and
    moved into place once whole, so a report that fails leaves nothing. An
    ``out_dir`` inside a campaign directory is refused (ScenarioError).
    ``say`` (default: standard error) hears what the records' reading set
    aside (a partial last line)."""
    import matplotlib
    matplotlib.use("Agg")
    results_dir, out_dir = Path(results_dir), Path(out_dir)
    refuse_inside_a_campaign(out_dir)
    say = say or say_on_stderr
    with staged_directory(out_dir, "the report") as staging:
        if not (results_dir / RESULTS_FILE).is_file() and _campaigns_under(results_dir):
            page = _write_collection(results_dir, staging, command, say)
        else:
            page = _write_page(results_dir, staging, compare_dir, command, recheck, say)
    return out_dir / page.relative_to(staging)


def refuse_inside_a_campaign(out_dir: Path) -> None:
    """A report written into a campaign directory (or below one) would mix
    its files with the records: refused, naming the campaign."""
    here = Path(os.path.abspath(out_dir))
    for directory in (here, *here.parents):
        if (directory / RESULTS_FILE).is_file() or (directory / MANIFEST_FILE).is_file():
            raise ScenarioError(f"--out {out_dir} is inside the campaign directory "
                                f"{directory}: a report goes beside its records, not among "
                                "them")


def _write_page(results_dir: Path, out_dir: Path, compare_dir: Path | None, command: str,
                recheck: tuple[Path, Path] | None, say) -> Path:
    records = load_campaign(results_dir, say)
    kind = study_kind(records)
    swept = [r for r in records if r.get("sweep_value") is not None]
    if kind == "sweep":
        # Figs. 3-6 are of the sweep's first value.
        first = swept[0]["sweep_value"]
        shown = [r for r in records if r["sweep_value"] == first]
    else:
        shown = records
    cells = campaign_statistics(shown)
    if not cells:
        raise ScenarioError(f"{results_dir}: no trials to report")
    for name, field, title, bound_sign in FIGURES:
        _error_figure(cells, field, title, bound_sign, out_dir / f"{name}.png")
    _convergence_figure(cells, out_dir / "fig_convergence_iterations.png")
    comparison = method_comparison(shown)
    if len(comparison) > 1 and kind != "sweep":
        method_figure(comparison, out_dir / "fig_methods_rms.png")
    estimators = estimator_comparison(shown)
    if len(estimators) > 1:
        estimator_figure(estimators, out_dir / "fig_estimators.png", shown)
    traced = jacobian_traces(shown)
    if traced:
        jacobian_trace_figure(traced, out_dir / JACOBIAN_TRACE_FIGURE)
    sweeps = sweep_statistics(swept)
    for (parameter, focal), curves in sweeps.items():
        sweep_figure(parameter, focal, curves, out_dir / sweep_figure_name(parameter, focal))
    if kind == "sweep":
        parameter = swept[0]["sweep_parameter"]
        title = f"Robustness sweep: {parameter_label(parameter).split(',')[0]}"
    elif kind == "methods" and not any(map(learns_jacobian, records)):
        title = "Control laws compared"
    else:
        title = STUDY_TITLES[kind]
    effects = arm_effects_said(results_dir)
    if kind == "paper" and effects:
        title = "The paper's lab: its experiment with an arm that is not exact"
    arm = campaign_arm(results_dir)
    if arm not in (None, "iiwa14"):
        title += f", on the {ARM_LABELS.get(arm, arm)}"
    level = fidelity_level(results_dir, records)
    if level != "rendered" and not level.startswith("unknown"):
        title += f", at the {level} level"
    lines = [f"# {title}", "", written_by(command), "",
             records_provenance(results_dir, records), ""]
    compared = load_campaign(compare_dir, say) if compare_dir is not None else None
    if compared is not None:
        lines += [records_provenance(compare_dir, compared, "Compared with"), ""]
    methods = ", ".join(f"`{m}`" for m in sorted({record_method(r) for r in records},
                                                  key=method_order))
    lines += [STUDY_INTROS.get(kind, sweep_intro(swept)).replace("{methods}", methods)
              .replace("{laws}", laws_described(records)), ""]
    if effects:
        lines += [f"The arm is not exact: {effects} (`arm_effects`, "
                  "`activeeye_drake/rig/arm_effects.py`).", ""]
        lines += lab_sources_markdown(scenario_tree(read_manifest(results_dir)))
    if kind == "sweep":
        lines += sweep_findings(sweeps) + findings_along_sweep(swept)
    if kind == "methods":
        lines += methods_findings(shown, comparison, read_manifest(results_dir))
    if kind == "estimators":
        lines += estimator_pairs_markdown(shown)
    text = "\n".join(lines) + "\n" + _markdown(shown, cells, comparison if kind != "sweep"
                                               else None, estimators, kind)
    if traced:
        text += "\n## J over a trial\n\n" + "\n".join(jacobian_trace_markdown(shown, traced))
    if compared is not None:
        comparison_text, held = level_comparison(results_dir, records, compare_dir, compared)
        text += comparison_text
        if recheck is not None:
            text += recheck_differences(held, recheck[0], load_campaign(recheck[0], say), recheck[1],
                             load_campaign(recheck[1], say))
        text += "\n".join(estimator_findings_compared(results_dir, records, compare_dir,
                                                       compared))
    text += (sweep_markdown(sweeps) + focal_length_markdown(sweeps)
             + paper_reading_markdown(swept) + goal_contact_markdown(swept)
             + validation_markdown(swept))
    if kind == "workspace":
        bins = workspace_bins(records)
        write_workspace_figures(bins, out_dir)
        text += workspace_markdown(records, bins)
    text += _seen_apart_markdown(records) + _failures_markdown(records)
    report = out_dir / "report.md"
    report.write_text(page_text(text))
    return report


def _campaigns_under(directory: Path) -> list[Path]:
    return sorted(d for d in Path(directory).iterdir() if (d / RESULTS_FILE).is_file()) \
        if Path(directory).is_dir() else []


def _write_collection(directory: Path, out_dir: Path, command: str, say) -> Path:
    """A page per campaign under ``directory`` (``out_dir/<name>/report.md``)
    and an index (``out_dir/report.md``) with each sweep's convergence and
    bound at every value, method by method."""
    out_dir.mkdir(parents=True, exist_ok=True)
    rows = []
    methods: list[str] = []
    for sub in _campaigns_under(directory):
        (out_dir / sub.name).mkdir()
        _write_page(sub, out_dir / sub.name, None, command, None, say)
        records = load_campaign(sub, lambda message: None)
        swept = [r for r in records if r.get("sweep_value") is not None]
        sweeps = sweep_statistics(swept)
        outcome = {}
        for (_, _focal), curves in sweeps.items():
            for (label, head), curve in curves.items():
                outcome[label] = curve_outcome(curve, len({r["seed"] for r in records}))
                if label not in methods:
                    methods.append(label)
        parameter = swept[0]["sweep_parameter"] if swept else ""
        values = sorted({float(r["sweep_value"]) for r in swept})
        fidelity = fidelity_level(sub, records)
        rows.append((sub.name, parameter, values, fidelity, outcome,
                     sorted({float(r["focal_mm"]) for r in records}), records))
    methods.sort(key=method_order)
    lines = ["# Robustness sweeps", "", written_by(command), "",
             "Each sweep varies one number of the scenario and runs every method on the "
             "same seeds at each value. A cell gives the trials converged at each value, in "
             "the order of the values; where converged trials ended outside the one-pixel "
             "bound (on any axis) their count follows in parentheses (value: count), or "
             "`none inside` where none ended inside. Each sweep's page has its figures, "
             "tables, failures and provenance.", "",
             "| sweep (page) | values | level | " + " | ".join(f"`{m}`" for m in methods)
             + " |", "|---|---|---|" + "---|" * len(methods)]
    for name, parameter, values, fidelity, outcome, focals, records in rows:
        label = parameter_label(parameter) if parameter else name
        seeds = len({r["seed"] for r in records})
        cells = [outcome.get(m, "—") for m in methods]
        lines.append(f"| [{label}]({name}/report.md) | {', '.join(f'{v:g}' for v in values)} "
                     f"({seeds} seeds, {', '.join(f'{f:g}' for f in focals)} mm) | {fidelity} | "
                     + " | ".join(cells) + " |")
    index = out_dir / "report.md"
    index.write_text(page_text("\n".join(lines) + "\n"))
    return index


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


def arm_effects_said(results_dir: Path) -> str:
    """The campaign's arm effects in words, from its manifest ('' where it
    has none, or no manifest)."""
    manifest = read_manifest(results_dir)
    if manifest is None:
        return ""
    effects = scenario_tree(manifest).get("arm_effects") or {}
    words = {"repeatability_mm": "ISO 9283 pose repeatability {:g} mm",
             "joint_offset_deg": "joint zero offsets of {:g} deg (sigma, drawn per trial)",
             "backlash_deg": "{:g} deg of play in each joint"}
    return "; ".join(text.format(effects[key]) for key, text in words.items()
                     if effects.get(key))


def _markdown(records, cells, comparison=None, estimators=None, kind="paper") -> str:
    lines = []
    total = len(records)
    converged = sum(1 for r in records if r.get("converged"))
    crashed = sum(1 for r in records if r.get("status") == "crashed")
    shown = " (Figs. 3-6 and the numbers behind them: the sweep's first value)" \
        if kind == "sweep" else ""
    apart = sum(1 for r in records if seen_apart(r))
    seen = (f" ({apart} of them seen apart at the final check: the look after the final "
            "move measured the corners further apart than one pixel on some axis, u, v or rsd; "
            "listed below)" if apart else
            " (none seen apart at the final check, the look after the final move)"
            if converged else "")
    lines += [f"{total} trials{shown}, {converged} converged{seen}, {crashed} crashed. "
              "Errors are "
              "the reference corner minus the target corner in the robot frame (X depth "
              "towards the head, Y lateral, Z up), over converged trials, in mm. The "
              "one-pixel bound is the error one pixel of image error causes in the paper's "
              "geometry (baseline 940 mm, depth 2050 mm, 10 um pixels) at the final focal "
              "length.", ""]
    if len(_focals(cells)) > 1:
        several = len({record_method(r) for r in records}) > 1
        lines += ["## Findings of the paper" + (f" (`{primary_method(records)}`)" if several
                                                else ""), "",
                  *findings_markdown(records, cells)]
        means = [c.mean_mm for c in cells if c.converged]
        if means:
            m = np.array(means)
            lines += ["", f"Mean errors per cell: X {m[:, 0].min():+.3f} to "
                      f"{m[:, 0].max():+.3f} mm, Y {m[:, 1].min():+.3f} to "
                      f"{m[:, 1].max():+.3f} mm, Z {m[:, 2].min():+.3f} to "
                      f"{m[:, 2].max():+.3f} mm."]
        lines += [""]
    lines += ["## Figures", ""]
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
                f"| {c.head} | {c.focal_mm:g} mm | {c.trials} | {c.converged}{apart_note(c)} | "
                f"{one_decimal(c.mean_iterations)} | {axis} | {extreme_mm(c.max_positive_mm[i])} | "
                f"{extreme_mm(c.max_negative_mm[i])} | {signed_mm(c.mean_mm[i])} | "
                f"{unsigned_mm(c.std_mm[i])} | {unsigned_mm(c.rms_mm[i])} | ±{bound[i]:.3f} | "
                f"{percent(c.inside_bound[i])} |")
    if comparison and len(comparison) > 1:
        lines += ["", "## The methods cell by cell (static head)", "",
                  "![methods](fig_methods_rms.png)", "",
                  "| method | focal | converged | RMS X | RMS Y | RMS Z | inside bound X / Y / Z |",
                  "|---|---|---|---|---|---|---|"]
        for method, method_cells in comparison.items():
            for c in method_cells:
                lines.append(f"| {method} | {c.focal_mm:g} mm | {converged_cell(c)} | "
                             f"{rms_and_inside(c)} |")
    if estimators and len(estimators) > 1:
        names = short_names(list(estimators), records)
        lines += ["", "## The estimators cell by cell", "",
                  f"Figures 3-6 above are of the first estimator, {names[next(iter(estimators))]}.",
                  "", "![estimators](fig_estimators.png)", "",
                  "| estimator | head | focal | converged | looks | RMS X | RMS Y | RMS Z | "
                  "inside bound X / Y / Z | Jacobian error (median) |",
                  "|---|---|---|---|---|---|---|---|---|---|"]
        for estimator, stats in estimators.items():
            for c in stats:
                lines.append(f"| {names[estimator]} | {c.head} | {c.focal_mm:g} mm | "
                             f"{converged_cell(c)} | {c.mean_looks:.1f} | "
                             f"{rms_and_inside(c)} | {c.median_jacobian_error:.3f} |")
        lines += estimators_legend(list(estimators), names, records)
    return "\n".join(lines) + "\n"


def _grid_order(records: list[dict]):
    """A sort key: the grid's order (method, estimator, head, focal length,
    swept value, seed), whatever order the workers finished them in."""
    swept = any(r.get("sweep_value") is not None for r in records)
    return lambda r: (record_method(r), record_estimator(r), r["head"], float(r["focal_mm"]),
                      r["sweep_value"] if swept else 0.0, r.get("seed", -1))


def _seen_apart_markdown(records: list[dict]) -> str:
    """The converged trials whose final check saw the corners apart, each
    with what the look measured and the error the ground truth gives."""
    apart = sorted((r for r in records if seen_apart(r)), key=_grid_order(records))
    if not apart:
        return ""
    swept = any(r.get("sweep_value") is not None for r in records)
    lines = ["", "## Converged, but seen apart at the final check", "",
             "Each trial's look after its final move (visual feedback off for that move) "
             "measured the corners further apart than one pixel on the axes named; the error "
             "is the ground truth's, with the axes outside the one-pixel bound.", "",
             "| method | estimator | head | focal |" + (" value |" if swept else "")
             + " seed | seen apart on | u, v, rsd (px) | error X, Y, Z (mm) | outside bound |",
             "|---|---|---|---|" + ("---|" if swept else "") + "---|---|---|---|---|"]
    for r in apart:
        check = record_final_check(r)
        bound = record_bound_mm(r, one_pixel_error_mm(float(r["focal_mm"])))
        outside = [a for a, e, b in zip(AXES, r["error_mm"], bound) if abs(e) > b]
        lines.append(
            f"| {record_method(r)} | {record_estimator_name(r) or '-'} | {r['head']} | "
            f"{float(r['focal_mm']):g} mm |" + (f" {r['sweep_value']:g} |" if swept else "")
            + f" {r.get('seed')} | {', '.join(check['apart'])} | "
            + ", ".join(f"{x:+.2f}" for x in check["image_error_px"]) + " | "
            + ", ".join(f"{x:+.3f}" for x in r["error_mm"]) + f" | {', '.join(outside) or '-'} |")
    return "\n".join(lines) + "\n"


def _failures_markdown(records: list[dict]) -> str:
    """The failed trials, in the grid's order (method, estimator, head, focal
    length, swept value, seed), whatever order the workers finished them in."""
    swept = any(r.get("sweep_value") is not None for r in records)
    failures = sorted((r for r in records if not r.get("converged")), key=_grid_order(records))
    if not failures:
        return ""
    lines = ["", "## Failed trials", "",
             "| method | estimator | head | focal |" + (" value |" if swept else "")
             + " seed | reason |",
             "|---|---|---|---|" + ("---|" if swept else "") + "---|---|"]
    lines += [f"| {record_method(r)} | {record_estimator_tag(r) or '-'} | {r['head']} | "
              f"{float(r['focal_mm']):g} mm |" + (f" {r['sweep_value']:g} |" if swept else "")
              + f" {r.get('seed')} | {r.get('reason', '')} |" for r in failures]
    return "\n".join(lines) + "\n"

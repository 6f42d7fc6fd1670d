"""The campaign report: the paper's Figs. 3-6, convergence, and a Markdown
summary that says which of the paper's findings this run reproduces."""

from __future__ import annotations

import dataclasses as dc
import os
import shutil
import sys
import tempfile

from pathlib import Path

import numpy as np

from activeeye_drake.analysis.statistics import (AXES, CellStatistics, cell_statistics,
                                                 group_statistics, record_estimator,
                                                 record_method)
from activeeye_drake.analysis.workspace import (is_workspace_campaign, workspace_bins,
                                              workspace_markdown, write_workspace_figures)
from activeeye_drake.campaign import PARTIAL_LINE_NOTE, RESULTS_FILE, read_results_file
from activeeye_drake.analysis.pages import records_provenance, written_by
from activeeye_drake.analysis.statistics import (holm_adjusted, paired_rms_test,
                                                 learns_jacobian, record_estimator_name,
                                                 record_estimator_tag,
                                                 record_final_check, seen_apart)
from activeeye_drake.provenance import MANIFEST_FILE, read_manifest, scenarios_in
from activeeye_drake.paper import one_pixel_error_mm
from activeeye_drake.scenario import (HEADS, ScenarioError, TagsAsKeys, law_of_method,
                                      law_variant, method_names)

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
    """The Jacobian estimators the trials of laws that learn J ran, in campaign order."""
    seen = []
    for r in records:
        if learns_jacobian(r) and record_estimator(r) not in seen:
            seen.append(record_estimator(r))
    return seen


def primary_method(records: list[dict]) -> str | None:
    """The method a page's figures (the paper's Figs. 3-6) are of: of the
    laws that learn their Jacobian (the paper's kind), else of all, the first
    in reading order; None for no records."""
    methods = sorted({record_method(r) for r in records}, key=_method_order)
    learners = [m for m in methods if any(learns_jacobian(r) for r in records
                                          if record_method(r) == m)]
    return (learners or methods or [None])[0]


def campaign_statistics(records: list[dict], method: str | None = None,
                        estimator: str | None = None) -> list[CellStatistics]:
    """Per (head, focal) cell of one method (default: primary_method); for a
    law that learns J, of one estimator (default: the campaign's first)."""
    method = primary_method(records) if method is None else method
    records = [r for r in records if record_method(r) == method]
    if records and learns_jacobian(records[0]):
        estimator = estimator if estimator is not None else estimators_in(records)[0]
        records = [r for r in records if record_estimator(r) == estimator]
    focals = sorted({float(r["focal_mm"]) for r in records})
    heads = [h for h in HEADS if any(r["head"] == h for r in records)]
    return [cell_statistics(records, head, focal, one_pixel_error_mm(focal), method)
            for head in heads for focal in focals]


def method_comparison(records: list[dict]) -> dict[str, list[CellStatistics]]:
    """Static-head statistics per method, when the campaign ran more than one."""
    methods = sorted({record_method(r) for r in records}, key=_method_order)
    return {m: [c for c in campaign_statistics(records, m) if c.head == "static"]
            for m in methods}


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
    say = say or (lambda message: print(f"activeeye: {message}", file=sys.stderr, flush=True))
    out_dir.parent.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(prefix=f".{out_dir.name}.", dir=out_dir.parent))
    try:
        if not (results_dir / RESULTS_FILE).is_file() and _campaigns_under(results_dir):
            page = _write_collection(results_dir, staging, command, say)
        else:
            page = _write_page(results_dir, staging, compare_dir, command, recheck, say)
        for staged in sorted(p for p in staging.rglob("*") if p.is_file()):
            target = out_dir / staged.relative_to(staging)
            target.parent.mkdir(parents=True, exist_ok=True)
            os.replace(staged, target)
    finally:
        shutil.rmtree(staging, ignore_errors=True)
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
        _method_figure(comparison, out_dir / "fig_methods_rms.png")
    estimators = estimator_comparison(shown)
    if len(estimators) > 1:
        _estimator_figure(estimators, out_dir / "fig_estimators.png", shown)
    traced = _jacobian_traces(shown)
    if traced:
        _jacobian_trace_figure(traced, out_dir / JACOBIAN_TRACE_FIGURE)
    sweeps = sweep_statistics(swept)
    for (parameter, focal), curves in sweeps.items():
        _sweep_figure(parameter, focal, curves, out_dir / sweep_figure_name(parameter, focal))
    if kind == "sweep":
        parameter = swept[0]["sweep_parameter"]
        title = f"Robustness sweep: {parameter_label(parameter).split(',')[0]}"
    elif kind == "methods" and not any(map(learns_jacobian, records)):
        title = "Control laws compared"
    else:
        title = STUDY_TITLES[kind]
    level = _fidelity(results_dir, records)
    if level in ("projected", "kinematic"):
        title += f", at the {level} level"
    lines = [f"# {title}", "", written_by(command), "",
             records_provenance(results_dir, records), ""]
    compared = load_campaign(compare_dir, say) if compare_dir is not None else None
    if compared is not None:
        lines += [records_provenance(compare_dir, compared, "Compared with"), ""]
    methods = ", ".join(f"`{m}`" for m in sorted({record_method(r) for r in records},
                                                  key=_method_order))
    lines += [STUDY_INTROS.get(kind, _sweep_intro(swept)).replace("{methods}", methods)
              .replace("{laws}", laws_described(records)), ""]
    if kind == "sweep":
        lines += _sweep_findings(sweeps)
    if kind == "methods":
        lines += _methods_findings(shown, comparison, read_manifest(results_dir))
    if kind == "estimators":
        lines += _estimator_pairs(shown)
    text = "\n".join(lines) + "\n" + _markdown(shown, cells, comparison if kind != "sweep"
                                               else None, estimators, kind)
    if traced:
        text += "\n## J over a trial\n\n" + "\n".join(_jacobian_trace_markdown(shown, traced))
    if compared is not None:
        comparison_text, held = _level_comparison(results_dir, records, compare_dir, compared)
        text += comparison_text
        if recheck is not None:
            text += _recheck(held, recheck[0], load_campaign(recheck[0], say), recheck[1],
                             load_campaign(recheck[1], say))
        text += "\n".join(_estimator_findings_compared(results_dir, records, compare_dir,
                                                       compared))
    text += _sweep_markdown(sweeps) + _validation_markdown(swept)
    if kind == "workspace":
        bins = workspace_bins(records)
        write_workspace_figures(bins, out_dir)
        text += workspace_markdown(records, bins)
    text += _seen_apart_markdown(records) + _failures_markdown(records)
    report = out_dir / "report.md"
    report.write_text(text)
    return report


def laws_described(records: list[dict]) -> str:
    """What each control law of the records is, as the law itself says
    (``ControlLaw.description``), a bullet each, and what its configurations
    mean; a law not registered here (a plugin the report was not given) by
    its method names alone."""
    laws, unknown = [], []
    for method in sorted({record_method(r) for r in records}, key=_method_order):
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
                outcome[label] = _curve_outcome(curve, len({r["seed"] for r in records}))
                if label not in methods:
                    methods.append(label)
        parameter = swept[0]["sweep_parameter"] if swept else ""
        values = sorted({float(r["sweep_value"]) for r in swept})
        fidelity = _fidelity(sub, records)
        rows.append((sub.name, parameter, values, fidelity, outcome,
                     sorted({float(r["focal_mm"]) for r in records}), records))
    methods.sort(key=_method_order)
    lines = ["# Robustness sweeps", "", written_by(command), "",
             f"Each sweep varies one number of the scenario and runs every method on the "
             "same seeds at each value. A cell gives the trials converged at each value, in "
             "the order of the values; where converged trials ended outside the one-pixel "
             "bound (on any axis) their count follows in parentheses (value: count), or "
             "`none inside` where none ended inside. Each "
             "sweep's page has its figures, tables, failures and provenance.", "",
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
    index.write_text("\n".join(lines) + "\n")
    return index


def _method_order(label: str) -> tuple:
    """Campaign methods in the control laws' reading order (the registry's:
    the paper's first, then each calibrated law in its conditions' order); a
    sweep's ``uncalibrated <estimator>`` curves after their law's name."""
    names = method_names()
    for i, name in enumerate(names):
        if label == name or label.startswith(name + " "):
            return (i, label)
    return (len(names), label)


def _curve_outcome(curve, seeds: int | None = None) -> str:
    """``20, 20, 19 (0.4: 2)``: converged at each value, then how many
    converged trials ended outside the bound, by value. A method that ran
    fewer trials a value than the sweep's ``seeds`` says of how many
    (``10 of 10 at every value``, ``9, 10 (of 10 each)``)."""
    counts = ", ".join(str(c.converged) for _, c in curve)
    trials = sorted({c.trials for _, c in curve})
    fewer = seeds is not None and trials != [seeds]
    of = "/".join(map(str, trials))
    if len({c.converged for _, c in curve}) == 1:
        counts = (f"{curve[0][1].converged} of {of} at every value" if fewer
                  else f"{curve[0][1].converged} at every value")
    elif fewer:
        counts += f" (of {of} each)"
    outside = [(v, c.outside_bound) for v, c in curve if c.outside_bound]
    if any(c.converged for _, c in curve) and all(c.outside_bound == c.converged
                                                  for _, c in curve):
        counts += " (none inside)"
    elif outside:
        counts += " (outside: " + ", ".join(f"{v:g}: {n}" for v, n in outside) + ")"
    apart = [(v, c.final_check_apart) for v, c in curve if c.final_check_apart]
    if apart:
        counts += " (seen apart: " + ", ".join(f"{v:g}: {n}" for v, n in apart) + ")"
    return counts


def _fidelity(results_dir: Path, records: list[dict] = ()) -> str:
    """The campaign's fidelity level, from its manifest; without one, what
    its records show (a projected trial renders nothing)."""
    manifest = read_manifest(results_dir)
    if manifest is None:
        calls = [r.get("render_calls") for r in records if r.get("render_calls") is not None]
        if not calls:
            return "unknown (no manifest)"
        return "projected" if max(calls) == 0 else "rendered"
    return str(_scenario_tree(manifest).get("sensor", {}).get("fidelity", "rendered"))


def _scenario_tree(manifest: dict) -> dict:
    """A manifest's resolved scenario as plain data (tags as keys)."""
    import yaml
    return yaml.load(manifest["scenario"], Loader=TagsAsKeys) or {}


def _scenario_number(manifest: dict | None, section: str, key: str):
    if manifest is None:
        return None
    return _scenario_tree(manifest).get(section, {}).get(key)


def _sweep_intro(swept: list[dict]) -> str:
    if not swept:
        return ""
    parameter = swept[0]["sweep_parameter"]
    values = sorted({float(r["sweep_value"]) for r in swept})
    focals = sorted({float(r["focal_mm"]) for r in swept})
    return (f"One number of the scenario, `{parameter}` ({parameter_label(parameter)}), takes "
            f"the values {', '.join(f'{v:g}' for v in values)}; every method runs the same "
            f"seeds at each value, final focal length {', '.join(f'{f:g}' for f in focals)} "
            "mm. No method is told of the perturbation.")


def _sweep_findings(sweeps: dict) -> list[str]:
    lines = ["## Where each method leaves the bound", "",
             "Trials converged of each value's seeds, in the order of the values; in "
             "parentheses, the converged trials that ended outside the one-pixel bound on "
             "some axis (value: count), or `none inside` where none ended inside.", "", "| method | head | converged |", "|---|---|---|"]
    seeds = max((c.trials for curves in sweeps.values() for curve in curves.values()
                 for _, c in curve), default=None)
    for (_, _focal), curves in sweeps.items():
        for (label, head), curve in sorted(curves.items(),
                                           key=lambda kv: _method_order(kv[0][0])):
            lines.append(f"| {label} | {head} | {_curve_outcome(curve, seeds)} |")
    return lines + [""]


def _methods_findings(records: list[dict], comparison: dict, manifest: dict | None) -> list[str]:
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
    offset = _scenario_number(manifest, "servo", "approach_offset_m")
    f0 = _scenario_number(manifest, "lens", "initial_focal_length_mm")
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


@dc.dataclass(frozen=True)
class EstimatorPair:
    """One estimator against the first on one cell, paired by seed."""

    head: str
    focal_mm: float
    estimator: str
    seeds: int
    # Per axis: (RMS difference this - first mm, 95 % interval low, high,
    # Holm-adjusted p over every pair of the campaign).
    axes: tuple
    j_error_lower: str
    looks: tuple

    def holds(self, axis: int) -> bool:
        return self.axes[axis][3] < 0.05


def estimator_pairs(records: list[dict], resamples: int = 10000) -> list[EstimatorPair]:
    """Every estimator against the first, on each (head, focal) cell: the
    paired RMS difference per axis on the seeds both converged, its 95 %
    bootstrap interval and its p-value adjusted by Holm's method over every
    comparison of the campaign."""
    records = [r for r in records if learns_jacobian(r)]
    estimators = estimators_in(records)
    by: dict = {}
    for r in records:
        by.setdefault((record_estimator(r), r["head"], float(r["focal_mm"])), {})[r["seed"]] = r
    first = estimators[0]
    cells = sorted({(h, f) for _, h, f in by}, key=lambda c: (HEADS.index(c[0])
                                                            if c[0] in HEADS else 9, c[1]))
    rows = []
    for head, focal in cells:
        a = by.get((first, head, focal), {})
        for other in estimators[1:]:
            b = by.get((other, head, focal), {})
            seeds = sorted(s for s in set(a) & set(b) if a[s]["converged"] and b[s]["converged"])
            if len(seeds) < MIN_PAIRED_SEEDS:
                continue
            axes = [paired_rms_test([a[s]["error_mm"][i] for s in seeds],
                                    [b[s]["error_mm"][i] for s in seeds], resamples)
                    for i in range(3)]
            with_j = [s for s in seeds if a[s].get("jacobian_error") is not None
                      and b[s].get("jacobian_error") is not None]
            lower = (f"{100 * np.mean([b[s]['jacobian_error'] < a[s]['jacobian_error'] for s in with_j]):.0f}"
                     if with_j else "n/a")
            looks = (np.mean([a[s]["looks"] for s in seeds]), np.mean([b[s]["looks"] for s in seeds]))
            rows.append((head, focal, other, len(seeds), axes, lower, looks))
    adjusted = iter(holm_adjusted([test[3] for row in rows for test in row[4]]))
    return [EstimatorPair(head, focal, other, n,
                          tuple((d, lo, hi, float(next(adjusted))) for d, lo, hi, _ in axes),
                          lower, looks)
            for head, focal, other, n, axes, lower, looks in rows]


def _estimator_pairs(records: list[dict], resamples: int = 10000) -> list[str]:
    """:func:`estimator_pairs` as the page's table, with how often each
    estimator's final J error is the lower and the mean looks."""
    pairs = estimator_pairs(records, resamples)
    estimators = estimators_in([r for r in records if learns_jacobian(r)])
    names = short_names(estimators, records)
    tests = 3 * len(pairs)
    lines = ["## Paired by seed", "",
             f"Every estimator against {names[estimators[0]]}, on the seeds both converged: "
             "the difference of the RMS error per axis (this minus first; negative: this one "
             "ends closer) with its 95 % bootstrap interval over seeds and, in brackets "
             f"after it, its p-value adjusted by Holm's method for the {tests} "
             "comparisons in this table; how often this estimator's final Jacobian error "
             "is the lower, and the mean looks. A difference is in bold where the adjusted "
             "p-value is under 0.05: the chance that any bold entry is a fluke is then "
             "under 5 %, where an interval that merely excludes zero is a fluke one time in "
             "twenty.", "",
             "| head | focal | estimator | seeds | X: this - first (mm) | Y | Z | "
             "J error lower (% of seeds) | looks, first / this |",
             "|---|---|---|---|---|---|---|---|---|"]
    for pair in pairs:
        parts = []
        for axis, (d, lo, hi, p) in enumerate(pair.axes):
            text = f"{d:+.3f} [{lo:+.3f}, {hi:+.3f}] (p {p:.2g})"
            parts.append(f"**{text}**" if pair.holds(axis) else text)
        lines.append(f"| {pair.head} | {pair.focal_mm:g} mm | {names[pair.estimator]} | "
                     f"{pair.seeds} | " + " | ".join(parts)
                     + f" | {pair.j_error_lower} | {pair.looks[0]:.1f} / {pair.looks[1]:.1f} |")
    real = sum(pair.holds(axis) for pair in pairs for axis in range(3))
    plain = sum(1 for pair in pairs for d, lo, hi, p in pair.axes if lo > 0 or hi < 0)
    lines += ["", f"{real} of {tests} differences hold after the correction ({plain} "
              "have a plain 95 % interval that excludes zero).", ""]
    return lines


def _estimator_findings_compared(dir_a: Path, a: list[dict], dir_b: Path,
                                 b: list[dict]) -> list[str]:
    """Which of the compared campaign's estimator differences these records
    confirm: each difference that holds after the correction in either,
    with its verdict in both (the same cells, estimators and axes)."""
    if len(estimators_in(a)) < 2 or len(estimators_in(b)) < 2:
        return []
    pairs_a = {(p.head, p.focal_mm, p.estimator): p for p in estimator_pairs(a)}
    pairs_b = {(p.head, p.focal_mm, p.estimator): p for p in estimator_pairs(b)}
    names = short_names(estimators_in(a + b), a + b)
    level_a, level_b = _fidelity(dir_a, a), _fidelity(dir_b, b)
    rows = []
    for key in [k for k in pairs_a if k in pairs_b]:
        pa, pb = pairs_a[key], pairs_b[key]
        for axis in range(3):
            if pa.holds(axis) or pb.holds(axis):
                rows.append((key, axis, pa, pb))
    lines = ["", f"## The estimator differences, here ({level_a}) and in `{Path(dir_b).as_posix()}` "
             f"({level_b})", "",
             "Every difference from the first estimator that holds after Holm's correction in "
             "either campaign, with its verdict in both (RMS difference this - first, mm; "
             "seeds; adjusted p).", "",
             f"| head | focal | estimator | axis | {level_a} | {level_b} | verdict |",
             "|---|---|---|---|---|---|---|"]
    for (head, focal, estimator), axis, pa, pb in rows:
        da, db = pa.axes[axis], pb.axes[axis]
        verdict = ("holds in both" if pa.holds(axis) and pb.holds(axis)
                   else "holds here only" if pa.holds(axis) else "does not hold here")
        lines.append(f"| {head} | {focal:g} mm | {names[estimator]} | {AXES[axis]} | "
                     f"{da[0]:+.3f} ({pa.seeds}; p {da[3]:.2g}) | "
                     f"{db[0]:+.3f} ({pb.seeds}; p {db[3]:.2g}) | {verdict} |")
    if not rows:
        lines.append("| (none) | | | | | | |")
    return lines + [""]


# Fewer pairs than this are not tested (a bootstrap of one or two pairs has
# no spread and would call any difference real).
MIN_PAIRED_SEEDS = 5


def _cell_key(r: dict, several_methods: bool, several_estimators: bool) -> tuple:
    return ((record_method(r) if several_methods else ""),
            (record_estimator_name(r) if several_estimators else ""), r["head"],
            float(r["focal_mm"]))


def _level_names(dir_a: Path, a: list[dict], dir_b: Path, b: list[dict]) -> tuple[str, str]:
    level_a, level_b = _fidelity(dir_a, a), _fidelity(dir_b, b)
    if level_a != level_b:
        return level_a, level_b
    return Path(dir_a).as_posix(), Path(dir_b).as_posix()


def _paired_cells(a: list[dict], b: list[dict]) -> list[tuple]:
    """The cells two directories share (their sweeps left out), in the
    page's order: (key, records of a and of b by seed, the seeds both ran,
    the errors of the seeds converged in both, the paired test per axis)."""
    a = [r for r in a if r.get("sweep_value") is None]
    b = [r for r in b if r.get("sweep_value") is None]
    several_m = len({record_method(r) for r in a + b}) > 1
    several_e = len({record_estimator(r) for r in a + b if learns_jacobian(r)}) > 1
    group_a: dict = {}
    group_b: dict = {}
    for records, groups in ((a, group_a), (b, group_b)):
        for r in records:
            groups.setdefault(_cell_key(r, several_m, several_e), {})[r["seed"]] = r
    rows = []
    for key in sorted(set(group_a) & set(group_b), key=lambda k: (k[0], k[1], HEADS.index(k[2])
                                                                 if k[2] in HEADS else 9, k[3])):
        ra, rb = group_a[key], group_b[key]
        seeds = sorted(set(ra) & set(rb))
        both = [s for s in seeds if ra[s].get("converged") and rb[s].get("converged")]
        ea = np.array([ra[s]["error_mm"] for s in both]).reshape(-1, 3)
        eb = np.array([rb[s]["error_mm"] for s in both]).reshape(-1, 3)
        axes = ([paired_rms_test(ea[:, i], eb[:, i]) for i in range(3)]
                if len(both) >= MIN_PAIRED_SEEDS else [])
        rows.append((key, ra, rb, seeds, ea, eb, axes))
    return rows


def _cell_label(key: tuple) -> str:
    return ", ".join(str(k) for k in (key[0], key[1], key[2]) if k) + f", {key[3]:g} mm"


def _level_comparison(dir_a: Path, a: list[dict], dir_b: Path,
                      b: list[dict]) -> tuple[str, list[tuple]]:
    """The same campaign's cells from two directories (two fidelity levels,
    or a subset of seeds), on the seeds both ran: convergence, RMS per axis
    with the paired difference, its 95 % bootstrap interval and its p-value
    adjusted by Holm's method for the comparisons on the page, inside the
    bound. Also the differences that hold after the correction, as
    ``(cell key, axis, difference, interval low, high)``."""
    name_a, name_b = _level_names(dir_a, a, dir_b, b)
    rows = _paired_cells(a, b)
    tests = [test[3] for *_, axes in rows for test in axes]
    adjusted = iter(holm_adjusted(tests)) if tests else iter(())
    lines = ["", f"## {name_a.capitalize()} against {name_b}, cell by cell", "",
             f"On the seeds both ran. RMS X / Y / Z in mm over the trials converged in both; "
             f"the difference is {name_b} minus {name_a}, paired by seed, with its 95 % "
             "bootstrap interval and, in brackets, its p-value adjusted by Holm's method for "
             f"the {len(tests)} comparisons in this table; bold where the adjusted p-value is "
             "under 0.05.", "",
             f"| cell | seeds | converged {name_a} / {name_b} | RMS {name_a} | RMS {name_b} | "
             f"{name_b} - {name_a}: X | Y | Z | inside bound {name_a} / {name_b} |",
             "|---|---|---|---|---|---|---|---|---|"]
    plain, held = 0, []
    for key, ra, rb, seeds, ea, eb, axes in rows:
        bound = one_pixel_error_mm(key[3])
        diffs = []
        for axis, (d, lo, hi, _) in enumerate(axes):
            p_adjusted = next(adjusted)
            plain += bool(lo > 0 or hi < 0)
            if p_adjusted < 0.05:
                held.append((key, axis, d, lo, hi))
            text = f"{d:+.3f} [{lo:+.3f}, {hi:+.3f}] (p {p_adjusted:.2g})"
            diffs.append(f"**{text}**" if p_adjusted < 0.05 else text)
        diffs += [f"n/a ({len(ea)} pair{'' if len(ea) == 1 else 's'})"] * (3 - len(diffs))
        inside = [int(np.all(np.abs(np.array(g[s]["error_mm"])) <= bound))
                  for g in (ra, rb) for s in seeds if g[s].get("converged")]
        n_a = sum(1 for s in seeds if ra[s].get("converged"))
        n_b = sum(1 for s in seeds if rb[s].get("converged"))
        in_a = sum(inside[:n_a])
        in_b = sum(inside[n_a:])
        label = _cell_label(key)
        rms_a, rms_b = (" / ".join(f"{np.sqrt(np.mean(e[:, i] ** 2)):.3f}" for i in range(3))
                        if len(e) else "-" for e in (ea, eb))
        lines.append(f"| {label} | {len(seeds)} | {n_a} / {n_b} | {rms_a} | {rms_b} | "
                     + " | ".join(diffs) + f" | {in_a} / {in_b} |")
    lines += ["", f"{len(held)} of {len(tests)} per-axis differences hold after the "
              f"correction ({plain} have a plain 95 % interval that excludes zero, where about "
              f"{0.05 * len(tests):.1f} would by chance alone).", ""]
    if "kinematic" in (_fidelity(dir_a, a), _fidelity(dir_b, b)):
        lines += _kinematic_differences(name_a, [r for r in a if r.get("sweep_value") is None],
                                        name_b, [r for r in b if r.get("sweep_value") is None])
    return "\n".join(lines) + "\n", held


def _recheck(held: list[tuple], dir_a: Path, a: list[dict], dir_b: Path, b: list[dict]) -> str:
    """The differences that held, tested again on the same two campaigns'
    other seeds (``dir_a`` and ``dir_b``): each its paired difference and
    interval there, with Holm's correction for the number tested again."""
    seeds = sorted({r["seed"] for r in a} & {r["seed"] for r in b})
    span = f"seeds {seeds[0]}-{seeds[-1]}" if seeds else "no seeds"
    lines = ["", f"### The differences that held, on other seeds ({span})", "",
             f"Records: `{Path(dir_a).as_posix()}` and `{Path(dir_b).as_posix()}`, the same "
             "campaigns on other seeds: each difference that held above is tested again there "
             "alone, with Holm's correction for the number tested again."]
    if not held:
        return "\n".join(lines + ["", "No difference held, so none is tested again.", ""]) + "\n"
    fresh = {key: axes for key, *_, axes in _paired_cells(a, b)}
    tests = [fresh[key][axis] for key, axis, *_ in held if fresh.get(key)]
    adjusted = iter(holm_adjusted([t[3] for t in tests])) if tests else iter(())
    lines += ["", "| cell | axis | difference, first seeds | on the other seeds | holds again |",
              "|---|---|---|---|---|"]
    again = 0
    for key, axis, d, lo, hi in held:
        first = f"{d:+.3f} [{lo:+.3f}, {hi:+.3f}]"
        if not fresh.get(key):
            lines.append(f"| {_cell_label(key)} | {'XYZ'[axis]} | {first} | not run | - |")
            continue
        d2, lo2, hi2, _ = fresh[key][axis]
        p_adjusted = next(adjusted)
        holds = p_adjusted < 0.05 and np.sign(d2) == np.sign(d)
        again += holds
        lines.append(f"| {_cell_label(key)} | {'XYZ'[axis]} | {first} | {d2:+.3f} [{lo2:+.3f}, "
                     f"{hi2:+.3f}] (p {p_adjusted:.2g}) | {'yes' if holds else 'no'} |")
    verdict = ("each is read as a difference of the two campaigns, not of their seeds"
               if again == len(held) else "what does not hold again on fresh seeds is read as "
               "the first seeds' draws, not a difference of the two campaigns")
    lines += ["", f"{again} of {len(held)} held again (the same sign, adjusted p under 0.05): "
              f"{verdict}.", ""]
    return "\n".join(lines) + "\n"


def _kinematic_differences(name_a: str, a: list[dict], name_b: str, b: list[dict]) -> list[str]:
    """What the kinematic level leaves out, and how much simulated time it
    takes per trial and per stage beside the other level (medians)."""
    def median(records, value) -> float:
        values = [value(r) for r in records if r.get("converged")]
        values = [v for v in values if v is not None]
        return float(np.median(values)) if values else float("nan")

    stages = [s for s in ("search", "probe", "approach", "zoom", "fixate", "refine", "final")
              if any(s in r.get("stage_time_s", {}) for r in a + b)]
    rows = [("simulated time a trial, s", lambda r: r.get("sim_time_s")),
            ("looks a trial", lambda r: r.get("looks")),
            ("servo steps a trial", lambda r: r.get("iterations"))]
    rows += [(f"time in {stage}, s", lambda r, s=stage: r.get("stage_time_s", {}).get(s))
             for stage in stages]
    lines = ["### Where the kinematic level differs", "",
             "Its arm stands exactly at each command once its move's profile ends: no PD "
             "servo ringing, no creep inside the settle rule, no sag; a move starts at the "
             "tick that commands it and lasts the profile's time at half the joints' speed "
             "and acceleration limits; the arm goes to the joint angles nearest its start "
             "that reach the command (differential IK's drift towards the nominal posture is "
             "absent), and the pan-tilt units and lenses follow their commands at their "
             "rates exactly. The observations come from the same error model on the same "
             "frame grid, but a frame is drawn at another frame number wherever the time a "
             "trial takes differs, so errors of single trials differ by a noise draw. The "
             "medians over converged trials:", "",
             f"| median | {name_a} | {name_b} |", "|---|---|---|"]
    lines += [f"| {label} | {median(a, value):.2f} | {median(b, value):.2f} |"
              for label, value in rows]
    return lines + [""]


def sweep_figure_name(parameter: str, focal_mm: float) -> str:
    safe = "".join(ch if ch.isalnum() else "_" for ch in parameter).strip("_")
    return f"fig_sweep_{safe}_{focal_mm:g}mm.png"


def sweep_statistics(records: list[dict]) -> dict:
    """(parameter, focal) -> {(method, head): [(value, CellStatistics), ...]}
    for the records of a swept campaign (methods as labelled by
    ``record_method``; the uncalibrated one per estimator if several ran)."""
    out: dict = {}
    several = len({record_estimator(r) for r in records
                   if learns_jacobian(r)}) > 1
    groups: dict = {}
    for r in records:
        label = record_method(r)
        if several and learns_jacobian(r):
            label = f"{label} {record_estimator_tag(r)}"
        key = (r["sweep_parameter"], float(r["focal_mm"]), label, r["head"])
        groups.setdefault(key, []).append(r)
    for (parameter, focal, label, head), group in sorted(
            groups.items(), key=lambda kv: (kv[0][0], kv[0][1], _method_order(kv[0][2]),
                                            kv[0][3])):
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


def _validation_markdown(swept: list[dict]) -> str:
    """Per method and swept value: the looks a trial took (median), the looks
    look validation refused (mean per trial) and the trials that searched
    again after a disturbance, where the records say."""
    if not swept or not any("rejected_looks" in r for r in swept):
        return ""
    groups: dict = {}
    for r in swept:
        groups.setdefault((record_method(r), float(r["sweep_value"])), []).append(r)
    lines = ["", "## Looks refused and recoveries", "",
             "Per method and value: the looks a trial took (median), the looks validation "
             "refused before a controller saw them (mean per trial; see How it works), and the "
             "trials whose servo searched again after the head moved behind its back.", "",
             "| method | value | looks (median) | refused looks per trial | trials that "
             "searched again |", "|---|---|---|---|---|"]
    for (method, value), group in sorted(groups.items(),
                                         key=lambda kv: (_method_order(kv[0][0]), kv[0][1])):
        refused = [sum(v for k, v in r.get("rejected_looks", {}).items() if k != "confirmed")
                   for r in group]
        recovered = sum(1 for r in group if r.get("recoveries"))
        lines.append(f"| {method} | {value:g} | {np.median([r['looks'] for r in group]):.0f} | "
                     f"{np.mean(refused):.1f} | {recovered} of {len(group)} |")
    return "\n".join(lines) + "\n"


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
                lines.append(f"| {label} | {head} | {value:g} | {_converged(c)} | "
                             f"{_rms_and_inside(c)} |")
        lines.append("")
    return "\n".join(lines) + "\n"


def estimator_comparison(records: list[dict]) -> dict[str, list[CellStatistics]]:
    """Per Jacobian estimator, the cells of the page's method (primary_method)."""
    method = primary_method(records)
    return {e: campaign_statistics(records, method, e) for e in estimators_in(records)}


JACOBIAN_TRACE_FIGURE = "fig_jacobian_trace.png"
# How many trials per estimator the J-error figure draws.
TRACED_TRIALS = 4


def _jacobian_traces(records: list[dict]) -> dict[str, list[dict]]:
    """Per estimator (in the order the records first name them), the
    TRACED_TRIALS lowest seeds of the campaign's last cell (the longest focal
    length; of a sweep, its lowest value) whose records carry
    ``jacobian_trace``: the same trials whatever order the workers wrote them."""
    traced = [r for r in records if learns_jacobian(r)
              and r.get("jacobian_trace")]
    if not traced:
        return {}
    last = max((r["head"] != "static", float(r["focal_mm"])) for r in traced)
    cell = [r for r in traced if (r["head"] != "static", float(r["focal_mm"])) == last]
    value = min((r.get("sweep_value") for r in cell if r.get("sweep_value") is not None),
                default=None)
    out: dict[str, list[dict]] = {}
    for r in cell:
        out.setdefault(record_estimator(r), [])
    for r in sorted(cell, key=lambda r: r.get("seed", -1)):
        group = out[record_estimator(r)]
        if r.get("sweep_value") == value and len(group) < TRACED_TRIALS:
            group.append(r)
    return out


def _jacobian_trace_figure(traced: dict[str, list[dict]], path: Path) -> None:
    import matplotlib.pyplot as plt
    tags = {estimator: record_estimator_tag(group[0]) for estimator, group in traced.items()}
    fig, axes = plt.subplots(1, len(traced), figsize=(4.2 * len(traced) + 1.0, 3.8),
                             sharey=True, squeeze=False)
    for ax, (estimator, records) in zip(axes[0], traced.items()):
        for r in records:
            t, error = np.array(r["jacobian_trace"], float).T
            ax.semilogy(t, error, ".-", linewidth=1, markersize=4, label=f"seed {r['seed']}")
        head, focal = records[0]["head"], float(records[0]["focal_mm"])
        ax.set_title(f"{tags[estimator]}: {head} head, {focal:g} mm",
                     fontsize=10)
        ax.set_xlabel("simulated time (s)")
        ax.grid(alpha=0.3, which="both")
    axes[0, 0].set_ylabel("|J - J_true| / |J_true|")
    handles, labels = axes[0, -1].get_legend_handles_labels()
    axes[0, -1].legend(handles, labels, loc="upper left", bbox_to_anchor=(1.02, 1.0),
                       fontsize=8)
    fig.suptitle("J's error against the ground truth after each learning step", fontsize=11)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def _jacobian_trace_markdown(records: list[dict], traced: dict[str, list[dict]]) -> list[str]:
    """The figure, and per estimator over every traced trial: the median
    error after the first probes and after the last learning step."""
    rows = ["| estimator | trials | learning steps per trial (median) | error after the "
            "first probes (median) | after the last step (median) |", "|---|---|---|---|---|"]
    tags = {estimator: record_estimator_tag(group[0]) for estimator, group in traced.items()}
    for estimator in traced:
        traces = [r["jacobian_trace"] for r in records if learns_jacobian(r)
                  and record_estimator(r) == estimator and r.get("jacobian_trace")]
        rows.append(f"| {tags[estimator]} | {len(traces)} | "
                    f"{np.median([len(t) for t in traces]):.0f} | "
                    f"{np.median([t[0][1] for t in traces]):.3f} | "
                    f"{np.median([t[-1][1] for t in traces]):.3f} |")
    return [f"![J's error over a trial]({JACOBIAN_TRACE_FIGURE})", "",
            "J's relative error against the ground truth's Jacobian (central differences of "
            "the true projection where the corners are; the method never sees it) after "
            "every learning step: the probes, each servo step, each zoom's rescale. The "
            f"figure draws the {TRACED_TRIALS} lowest seeds of one cell per estimator; the "
            "table counts every trial.", "", *rows, ""]


def short_names(labels: list[str], records=()) -> dict[str, str]:
    """Each estimator label (a record's ``estimator_config``) with the name
    pages give it (:func:`record_estimator_name` of its records), or the
    label itself where two labels would share a name."""
    recorded: dict = {}
    for r in records:
        recorded.setdefault(record_estimator(r), record_estimator_name(r))
    names = [recorded.get(label) or label for label in labels]
    return {label: (n if names.count(n) == 1 else label) for label, n in zip(labels, names)}


def _estimator_figure(estimators: dict, path: Path, records=()) -> None:
    import matplotlib.pyplot as plt
    names = short_names(list(estimators), records)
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
    fig.suptitle("Jacobian estimators compared on the same seeds "
                 f"({primary_method(list(records))} method)")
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
    """A signed error, mm."""
    return "n/a" if not np.isfinite(v) else f"{v:+.3f}"


def _size(v) -> str:
    """A spread or a magnitude (std, RMS), mm: no sign."""
    return "n/a" if not np.isfinite(v) else f"{v:.3f}"


def _extreme(v) -> str:
    """The largest error of one sign, mm; "-" where no error had that sign
    (the statistics hold 0 there)."""
    return "-" if np.isfinite(v) and v == 0 else _fmt(v)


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
                    f"{name}: the worst cell has {_percent(inside)} of converged trials "
                    "inside the bound"))
    return out


def _rms_and_inside(c: CellStatistics) -> str:
    """``RMS X | RMS Y | RMS Z | inside X / Y / Z`` table cells."""
    inside = " / ".join(_percent(v) for v in c.inside_bound)
    return " | ".join(f"{v:.3f}" for v in c.rms_mm) + f" | {inside}"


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
                  "| finding | these records | evidence |",
                  "|---|---|---|"]
        lines += [f"| {a} | **{b}** | {c} |" for a, b, c in findings(cells)]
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
                f"| {c.head} | {c.focal_mm:g} mm | {c.trials} | {c.converged}{_apart(c)} | "
                f"{_number(c.mean_iterations)} | {axis} | {_extreme(c.max_positive_mm[i])} | "
                f"{_extreme(c.max_negative_mm[i])} | {_fmt(c.mean_mm[i])} | "
                f"{_size(c.std_mm[i])} | {_size(c.rms_mm[i])} | ±{bound[i]:.3f} | "
                f"{_percent(c.inside_bound[i])} |")
    if comparison and len(comparison) > 1:
        lines += ["", "## The methods cell by cell (static head)", "",
                  "![methods](fig_methods_rms.png)", "",
                  "| method | focal | converged | RMS X | RMS Y | RMS Z | inside bound X / Y / Z |",
                  "|---|---|---|---|---|---|---|"]
        for method, method_cells in comparison.items():
            for c in method_cells:
                lines.append(f"| {method} | {c.focal_mm:g} mm | {_converged(c)} | "
                             f"{_rms_and_inside(c)} |")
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
                             f"{_converged(c)} | {c.mean_looks:.1f} | "
                             f"{_rms_and_inside(c)} | {c.median_jacobian_error:.3f} |")
        lines += ["", "Estimators: " + "; ".join(f"{names[e]} = `{e}`" for e in estimators)]
    return "\n".join(lines) + "\n"


def _number(value: float) -> str:
    return "n/a" if not np.isfinite(value) else f"{value:.1f}"


def _percent(fraction: float) -> str:
    """A rate as a percentage, whole where that is exact enough, never
    rounded to 100 % or 0 % when it is not (299 of 300: 99.7 %)."""
    if not np.isfinite(fraction):
        return "n/a"
    for decimals in range(0, 6):
        text = f"{100 * fraction:.{decimals}f}"
        if not ((0 < fraction and float(text) == 0) or (fraction < 1 and float(text) == 100)):
            return f"{text} %"
    return f"{100 * fraction:g} %"


def _converged(c: CellStatistics) -> str:
    """``converged/trials``, and how many of those the final check saw apart."""
    return f"{c.converged}/{c.trials}" + _apart(c)


def _apart(c: CellStatistics) -> str:
    return f" ({c.final_check_apart} seen apart)" if c.final_check_apart else ""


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
        bound = one_pixel_error_mm(float(r["focal_mm"]))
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

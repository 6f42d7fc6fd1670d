"""Jacobian estimators on a study page: paired by seed against the first, J's
error over a trial, and their figures."""

from __future__ import annotations

import dataclasses as dc
from pathlib import Path

import numpy as np

from activeeye_drake.analysis.formatting import AXIS_NAMES
from activeeye_drake.analysis.level_comparison import MIN_PAIRED_SEEDS
from activeeye_drake.analysis.pages import fidelity_level
from activeeye_drake.analysis.statistics import (AXES, record_estimator, holm_adjusted,
                                                 paired_rms_test, learns_jacobian,
                                                 record_estimator_name, record_estimator_tag,
                                                 estimators_in, primary_method)
from activeeye_drake.referee.paper import one_pixel_error_mm
from activeeye_drake.registry import jacobian_estimators
from activeeye_drake.scenario import HEADS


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


def estimator_pairs_markdown(records: list[dict], resamples: int = 10000) -> list[str]:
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
              f"{'has' if plain == 1 else 'have'} a plain 95 % interval that excludes zero).",
              ""]
    return lines


def estimator_findings_compared(dir_a: Path, a: list[dict], dir_b: Path,
                                 b: list[dict]) -> list[str]:
    """Which of the compared campaign's estimator differences these records
    confirm: each difference that holds after the correction in either,
    with its verdict in both (the same cells, estimators and axes)."""
    if len(estimators_in(a)) < 2 or len(estimators_in(b)) < 2:
        return []
    pairs_a = {(p.head, p.focal_mm, p.estimator): p for p in estimator_pairs(a)}
    pairs_b = {(p.head, p.focal_mm, p.estimator): p for p in estimator_pairs(b)}
    names = short_names(estimators_in(a + b), a + b)
    level_a, level_b = fidelity_level(dir_a, a), fidelity_level(dir_b, b)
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


JACOBIAN_TRACE_FIGURE = "fig_jacobian_trace.png"


# How many trials per estimator the J-error figure draws.
TRACED_TRIALS = 4


def jacobian_traces(records: list[dict]) -> dict[str, list[dict]]:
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


def jacobian_trace_figure(traced: dict[str, list[dict]], path: Path) -> None:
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


def jacobian_trace_markdown(records: list[dict], traced: dict[str, list[dict]]) -> list[str]:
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


def estimator_figure(estimators: dict, path: Path, records=()) -> None:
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


def estimators_legend(labels: list[str], names: dict[str, str],
                      records: list[dict]) -> list[str]:
    """The page's lines under its estimator table: each estimator's short
    name and its configuration in full, then what each is, as the estimator
    itself says (``JacobianEstimatorConfig.description``), a bullet a tag in
    campaign order (one not registered here, a plugin the report was not
    given, says so)."""
    known = {cls.__name__: cls for cls in jacobian_estimators()}
    tags = list(dict.fromkeys(record_estimator_tag(r) for r in records if learns_jacobian(r)))
    bullets = [f"- `{tag}`: {known[tag].description}" if tag in known and known[tag].description
               else f"- `{tag}` (an estimator this report does not know: give its --plugin)"
               if tag not in known else f"- `{tag}`" for tag in tags]
    return ["", "Estimators: " + "; ".join(f"{names[e]} = `{e}`" for e in labels), "",
            *bullets]

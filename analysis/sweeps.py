"""Robustness sweeps on a study page: one scenario number at several values,
each method's convergence and error at each, and their figures."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from activeeye_drake.analysis.formatting import AXIS_NAMES, converged_cell, rms_and_inside
from activeeye_drake.analysis.statistics import (AXES, CellStatistics, as_the_paper_read_them,
                                                 failure_code, group_statistics, record_estimator,
                                                 record_method, learns_jacobian,
                                                 record_estimator_tag, method_order)
from activeeye_drake.referee.paper import one_pixel_error_mm
from activeeye_drake.servo.protocol import CONTACT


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


def curve_outcome(curve, seeds: int | None = None) -> str:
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


def sweep_intro(swept: list[dict]) -> str:
    if not swept:
        return ""
    parameter = swept[0]["sweep_parameter"]
    values = sorted({float(r["sweep_value"]) for r in swept})
    focals = sorted({float(r["focal_mm"]) for r in swept})
    return (f"One number of the scenario, `{parameter}` ({parameter_label(parameter)}), takes "
            f"the values {', '.join(f'{v:g}' for v in values)}; every method runs the same "
            f"seeds at each value, final focal length {', '.join(f'{f:g}' for f in focals)} "
            "mm. No method is told of the perturbation.")


def sweep_findings(sweeps: dict) -> list[str]:
    lines = ["## Where each method leaves the bound", "",
             "Trials converged of each value's seeds, in the order of the values; in "
             "parentheses, the converged trials that ended outside the one-pixel bound on "
             "some axis (value: count), or `none inside` where none ended inside.", "",
             "| method | head | focal mm | converged |", "|---|---|---|---|"]
    seeds = max((c.trials for curves in sweeps.values() for curve in curves.values()
                 for _, c in curve), default=None)
    rows = [(method_order(label), focal, label, head, curve)
            for (_, focal), curves in sweeps.items() for (label, head), curve in curves.items()]
    for _, focal, label, head, curve in sorted(rows, key=lambda row: row[:2]):
        lines.append(f"| {label} | {head} | {focal:g} | {curve_outcome(curve, seeds)} |")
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
            groups.items(), key=lambda kv: (kv[0][0], kv[0][1], method_order(kv[0][2]),
                                            kv[0][3])):
        values = sorted({float(r["sweep_value"]) for r in group})
        curve = []
        for value in values:
            at = [x for x in group if float(x["sweep_value"]) == value]
            curve.append((value, group_statistics(at, head, focal, one_pixel_error_mm(focal))))
        out.setdefault((parameter, focal), {})[(label, head)] = curve
    return out


def sweep_figure(parameter: str, focal: float, curves: dict, path: Path) -> None:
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


def focal_length_markdown(sweeps: dict) -> str:
    """Where a sweep ran at two or more final focal lengths: per method and
    value, each axis's RMS error at the shortest and the longest, and whether
    it fell as the focal length grew (the paper's finding), so a page shows
    at which value of the swept number the finding stops holding."""
    focals = sorted({focal for _, focal in sweeps})
    if len(focals) < 2:
        return ""
    lo, hi = focals[0], focals[-1]
    lines = ["", f"## Does the error still fall from {lo:g} to {hi:g} mm?", "",
             f"Per method and value, the RMS error X / Y / Z at {lo:g} mm and at {hi:g} mm over "
             "converged trials, mm, and the axes on which it fell (the paper's finding: "
             "accuracy improves as the focal length grows).", "",
             f"| method | head | value | RMS at {lo:g} mm | RMS at {hi:g} mm | falls on |",
             "|---|---|---|---|---|---|"]
    for parameter in sorted({p for p, _ in sweeps}):
        short, long_ = sweeps.get((parameter, lo), {}), sweeps.get((parameter, hi), {})
        for (label, head) in sorted(set(short) & set(long_), key=lambda k: method_order(k[0])):
            at_hi = dict(long_[(label, head)])
            for value, a in short[(label, head)]:
                b = at_hi.get(value)
                if b is None or not (a.converged and b.converged):
                    continue
                falls = [axis for i, axis in enumerate(AXES) if b.rms_mm[i] < a.rms_mm[i]]
                lines.append(f"| {label} | {head} | {value:g} | "
                             + " / ".join(f"{x:.3f}" for x in a.rms_mm) + " | "
                             + " / ".join(f"{x:.3f}" for x in b.rms_mm) + " | "
                             + (", ".join(falls) if falls else "none") + " |")
    return "\n".join(lines) + "\n"


def paper_reading_markdown(swept: list[dict]) -> str:
    """Per method and swept value, the errors as the paper read them (by hand,
    the rounded corners touching: ``error_paper_mm``) beside the ground
    truth's, where every converged record keeps that reading."""
    read = as_the_paper_read_them(swept)
    if read is None:
        return ""
    groups: dict = {}
    for r, by_hand in zip(swept, read):
        if not r.get("converged"):
            continue
        groups.setdefault((record_method(r), float(r["focal_mm"]), float(r["sweep_value"])),
                          []).append((r["error_mm"], by_hand["error_mm"]))
    lines = ["", "## As the paper read the errors", "",
             "Per method, final focal length and value, over converged trials: the RMS error "
             "against the ground truth and as the paper scored its trials, by hand until the "
             "rounded corners touch (`error_paper_mm`, `activeeye_drake/referee/teach_pendant.py`), "
             "X / Y / Z in mm, and how many of each were inside the one-pixel bound on every "
             "axis.", "",
             "| method | focal | value | trials | RMS, ground truth | RMS, the paper's reading | "
             "inside, ground truth / the paper's reading |", "|---|---|---|---|---|---|---|"]
    for (method, focal, value), group in sorted(
            groups.items(), key=lambda kv: (method_order(kv[0][0]), kv[0][1], kv[0][2])):
        bound = one_pixel_error_mm(focal)
        cells = []
        inside = []
        for which in (0, 1):
            e = np.array([pair[which] for pair in group], float)
            cells.append(" / ".join(f"{x:.3f}" for x in np.sqrt(np.mean(e ** 2, axis=0))))
            inside.append(int(np.all(np.abs(e) <= bound, axis=1).sum()))
        lines.append(f"| {method} | {focal:g} mm | {value:g} | {len(group)} | {cells[0]} | "
                     f"{cells[1]} | {inside[0]} / {inside[1]} |")
    return "\n".join(lines) + "\n"


def validation_markdown(swept: list[dict]) -> str:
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
                                         key=lambda kv: (method_order(kv[0][0]), kv[0][1])):
        refused = [sum(v for k, v in r.get("rejected_looks", {}).items() if k != "confirmed")
                   for r in group]
        recovered = sum(1 for r in group if r.get("recoveries"))
        lines.append(f"| {method} | {value:g} | {np.median([r['looks'] for r in group]):.0f} | "
                     f"{np.mean(refused):.1f} | {recovered} of {len(group)} |")
    return "\n".join(lines) + "\n"


def goal_contact_markdown(swept: list[dict]) -> str:
    """Per method, final focal length and swept value, where any trial's disks
    touched: the trials whose disks touched in the final move as the goal has
    them (inside the one-pixel bound: converged, ``goal_contact``), and those
    that failed on contact."""
    if not any(r.get("goal_contact") or (not r.get("converged") and failure_code(r) == CONTACT)
               for r in swept):
        return ""
    groups: dict = {}
    for r in swept:
        groups.setdefault((record_method(r), float(r["focal_mm"]), float(r["sweep_value"])),
                          []).append(r)
    lines = ["", "## The goal's own contact", "",
             "Where the extrapolated corners meet at the goal (sharp corners), the disks touch in "
             "the final move: a touch that ends inside the one-pixel bound is the goal's, and the "
             "trial converged with it; one outside it is a contact failure. Per method, final "
             "focal length and value, of the trials run:", "",
             "| method | focal mm | value | touched as the goal has it | failed on contact |",
             "|---|---|---|---|---|"]
    for (method, focal, value), group in sorted(
            groups.items(), key=lambda kv: (method_order(kv[0][0]), kv[0][1], kv[0][2])):
        goal = sum(1 for r in group if r.get("converged") and r.get("goal_contact"))
        failed = sum(1 for r in group if not r.get("converged") and failure_code(r) == CONTACT)
        if goal or failed:
            lines.append(f"| {method} | {focal:g} | {value:g} | {goal} of {len(group)} | "
                         f"{failed} of {len(group)} |")
    return "\n".join(lines) + "\n"


def sweep_markdown(sweeps: dict) -> str:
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
                lines.append(f"| {label} | {head} | {value:g} | {converged_cell(c)} | "
                             f"{rms_and_inside(c)} |")
        lines.append("")
    return "\n".join(lines) + "\n"

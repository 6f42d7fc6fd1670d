"""The moving-target study's page: how the paper's method, the dynamic
Broyden estimator and IBVS (as it is and with feed-forward) hold a target
that moves, against its speed (sims/moving_target.yaml).

Reads the study's campaigns under ``--campaigns`` (``face_kinematic``,
``depth_kinematic``, ``circle_kinematic``, ``jump_kinematic`` and, where
present, ``face_gl_ideal``) and writes the page and its figure.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np

from activeeye_drake.analysis.formatting import page_text
from activeeye_drake.analysis.pages import command_line, records_provenance, written_by
from activeeye_drake.analysis.statistics import failure_code, wilson_interval

# A method holds the target at a speed where at least this share of its
# trials there acquired it and held it inside the one-pixel bound.
HELD_SHARE = 0.9
CAMPAIGNS = (("face_kinematic", "Along the target's face (world +y), kinematic level"),
             ("depth_kinematic", "In depth (world +x, towards the head), kinematic level"),
             ("circle_kinematic", "Circles of 10 mm in the plane facing the head, kinematic level"),
             ("jump_kinematic", "A 10 mm jump along the face at 12 s, kinematic level"),
             ("face_continuous_kinematic",
              "Along the face, servoing continuously (servo.continuous), kinematic level"),
             ("face_gl_ideal", "Along the face, rendered (GL, ideal motion)"))
PAPERS = "uncalibrated (Broyden)"
PREDICTING = "uncalibrated (DynamicBroyden)"


def method_label(record: dict) -> str:
    """The method as the page names it: the law, and the estimator where it learns J."""
    continuous = ", continuous" if record.get("executor") == "continuous" else ""
    if record.get("learns_jacobian"):
        return f"{record['method']} ({record.get('estimator_tag') or 'Broyden'}{continuous})"
    return record["method"] + continuous


def speed_mm_s(record: dict) -> float:
    """The target's speed in the trial, mm/s (a circle's along its path)."""
    motion = record.get("target_motion") or {}
    tag = motion.get("tag")
    if tag == "Line":
        return float(np.linalg.norm(motion["velocity_mm_s"]))
    if tag == "Circle":
        return 2.0 * math.pi * motion["radius_mm"] / motion["period_s"]
    return 0.0


def worst_ratio(record: dict) -> float | None:
    """The hold's RMS error on its worst axis over that axis's one-pixel
    bound (None where the trial never acquired the target)."""
    pursuit = record.get("pursuit")
    if not pursuit or pursuit.get("rms_mm") is None:
        return None
    return float(max(r / b for r, b in zip(pursuit["rms_mm"], record["one_pixel_bound_mm"])))


def groups(records: list[dict], keys) -> dict:
    out: dict = {}
    for r in records:
        out.setdefault(tuple(k(r) for k in keys), []).append(r)
    return dict(sorted(out.items(), key=lambda kv: tuple(str(x) if isinstance(x, str) else x
                                                        for x in kv[0])))


def _median(values) -> float | None:
    values = [v for v in values if v is not None and np.isfinite(v)]
    return float(np.median(values)) if values else None


def _shown(value, digits: int = 2) -> str:
    return "-" if value is None else f"{value:.{digits}f}"


def _failures(cell: list[dict]) -> str:
    counts: dict = {}
    for r in cell:
        if not r["converged"]:
            code = failure_code(r)
            counts[code] = counts.get(code, 0) + 1
    return ", ".join(f"{code} {n}" for code, n in sorted(counts.items(), key=lambda kv: -kv[1])
                     ) or "-"


def held_text(cell: list[dict]) -> str:
    held = sum(r["converged"] for r in cell)
    low, high = wilson_interval(held, len(cell))
    return f"{held} of {len(cell)} ({low:.0%}-{high:.0%})"


def summary_rows(records: list[dict], by_speed: bool = True) -> list[str]:
    """One row per method and speed, over every head and focal length."""
    rows = ["| method | speed, mm/s | held (95 % interval) | hold RMS / bound, median | "
            "RMS X / Y / Z over the hold, median mm | lag, median s | acquired at, median s "
            "| a look every, median s | failures |", "|---|---|---|---|---|---|---|---|---|"]
    for (method, speed), cell in groups(records, (method_label, speed_mm_s)).items():
        pursued = [r["pursuit"] for r in cell if r.get("pursuit") and r["pursuit"]["rms_mm"]]
        rms = (np.median(np.array([p["rms_mm"] for p in pursued]), axis=0) if pursued else None)
        rows.append(
            f"| {method} | {speed:.3g} | {held_text(cell)} | "
            f"{_shown(_median(worst_ratio(r) for r in cell))} | "
            f"{'-' if rms is None else ' / '.join(f'{x:.2f}' for x in rms)} | "
            f"{_shown(_median(p['lag_s'] for p in pursued), 1)} | "
            f"{_shown(_median(p['acquire_s'] for p in pursued), 1)} | "
            f"{_shown(_median(p.get('look_period_s') for p in pursued))} | {_failures(cell)} |")
    return rows


def cell_rows(records: list[dict]) -> list[str]:
    """One row per method, head, focal length and speed."""
    rows = ["| method | head | focal | speed, mm/s | held | hold RMS / bound, median | "
            "acquired at, median s | failures |", "|---|---|---|---|---|---|---|---|"]
    keys = (method_label, lambda r: r["head"], lambda r: float(r["focal_mm"]), speed_mm_s)
    for (method, head, focal, speed), cell in groups(records, keys).items():
        pursued = [r["pursuit"] for r in cell if r.get("pursuit") and r["pursuit"]["rms_mm"]]
        rows.append(f"| {method} | {head} | {focal:g} mm | {speed:.3g} | "
                    f"{sum(r['converged'] for r in cell)} of {len(cell)} | "
                    f"{_shown(_median(worst_ratio(r) for r in cell))} | "
                    f"{_shown(_median(p['acquire_s'] for p in pursued), 1)} | "
                    f"{_failures(cell)} |")
    return rows


def settled_after_jump_s(record: dict) -> float | None:
    """How long after a jump the error came back inside the one-pixel bound
    on every axis and stayed there to the hold's end, s (None: the jump did
    not fall in the hold, or the error never settled)."""
    motion, pursuit = record.get("target_motion") or {}, record.get("pursuit")
    if motion.get("tag") != "Jump" or not pursuit or pursuit.get("rms_mm") is None:
        return None
    at_s, end_s = motion["at_s"], pursuit["acquire_s"] + pursuit["held_s"]
    if not pursuit["acquire_s"] <= at_s <= end_s:
        return None
    bound = np.asarray(record["one_pixel_bound_mm"])
    path = np.array([p for p in record["pursuit_path"] if at_s <= p[0] <= end_s])
    if not len(path):
        return None
    outside = np.flatnonzero(np.any(np.abs(path[:, 1:]) > bound, axis=1))
    if not len(outside):
        return 0.0
    if outside[-1] == len(path) - 1:
        return None
    return float(path[outside[-1] + 1, 0] - at_s)


def jump_rows(records: list[dict]) -> list[str]:
    """Per method, head and focal length: how many settled after the jump, and how fast."""
    rows = ["| method | head | focal | settled inside the bound again | settling time after "
            "the jump, median s | error just after it, median max mm |",
            "|---|---|---|---|---|---|"]
    keys = (method_label, lambda r: r["head"], lambda r: float(r["focal_mm"]))
    for (method, head, focal), cell in groups(records, keys).items():
        times = [settled_after_jump_s(r) for r in cell]
        settled = [t for t in times if t is not None]
        peaks = []
        for r in cell:
            at_s = (r.get("target_motion") or {}).get("at_s", np.inf)
            after = [max(abs(x) for x in p[1:]) for p in r.get("pursuit_path") or []
                     if at_s <= p[0] <= at_s + 1.0]
            if after:
                peaks.append(max(after))
        rows.append(f"| {method} | {head} | {focal:g} mm | {len(settled)} of {len(cell)} | "
                    f"{_shown(_median(settled), 1)} | {_shown(_median(peaks), 1)} |")
    return rows


def held_up_to(records: list[dict], method: str) -> tuple[float | None, dict]:
    """The fastest swept speed up to which ``method`` holds the target (at
    that speed and every slower one, at least HELD_SHARE of its trials
    held), and the share held at each speed."""
    shares = {speed: float(np.mean([r["converged"] for r in cell]))
              for (m, speed), cell in groups(records, (method_label, speed_mm_s)).items()
              if m == method}
    fastest = None
    for speed in sorted(shares):
        if shares[speed] < HELD_SHARE:
            break
        fastest = speed
    return fastest, shares


def answer(records: list[dict], continuous: list[dict] | None = None) -> str:
    """The paper's claim answered in one sentence from the face campaign
    (and, where given, the face campaign servoing continuously)."""
    paper, paper_shares = held_up_to(records, PAPERS)
    predicting, predicting_shares = held_up_to(records, PREDICTING)

    def said(fastest, shares) -> str:
        if not shares:
            return "(not run here)"
        if fastest is None:
            return (f"not even at the slowest swept speed ({min(shares):g} mm/s: "
                    f"{shares[min(shares)]:.0%} held)")
        faster = [s for s in sorted(shares) if s > fastest]
        beyond = (f", {shares[faster[0]]:.0%} at {faster[0]:g} mm/s" if faster else
                  ", the fastest swept")
        if fastest == 0:
            return f"only while it stands still ({shares[fastest]:.0%} held{beyond})"
        return f"up to {fastest:g} mm/s ({shares[fastest]:.0%} held there{beyond})"
    sentence = (f"Along the target's face, the paper's method (Broyden's update, which "
                f"assumes a still target) acquires and holds the target inside its one-pixel "
                f"bound in at least {HELD_SHARE:.0%} of trials {said(paper, paper_shares)}; "
                f"with the target's motion predicted (the dynamic Broyden estimator) "
                f"{said(predicting, predicting_shares)}")
    if continuous:
        fastest, shares = held_up_to(continuous, method_label(continuous[0]))
        sentence += (f", and servoing continuously as well {said(fastest, shares)}")
    return sentence + "."


def figure(path: Path, campaigns: dict) -> None:
    """Share held and the hold's RMS over the bound against speed, per
    method, along the face and in depth."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.8))
    styles = {"face_kinematic": "-", "depth_kinematic": "--", "face_continuous_kinematic": ":"}
    colours = {}
    for name, style in styles.items():
        records = campaigns.get(name)
        if not records:
            continue
        for method, _ in groups(records, (method_label,)).items():
            method = method[0]
            colour = colours.setdefault(method, f"C{len(colours)}")
            cells = groups([r for r in records if method_label(r) == method], (speed_mm_s,))
            speeds = [k[0] for k in cells]
            held = [np.mean([r["converged"] for r in c]) for c in cells.values()]
            ratio = [_median(worst_ratio(r) for r in c) for c in cells.values()]
            axes[0].plot(speeds, held, style, marker="o", color=colour)
            axes[1].plot(speeds, [np.nan if v is None else v for v in ratio], style,
                         marker="o", color=colour)
    axes[0].axhline(HELD_SHARE, color="grey", lw=0.8, ls=":")
    axes[0].set(xlabel="target speed, mm/s", ylabel="share of trials held",
                title="Acquired and held inside the one-pixel bound", ylim=(-0.03, 1.03))
    axes[1].axhline(1.0, color="grey", lw=0.8, ls=":")
    axes[1].set(xlabel="target speed, mm/s",
                ylabel="hold RMS / one-pixel bound, worst axis (median)",
                title="The pursuit error (trials that acquired)", yscale="log")
    from matplotlib.lines import Line2D
    handles = [Line2D([], [], color=c, marker="o", label=m) for m, c in colours.items()]
    handles += [Line2D([], [], color="k", ls=styles[n], label=label) for n, label in (
        ("face_kinematic", "along the face"), ("depth_kinematic", "in depth"),
        ("face_continuous_kinematic", "along the face, continuous")) if n in campaigns]
    fig.legend(handles=handles, loc="lower center", ncol=4, fontsize=8, frameon=False)
    for ax in axes:
        ax.grid(alpha=0.3)
    fig.tight_layout(rect=(0, 0.12, 1, 1))
    fig.savefig(path, dpi=110)
    plt.close(fig)


def page(command: str, figure_name: str, root: Path, campaigns: dict) -> str:
    lines = ["# A moving target", "", written_by(command), "",
             "The paper's target stands still; its conclusion says the method suits real-time "
             "visual feedback. Here the target moves (`target_motion`), and the task is to "
             "acquire it and hold the reference corner at the approach point (the servo's goal "
             "before its blind final move) against it for `trial.pursuit_s` = 10 s, then make "
             "the final move against where the target is predicted to be. A trial is *held* "
             "when it acquired the target and the ground-truth error's RMS over the hold lies "
             "inside the one-pixel bound on every axis (else `not_held`, or the failure that "
             "ended it first). The methods: the paper's uncalibrated law with Broyden's update, "
             "which assumes a still target; the same law with the dynamic Broyden estimator "
             "(`!DynamicBroyden`, Piepmeier, McMurray and Lipkin 2004: each step's image change "
             "less the target's own image motion, and that motion predicted over the loop's "
             "period in every step, in look validation and in the final move); IBVS on a "
             "calibration as it is, and with the target's triangulated velocity fed forward "
             "(`!Ibvs {feed_forward: true}`), static head only; and the dynamic Broyden law "
             "servoing continuously (`servo.continuous`: a look 0.1 s after each step's "
             "command, the arm still moving, instead of settling first). Speeds 0-10 mm/s; 30 "
             "seeds a cell; static and fixating heads; 25 and 45 mm. The lag is the shift "
             "that best lays the held point's path on the target's; the acquisition time is "
             "when the hold began; the look period is the hold's time over its looks "
             "(recorded by the campaigns made since it was: `-` where a campaign predates "
             "it).", ""]
    if "face_kinematic" in campaigns:
        lines += ["## The answer", "", answer(campaigns["face_kinematic"],
                                              campaigns.get("face_continuous_kinematic")), ""]
    lines += [f"![pursuit against speed]({figure_name})", ""]
    for name, title in CAMPAIGNS:
        records = campaigns.get(name)
        if not records:
            continue
        lines += [f"## {title}", "", records_provenance(root / name, records), "",
                  *summary_rows(records), ""]
        if name == "jump_kinematic":
            lines += ["A hold that takes a 10 mm step cannot keep its RMS inside the bound "
                      "(the step alone is several bounds for as long as the servo takes to "
                      "catch up); what a jump asks is how fast the servo settles again: the "
                      "time from the jump until the error is back inside the one-pixel bound "
                      "on every axis for the rest of the hold.", "", *jump_rows(records), ""]
        lines += ["<details><summary>Every cell</summary>", "", *cell_rows(records), "",
                  "</details>", ""]
    lines += ["## Reading it", "",
              "The look-and-move loop takes one look per move (the arm's move, its settling and "
              "the tracker's latency); a law that assumes a still target aims each step at "
              "where the target was, so it trails the target by about the speed times that "
              "period over its gain, and its stall check (`no_progress`) ends it where the "
              "error stops falling. The predicting laws carry the target's measured motion "
              "over the period. What is left is the prediction's own error and, at speed, the "
              "target leaving a static head's view.", ""]
    return "\n".join(lines)


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("docs/moving_target.md"))
    parser.add_argument("--campaigns", type=Path, default=Path("docs/moving_target"))
    args = parser.parse_args(argv)
    from activeeye_drake.campaigns.results import RESULTS_FILE, read_results
    campaigns = {name: read_results(args.campaigns / name / RESULTS_FILE)
                 for name, _ in CAMPAIGNS if (args.campaigns / name / RESULTS_FILE).exists()}
    picture = args.out.with_suffix(".png")
    figure(picture, campaigns)
    text = page(command_line("python -m activeeye_drake.analysis.moving_target", argv),
                picture.name, args.campaigns, campaigns)
    args.out.write_text(page_text(text))
    print(f"wrote {args.out} and {picture}")


if __name__ == "__main__":
    main()

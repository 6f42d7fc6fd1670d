"""The final error's budget, predicted from first principles, beside the
paper campaign's measurement.

The last move is ``dF = J^-1 u`` with visual feedback off, from the look in
which the servo converged. With ``u = J_true (T - F) + n`` the error left is

    e = F + dF - T = (J^-1 J_true - I)(T - F) + J^-1 n

so, per world axis (X depth, Y lateral, Z vertical), the terms are:

* **tracker noise**: ``n`` from the tracker's measured sigma per corner
  coordinate (``perception.error_model``, measured on rendered views by
  ``analysis/benchmarks/tracking_accuracy.py``), carried into u by the
  pseudo-image's derivatives with respect to the four corners (eq. 1, at
  the trial's geometry), then through ``J^-1``;
* **tracker bias**: the same with the model's mean corner errors (the target's
  and the reference's differ, so they do not cancel in u), a systematic term;
* **offset removal**: ``T - F`` is the approach offset (1.5 mm above the
  target) when the servo converges, removed with a J a few per cent wrong
  (the trial's own final estimate against the ground truth);
* **quantisation**: the arm is taken as settled within
  ``servo.settle_position_m`` of its command (by its joint sensing), at the
  converged look and at the end: a uniform ball of that radius twice
  (per-axis sigma R/sqrt(5) each). The image's own quantisation (the
  sensor integrates each pixel on an s x s grid, s = window_oversampling, so
  a straight edge's position is known to 1/s px: sigma 1/(s sqrt 12)) is
  part of the tracker's measured sigma, and printed beside it, not added.

The geometry (J_true, the corners' pixels, the trial's J) comes from seeded
trials at the projected level, read at their end; the prediction uses no
measured final error. The measurement is the campaign's records.

    python -m activeeye_drake.analysis.error_budget [--seeds 10] \\
        [--records docs/campaign/trials.jsonl] [--page docs/error_budget.md] \\
        [--sigma-px 45:0.102,0.046,0.082,0.033 ...]
"""

from __future__ import annotations

import argparse
import dataclasses as dc
import json
from pathlib import Path

import numpy as np

from activeeye_drake.analysis.statistics import learns_jacobian
from activeeye_drake.rig.pseudo_image import compute_pseudo_image

AXES = ("X", "Y", "Z")
CAMERAS = ("left_camera", "right_camera")
# The order of the eight corner coordinates the sensitivity is taken over.
CORNERS = (("left_camera", "target"), ("left_camera", "reference"),
           ("right_camera", "target"), ("right_camera", "reference"))


# ---- the maths -----------------------------------------------------------

def pseudo_image_sensitivity(corners_px: dict, method: str = "paper",
                             min_abs_v_px: float = 0.0, step_px: float = 1e-3) -> np.ndarray:
    """d u / d (corner coordinates), (3, 8): central differences of the
    pseudo-image over the centred corner pixels ``corners_px[(camera, disk)]``
    in the order of CORNERS, (u, v) each."""
    base = [np.asarray(corners_px[key], float) for key in CORNERS]
    G = np.zeros((3, 8))
    for i in range(8):
        shifted = []
        for sign in (1.0, -1.0):
            points = [p.copy() for p in base]
            points[i // 2][i % 2] += sign * step_px
            shifted.append(compute_pseudo_image(*points, method=method,
                                                min_abs_v_px=min_abs_v_px).u)
        G[:, i] = (shifted[0] - shifted[1]) / (2.0 * step_px)
    return G


def corner_statistics(error_model) -> tuple[np.ndarray, np.ndarray]:
    """The tracker's per-coordinate mean and sigma, (8,) each, in CORNERS
    order, from a TrackerErrorModel."""
    by_disk = dict(target=error_model.target, reference=error_model.reference)
    mean = np.concatenate([np.asarray(by_disk[disk].bias_px, float) for _, disk in CORNERS])
    sigma = np.concatenate([np.asarray(by_disk[disk].sigma_px, float) for _, disk in CORNERS])
    return mean, sigma


def tracker_terms(J: np.ndarray, G: np.ndarray, mean_px: np.ndarray,
                  sigma_px: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The final error's covariance from independent corner noise, (3, 3) m^2,
    and its systematic part from the corners' mean errors, (3,) m: the noise
    enters u as ``n = G c`` and the final move as ``J^-1 n``."""
    J_inv = np.linalg.inv(J)
    M = J_inv @ G
    return M @ np.diag(sigma_px ** 2) @ M.T, M @ mean_px


def offset_removal_error(J: np.ndarray, J_true: np.ndarray, offset_m: np.ndarray) -> np.ndarray:
    """``(J^-1 J_true - I) (T - F)`` with ``T - F`` the approach offset, m."""
    return (np.linalg.inv(J) @ J_true - np.eye(3)) @ np.asarray(offset_m, float)


def settle_sigma_m(radius_m: float, times: int = 2) -> float:
    """Per-axis sigma of ``times`` independent positions uniform in a ball of
    ``radius_m`` (each has variance R^2/5 per axis)."""
    return float(np.sqrt(times / 5.0) * radius_m)


def sampling_quantisation_px(oversampling: int) -> float:
    """Sigma of a straight edge's position when a pixel is integrated on an
    s x s grid of point samples: uniform over 1/s px."""
    return 1.0 / (oversampling * np.sqrt(12.0))


@dc.dataclass
class CellBudget:
    head: str
    focal_mm: float
    trials: int
    # Per axis, mm: RMS of each term over the trials, and of their sum
    # (the noise's variance plus the squared systematic parts, per trial).
    noise_mm: np.ndarray
    bias_mm: np.ndarray
    offset_mm: np.ndarray
    quantisation_mm: np.ndarray
    predicted_rms_mm: np.ndarray
    median_jacobian_error: float


def cell_budget(head: str, focal_mm: float, geometries: list[dict], mean_px, sigma_px,
                offset_m, settle_radius_m: float) -> CellBudget:
    """The budget of one cell from each trial's end geometry (J, J_true, G)."""
    noise_var, bias_sq, offset_sq, total = [], [], [], []
    q_var = settle_sigma_m(settle_radius_m) ** 2
    for g in geometries:
        cov, bias = tracker_terms(g["J"], g["G"], mean_px, sigma_px)
        offset = offset_removal_error(g["J"], g["J_true"], offset_m)
        noise_var.append(np.diag(cov))
        bias_sq.append(bias ** 2)
        offset_sq.append(offset ** 2)
        total.append(np.diag(cov) + (bias + offset) ** 2 + q_var)
    mm = lambda v: 1000.0 * np.sqrt(np.mean(v, axis=0))  # noqa: E731
    return CellBudget(
        head=head, focal_mm=focal_mm, trials=len(geometries), noise_mm=mm(noise_var),
        bias_mm=mm(bias_sq), offset_mm=mm(offset_sq),
        quantisation_mm=np.full(3, 1000.0 * np.sqrt(q_var)), predicted_rms_mm=mm(total),
        median_jacobian_error=float(np.median([
            np.linalg.norm(g["J"] - g["J_true"]) / np.linalg.norm(g["J_true"])
            for g in geometries])))


def measured_rms_mm(records: list[dict], head: str, focal_mm: float) -> tuple[np.ndarray, int]:
    """RMS per axis of the converged uncalibrated trials of one cell, mm."""
    errors = [r["error_mm"] for r in records
              if learns_jacobian(r) and r["converged"]
              and r.get("head", "fixating" if r["fixate"] else "static") == head
              and abs(r["focal_mm"] - focal_mm) < 1e-9]
    if not errors:
        return np.full(3, np.nan), 0
    return np.sqrt(np.mean(np.square(errors), axis=0)), len(errors)


# ---- the trials that give the geometry ---------------------------------

def end_geometry(trial, context) -> dict:
    """J (the trial's final estimate), J_true and G where the corners are."""
    from activeeye_drake.referee.ground_truth import frame_pixel, true_jacobian
    from activeeye_drake.trial import supervisor_memory

    rig = trial.rig
    corners = {(camera, disk): frame_pixel(rig, context, camera, f"{disk}_corner")
               for camera, disk in CORNERS}
    summary = trial.controller.summary(supervisor_memory(trial, context).controller)
    perception = trial.scenario.perception
    return dict(J=summary.J, J_true=true_jacobian(rig, context),
                G=pseudo_image_sensitivity(corners, perception.rsd_method))


def budget_geometries(focal_mm: float, fixate: bool, seeds: int) -> tuple[list[dict], object]:
    """Runs ``seeds`` projected trials of the paper's cell; the end geometry
    of each converged one."""
    from activeeye_drake.scenario import load_scenario
    from activeeye_drake.trial import build_trial, run_trial, supervisor_memory

    scenario = load_scenario(None, "{sensor: {fidelity: projected}}",
                             f"{{servo: {{final_focal_length_mm: {focal_mm}, "
                             f"fixate: {str(fixate).lower()}}}}}")
    trial = build_trial(scenario)
    geometries = []
    for seed in range(seeds):
        seen = {}

        def at_end(trial, context):
            if supervisor_memory(trial, context).finished:
                seen["geometry"] = end_geometry(trial, context)

        record = run_trial(trial, seed, during=at_end)
        if record["converged"] and "geometry" in seen:
            geometries.append(seen["geometry"])
    return geometries, scenario


# ---- the table ---------------------------------------------------------

def _axes(v, digits=3) -> str:
    return " / ".join(f"{x:.{digits}f}" for x in v)


def budget_markdown(rows: list[tuple[CellBudget, dict]], sigma_px, oversampling: int) -> str:
    lines = [
        "| head | focal | trials | tracker noise | tracker bias | offset removal | "
        "quantisation | predicted RMS | " + " | ".join(f"measured RMS ({name})" for name in rows[0][1])
        + " | median J error |",
        "|---|---|---|---|---|---|---|---|" + "---|" * len(rows[0][1]) + "---|"]
    for budget, measured in rows:
        cells = [f"{_axes(rms)} (n={n})" + (
            "" if not np.all(np.isfinite(rms)) else
            " " + _off_flags(budget.predicted_rms_mm, rms)) for rms, n in measured.values()]
        lines.append(
            f"| {budget.head} | {budget.focal_mm:g} mm | {budget.trials} | "
            f"{_axes(budget.noise_mm)} | {_axes(budget.bias_mm)} | {_axes(budget.offset_mm)} | "
            f"{_axes(budget.quantisation_mm)} | **{_axes(budget.predicted_rms_mm)}** | "
            + " | ".join(cells) + f" | {budget.median_jacobian_error:.3f} |")
    q = sampling_quantisation_px(oversampling)
    lines += ["", "Per axis X / Y / Z, mm. A `!` marks an axis where the prediction "
              "is more than 30 % off the measurement.",
              f"The image's sampling quantisation (s = {oversampling}): sigma "
              f"{q:.3f} px per edge, against the tracker's measured sigma "
              f"{_axes(sigma_px[:2])} px (target u / v) and {_axes(sigma_px[2:4])} px "
              "(reference): part of the measured sigma, not added."]
    return "\n".join(lines)


def _off_flags(predicted: np.ndarray, measured: np.ndarray) -> str:
    off = np.abs(predicted - measured) > 0.3 * measured
    return "[" + "".join("!" if o else "." for o in off) + "]"


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=10,
                        help="projected trials per cell that give the geometry")
    parser.add_argument("--records", action="append", default=[],
                        help="campaign trials.jsonl to compare with (repeatable; "
                             "default docs/campaign and docs/campaign_projected)")
    parser.add_argument("--sigma-px", action="append", default=[], metavar="FOCAL:TU,TV,RU,RV",
                        help="at this final focal length, the tracker's sigma per corner "
                             "coordinate (target u, v, reference u, v, px) instead of the "
                             "error model's (e.g. measured at the trials' final looks)")
    parser.add_argument("--page", type=Path, help="also write the error budget's page here")
    args = parser.parse_args(argv)
    record_files = [Path(p) for p in args.records] or [
        Path("docs/campaign/trials.jsonl"), Path("docs/campaign_projected/trials.jsonl")]
    measured_sets = {}
    for path in record_files:
        if not path.is_file():
            parser.exit(2, f"error_budget: no records at {path}\n")
        measured_sets[path.parent.name] = [json.loads(line) for line in path.open() if line.strip()]
    sigma_at = {}
    for text in args.sigma_px:
        try:
            focal_text, values = text.split(":")
            tu, tv, ru, rv = (float(v) for v in values.split(","))
        except ValueError:
            parser.exit(2, f"error_budget: --sigma-px {text!r} is not FOCAL:TU,TV,RU,RV\n")
        sigma_at[float(focal_text)] = np.array([tu, tv, ru, rv] * 2)
    rows = []
    scenario = None
    for head, fixate in (("static", False), ("fixating", True)):
        for focal in (25.0, 35.0, 45.0):
            geometries, scenario = budget_geometries(focal, fixate, args.seeds)
            servo = scenario.servo
            mean_px, sigma_px = corner_statistics(scenario.perception.error_model)
            sigma_px = sigma_at.get(focal, sigma_px)
            budget = cell_budget(head, focal, geometries, mean_px, sigma_px,
                                 [0.0, 0.0, servo.approach_offset_m], servo.settle_position_m)
            measured = {name: measured_rms_mm(records, head, focal)
                        for name, records in measured_sets.items()}
            rows.append((budget, measured))
            print(f"{head:8s} {focal:4.0f} mm  predicted {_axes(budget.predicted_rms_mm)}  "
                  + "  ".join(f"{name} {_axes(rms)}" for name, (rms, _) in measured.items()),
                  flush=True)
    _, sigma_px = corner_statistics(scenario.perception.error_model)
    table = budget_markdown(rows, sigma_px, scenario.sensor.window_oversampling)
    print(table)
    if args.page:
        from activeeye_drake.analysis.pages import command_line
        args.page.write_text(budget_page(
            command_line("python -m activeeye_drake.analysis.error_budget", argv), rows, table,
            args.seeds))
        print(f"wrote {args.page}")


def budget_page(command: str, rows: list[tuple[CellBudget, dict]], table: str,
                seeds: int) -> str:
    """The error budget's page: what each term is, the table, and what it
    says (the largest term per axis; where the prediction and the
    measurement agree within 30 %)."""
    from activeeye_drake.analysis.pages import written_by
    terms = ("tracker noise", "tracker bias", "offset removal", "quantisation")
    largest = []
    for i, axis in enumerate(AXES):
        totals = [sum(getattr(b, f)[i] ** 2 for b, _ in rows)
                  for f in ("noise_mm", "bias_mm", "offset_mm", "quantisation_mm")]
        largest.append(f"{axis}: {terms[int(np.argmax(totals))]}")
    agreement = []
    for name in rows[0][1]:
        pairs = [(b.predicted_rms_mm, m[name][0]) for b, m in rows]
        within = sum(int(abs(p[i] - q[i]) <= 0.3 * q[i]) for p, q in pairs for i in range(3)
                     if np.isfinite(q[i]))
        agreement.append(f"{name}: {within} of {3 * len(pairs)}")
    lines = ["# Error budget", "", written_by(command), "",
             "The final error per axis predicted from first principles, beside the paper "
             "campaign's measured RMS. The last move is `dF = J^-1 u` with visual feedback "
             "off, from the look in which the servo converged; with `u = J_true (T - F) + n` "
             "the error left is `e = (J^-1 J_true - I)(T - F) + J^-1 n`. The terms:", "",
             "- **tracker noise**: `n` from the tracker's sigma per corner coordinate "
             "(`perception.error_model`, measured over random rendered views by "
             "`analysis/benchmarks/tracking_accuracy.py`), carried into u by eq. (1)'s "
             "derivatives with respect to the four corners at the trial's geometry, then "
             "through `J^-1`;",
             "- **tracker bias**: the same with the model's mean corner errors (the target's "
             "and the reference's differ, so they do not cancel);",
             "- **offset removal**: `T - F` is the approach offset when the servo converges, "
             "removed with the trial's own J (its error against the ground truth in the last "
             "column);",
             "- **quantisation**: the arm counts as settled within `servo.settle_position_m` of "
             "its command, at the converged look and at the end. The image's own quantisation "
             "is inside the tracker's measured sigma (below the table), not added.", "",
             f"The geometry (J_true, the corners' pixels, the trial's J) comes from {seeds} "
             "seeded projected trials a cell, read at their end; no measured final error "
             "enters the prediction.", "", table, "",
             f"The largest term, over the cells: {'; '.join(largest)}. Axes where the "
             f"prediction is within 30 % of the measurement: {'; '.join(agreement)}."]
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    main()

"""Campaign statistics, as the paper reports them (its Figs. 3-6)."""

from __future__ import annotations

import dataclasses as dc

import numpy as np

from activeeye_drake.referee.paper import final_check, one_pixel_error_mm
from activeeye_drake.scenario import HEADS, default_method, method_names

AXES = ("X", "Y", "Z")


@dc.dataclass(frozen=True)
class CellStatistics:
    """One cell of the grid (head mode, final focal length), per axis X/Y/Z."""

    head: str
    focal_mm: float
    trials: int
    converged: int
    # Over converged trials, mm, each (3,): the largest overshoot (>= 0), the
    # largest negative error (<= 0), the mean and the sample standard deviation.
    max_positive_mm: np.ndarray
    max_negative_mm: np.ndarray
    mean_mm: np.ndarray
    std_mm: np.ndarray
    rms_mm: np.ndarray
    mean_iterations: float
    # Fraction of converged trials inside the one-pixel bound, per axis.
    inside_bound: np.ndarray
    # Over converged trials: mean looks, and the median of the final
    # |J_estimated - J_true| / |J_true| (NaN where the records have none).
    mean_looks: float = float("nan")
    median_jacobian_error: float = float("nan")
    # Converged trials outside the bound on at least one axis.
    outside_bound: int = 0
    # Converged trials whose look after the final move saw the corners
    # apart beyond one pixel (paper.final_check): not clean convergence.
    final_check_apart: int = 0

    @property
    def convergence_rate(self) -> float:
        return self.converged / self.trials if self.trials else float("nan")


def error_statistics(errors_mm: np.ndarray) -> dict:
    """Per-axis statistics of (N, 3) errors: largest positive (0 if none is),
    largest negative (0 if none is), mean, sample standard deviation (ddof 1;
    NaN for fewer than 2) and RMS."""
    e = np.asarray(errors_mm, float).reshape(-1, 3)
    if len(e) == 0:
        nan = np.full(3, np.nan)
        return dict(max_positive_mm=nan, max_negative_mm=nan, mean_mm=nan, std_mm=nan,
                    rms_mm=nan)
    return dict(max_positive_mm=np.maximum(e.max(axis=0), 0.0),
                max_negative_mm=np.minimum(e.min(axis=0), 0.0),
                mean_mm=e.mean(axis=0),
                std_mm=e.std(axis=0, ddof=1) if len(e) > 1 else np.full(3, np.nan),
                rms_mm=np.sqrt(np.mean(e ** 2, axis=0)))


def record_estimator(record: dict) -> str:
    """The Jacobian estimator a campaign record ran, as its campaign labels it
    (its config, e.g. ``Rls(forgetting=0.9, min_step_m=0.0015)``)."""
    return record.get("estimator_config") or record.get("estimator") or ""


def record_estimator_name(record: dict) -> str:
    """What pages call a record's estimator: the name its trial recorded
    (``scenario.estimator_name``: its tag, and the fields set away from
    their defaults); for records made before trials recorded it, its tag."""
    return record.get("estimator_name") or record_estimator_tag(record)


def record_estimator_tag(record: dict) -> str:
    """A record's estimator by its YAML tag alone (``Rls``), as the record
    names it; records made before they did carry it as their label's start,
    the one place a label is read back ("" for a law with no estimator)."""
    if "estimator_tag" in record:
        return record["estimator_tag"] or ""
    return record_estimator(record).split("(")[0]


def failure_code(record: dict) -> str:
    """A failed record's failure code (``lost_track``, ``timeout``, ...).
    Records made before failures were structured carry only the text, whose
    first word is the code."""
    failure = record.get("failure")
    if failure:
        return failure["code"]
    return record.get("reason", "").split("(")[0].split(":")[0].strip()


def record_final_check(record: dict) -> dict | None:
    """A converged record's final check (None for a failed one); records
    made before trials kept it get it from their ``final_u``, the same look."""
    if not record.get("converged"):
        return None
    return record.get("final_check") or final_check(record.get("final_u"))


def seen_apart(record: dict) -> bool:
    """A converged trial whose final check saw the corners apart."""
    check = record_final_check(record)
    return bool(check and check["apart"])


def as_the_paper_read_them(records: list[dict]) -> list[dict] | None:
    """The records with each converged one's error replaced by the paper's
    reading of it (``error_paper_mm``: by hand, the rounded corners
    touching), or None where some converged record has no such reading
    (made before it was kept) or none converged."""
    converged = [r for r in records if r.get("converged")]
    if not converged or any(r.get("error_paper_mm") is None for r in converged):
        return None
    return [dict(r, error_mm=r["error_paper_mm"]) if r.get("converged") else r for r in records]


def learns_jacobian(record: dict) -> bool:
    """Whether a record's law learns its Jacobian (estimators apply to it):
    as the record says; records made before they said it carry an estimator
    label exactly when their law learned one."""
    if "learns_jacobian" in record:
        return bool(record["learns_jacobian"])
    return bool(record.get("estimator_config"))


def record_method(record: dict) -> str:
    """The controller a campaign record ran: as it says, or (records made
    before they said) the default law, the only one there was."""
    return record.get("method") or default_method()


def cell_statistics(records: list[dict], head: str, focal_mm: float,
                    bound_mm: np.ndarray, method: str | None = None) -> CellStatistics:
    """The statistics of one (method, head, focal length) cell of
    ``records`` (``method``: by default, the default law's)."""
    method = default_method() if method is None else method
    cell = [r for r in records if r.get("head") == head and record_method(r) == method
            and abs(float(r.get("focal_mm", -1)) - focal_mm) < 1e-9]
    return group_statistics(cell, head, focal_mm, bound_mm)


def record_bound_mm(record: dict, cell_bound_mm: np.ndarray) -> np.ndarray:
    """The one-pixel bound a trial is scored against: its record's (its
    sensor's pixels at the focal length its lens ended at), or, for records
    made before they kept it, the paper's square pixel at ``final_focal_mm``,
    else the cell's."""
    if record.get("one_pixel_bound_mm") is not None:
        return np.asarray(record["one_pixel_bound_mm"], float)
    if record.get("final_focal_mm"):
        return one_pixel_error_mm(record["final_focal_mm"])
    return np.asarray(cell_bound_mm, float)


def group_statistics(cell: list[dict], head: str, focal_mm: float,
                     bound_mm: np.ndarray) -> CellStatistics:
    """The statistics of records already grouped into one cell. Each trial
    is scored against the one-pixel bound at the focal length its lens ended
    at (``final_focal_mm``, what happened), where its record says; else the
    cell's ``bound_mm``."""
    ok = [r for r in cell if r.get("converged")]
    errors = np.array([r["error_mm"] for r in ok], float).reshape(-1, 3)
    bounds = np.array([record_bound_mm(r, bound_mm) for r in ok], float).reshape(-1, 3)
    inside = (np.mean(np.abs(errors) <= bounds, axis=0) if len(errors)
              else np.full(3, np.nan))
    jacobian_errors = [r["jacobian_error"] for r in ok if r.get("jacobian_error") is not None]
    return CellStatistics(
        head=head, focal_mm=focal_mm, trials=len(cell), converged=len(ok),
        mean_iterations=float(np.mean([r["iterations"] for r in ok])) if ok else float("nan"),
        inside_bound=inside,
        outside_bound=int(np.sum(np.any(np.abs(errors) > bounds, axis=1))) if len(errors)
        else 0,
        final_check_apart=sum(1 for r in ok if seen_apart(r)),
        mean_looks=float(np.mean([r["looks"] for r in ok if "looks" in r]))
        if any("looks" in r for r in ok) else float("nan"),
        median_jacobian_error=float(np.median(jacobian_errors)) if jacobian_errors
        else float("nan"),
        **error_statistics(errors))


def rms(values: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(values)))) if len(values) else float("nan")


def wilson_interval(successes: int, trials: int, z: float = 1.96) -> tuple[float, float]:
    """Wilson's score interval (95 % at z = 1.96) for a success rate: unlike
    the normal approximation it stays inside [0, 1] and is not empty at 0 or
    n successes."""
    if trials <= 0:
        return float("nan"), float("nan")
    p = successes / trials
    denominator = 1.0 + z * z / trials
    centre = (p + z * z / (2 * trials)) / denominator
    half = z * np.sqrt(p * (1 - p) / trials + z * z / (4 * trials * trials)) / denominator
    return float(max(0.0, centre - half)), float(min(1.0, centre + half))


def rms_interval(values, resamples: int = 2000, seed: int = 0) -> tuple[float, float]:
    """The 95 % percentile bootstrap interval of the RMS of ``values``."""
    values = np.asarray(values, float)
    if len(values) == 0:
        return float("nan"), float("nan")
    picks = np.random.default_rng(seed).integers(0, len(values), (resamples, len(values)))
    lo, hi = np.percentile(np.sqrt(np.mean(values[picks] ** 2, axis=1)), [2.5, 97.5])
    return float(lo), float(hi)


def paired_rms_test(a: np.ndarray, b: np.ndarray, resamples: int = 10000,
                    seed: int = 0) -> tuple[float, float, float, float]:
    """:func:`paired_rms_difference` and its two-sided bootstrap p-value: twice
    the smaller share of resampled differences on either side of zero (at
    least one resample's worth), for a correction over many comparisons
    (:func:`holm_adjusted`)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    if len(a) != len(b):
        raise ValueError(f"paired samples differ in length: {len(a)} and {len(b)}")
    if len(a) == 0:
        return float("nan"), float("nan"), float("nan"), float("nan")
    diffs = _resampled_rms_differences(a, b, resamples, seed)
    lo, hi = np.percentile(diffs, [2.5, 97.5])
    side = min(np.mean(diffs <= 0.0), np.mean(diffs >= 0.0))
    p = float(min(1.0, 2.0 * max(side, 1.0 / resamples)))
    return rms(b) - rms(a), float(lo), float(hi), p


def holm_adjusted(p_values) -> np.ndarray:
    """Holm's step-down adjustment of p-values for the number of comparisons
    (family-wise error): the i-th smallest is multiplied by ``m - i`` (i from
    0), and the adjusted values kept non-decreasing in that order."""
    p = np.asarray(p_values, float)
    order = np.argsort(p)
    m = len(p)
    adjusted = np.empty(m)
    running = 0.0
    for rank, index in enumerate(order):
        running = max(running, min(1.0, (m - rank) * p[index]))
        adjusted[index] = running
    return adjusted


def _resampled_rms_differences(a: np.ndarray, b: np.ndarray, resamples: int,
                               seed: int) -> np.ndarray:
    picks = np.random.default_rng(seed).integers(0, len(a), (resamples, len(a)))
    return np.sqrt(np.mean(b[picks] ** 2, axis=1)) - np.sqrt(np.mean(a[picks] ** 2, axis=1))


def paired_rms_difference(a: np.ndarray, b: np.ndarray, resamples: int = 2000,
                          seed: int = 0) -> tuple[float, float, float]:
    """``RMS(b) - RMS(a)`` of errors paired by trial (the same seed in both),
    with its 95 % percentile bootstrap interval: the pairs resampled with
    replacement ``resamples`` times."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    if len(a) != len(b):
        raise ValueError(f"paired samples differ in length: {len(a)} and {len(b)}")
    if len(a) == 0:
        return float("nan"), float("nan"), float("nan")
    diffs = _resampled_rms_differences(a, b, resamples, seed)
    lo, hi = np.percentile(diffs, [2.5, 97.5])
    return rms(b) - rms(a), float(lo), float(hi)


def method_order(label: str) -> tuple:
    """Campaign methods in the control laws' reading order (the registry's:
    the paper's first, then each calibrated law in its conditions' order); a
    sweep's ``uncalibrated <estimator>`` curves after their law's name."""
    names = method_names()
    for i, name in enumerate(names):
        if label == name or label.startswith(name + " "):
            return (i, label)
    return (len(names), label)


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
    methods = sorted({record_method(r) for r in records}, key=method_order)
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
    methods = sorted({record_method(r) for r in records}, key=method_order)
    return {m: [c for c in campaign_statistics(records, m) if c.head == "static"]
            for m in methods}


def estimator_comparison(records: list[dict]) -> dict[str, list[CellStatistics]]:
    """Per Jacobian estimator, the cells of the page's method (primary_method)."""
    method = primary_method(records)
    return {e: campaign_statistics(records, method, e) for e in estimators_in(records)}

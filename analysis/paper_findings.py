"""The paper's findings, each judged by a stated test on a campaign's records.

A finding compares cells of one campaign (25 mm against 45 mm, static against
fixating, Z against Y), and every comparison is paired: the same seeds in
both cells (or the same trials, for Z against Y). Each is a paired bootstrap
of the RMS difference (:func:`statistics.paired_rms_test`), and the p-values
of a finding's comparisons are adjusted together by Holm's method at
``LEVEL``. A finding is "reproduced" where the tests say so in the paper's
direction, "not reproduced" where they say the opposite, and "not resolved
at N seeds" otherwise, with the seeds it would take: a normal power estimate
from the observed difference and its bootstrap spread.

"Fixation has a negligible effect" is a claim of equivalence, tested as
one: the difference's 95 % interval inside ±``NEGLIGIBLE`` of the larger RMS
(negligible), or wholly outside it (not negligible).
"""

from __future__ import annotations

import dataclasses as dc
from statistics import NormalDist

import numpy as np

from activeeye_drake.analysis.formatting import percent
from activeeye_drake.analysis.statistics import (AXES, CellStatistics, campaign_statistics,
                                                 as_the_paper_read_them, estimators_in,
                                                 holm_adjusted, learns_jacobian,
                                                 paired_rms_test, primary_method,
                                                 record_estimator, record_method, rms)
from activeeye_drake.scenario import HEADS

# The family-wise level of each finding's tests, and the power asked of
# the seeds estimate.
LEVEL, POWER = 0.05, 0.8
# The bootstrap's resamples.
RESAMPLES = 10000
# "Negligible": within this fraction of the larger RMS.
NEGLIGIBLE = 0.5
TEST_NAMED = (f"paired bootstrap of the RMS difference by seed ({RESAMPLES} resamples), Holm "
              f"across the finding's comparisons at {LEVEL:g}")
# More seeds than this is said as "more than".
MOST_SEEDS = 100_000


@dc.dataclass(frozen=True)
class Comparison:
    """One paired comparison: RMS(b) - RMS(a) over ``n`` pairs, its 95 %
    interval, its p-value as adjusted with the finding's others."""

    label: str
    rms_a: float
    rms_b: float
    difference: float
    low: float
    high: float
    n: int
    p: float = float("nan")
    spread: float = float("nan")        # the bootstrap standard error

    def resolved(self) -> bool:
        return self.p < LEVEL

    def seeds_needed(self, comparisons: int) -> int | None:
        """Seeds for this difference to be resolved at LEVEL (Holm's first
        step, LEVEL / comparisons) with POWER, if it is what was observed."""
        if not (self.difference and np.isfinite(self.spread) and self.spread > 0):
            return None
        z = NormalDist().inv_cdf(1 - LEVEL / (2 * comparisons)) + NormalDist().inv_cdf(POWER)
        return int(np.ceil(self.n * (z * self.spread / abs(self.difference)) ** 2))


def paired(a: np.ndarray, b: np.ndarray, label: str) -> Comparison:
    """RMS(b) - RMS(a) of paired errors, tested (p not yet adjusted); its
    spread is the 95 % interval's half width over 1.96."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    difference, low, high, p = paired_rms_test(a, b, resamples=RESAMPLES)
    return Comparison(label, rms(a), rms(b), difference, low, high, len(a), p,
                      (high - low) / (2 * 1.96))


def holm(comparisons: list[Comparison]) -> list[Comparison]:
    """The comparisons with their p-values adjusted together (Holm)."""
    if not comparisons:
        return []
    adjusted = holm_adjusted([c.p for c in comparisons])
    return [dc.replace(c, p=float(p)) for c, p in zip(comparisons, adjusted)]


def verdict(comparisons: list[Comparison], paper_sign: int, usually: bool = False) -> str:
    """The finding's verdict from its adjusted comparisons: each resolved in
    the paper's direction (``paper_sign`` of the difference), against it, or
    not resolved. ``usually``: the finding holds in most of them."""
    m = len(comparisons)
    if not m:
        return "not tested (no paired trials)"
    ours = sum(1 for c in comparisons if c.resolved() and np.sign(c.difference) == paper_sign)
    theirs = sum(1 for c in comparisons if c.resolved() and np.sign(c.difference) == -paper_sign)
    if (usually and 2 * ours > m) or (not usually and ours == m):
        return "reproduced"
    if (usually and 2 * theirs >= m) or (not usually and theirs):
        return "not reproduced"
    needed = [n for c in comparisons if not c.resolved()
              for n in [c.seeds_needed(m)] if n is not None]
    said = (f"not resolved at {max(c.n for c in comparisons)} seeds: {ours} of {m} in the "
            f"paper's direction, {theirs} against")
    if not needed:
        return said
    return (said + f"; {seeds_text_of(max(needed))} seeds would resolve the rest, were "
            "their differences as observed")


def seeds_text_of(seeds: int) -> str:
    return f"more than {MOST_SEEDS}" if seeds > MOST_SEEDS else f"about {seeds}"


def _by_seed(records: list[dict], head: str, focal: float) -> dict[int, np.ndarray]:
    return {int(r["seed"]): np.asarray(r["error_mm"], float) for r in records
            if r.get("converged") and r.get("head") == head
            and abs(float(r["focal_mm"]) - focal) < 1e-9}


def _paired_cells(records: list[dict], a: tuple[str, float], b: tuple[str, float],
                  label: str) -> list[Comparison]:
    """Per axis, the (head, focal) cell ``a`` against ``b`` on the seeds that
    converged in both (not yet adjusted)."""
    in_a, in_b = _by_seed(records, *a), _by_seed(records, *b)
    seeds = sorted(set(in_a) & set(in_b))
    return [paired([in_a[s][i] for s in seeds], [in_b[s][i] for s in seeds], f"{label} {axis}")
            for i, axis in enumerate(AXES)]


def _shown(c: Comparison) -> str:
    return (f"{c.label} {c.rms_a:.3f} -> {c.rms_b:.3f} mm ({c.difference:+.3f} "
            f"[{c.low:+.3f}, {c.high:+.3f}], p_adj {c.p:.2g}, {c.n} pairs)")


def _primary(records: list[dict]) -> list[dict]:
    method = primary_method(records)
    mine = [r for r in records if record_method(r) == method]
    if mine and learns_jacobian(mine[0]):
        first = estimators_in(mine)[0]
        mine = [r for r in mine if record_estimator(r) == first]
    return mine


def findings(records: list[dict], cells: list[CellStatistics]) -> list[tuple[str, str, str]]:
    """(finding of the paper, verdict, evidence) for each of its claims, the
    comparisons paired by seed over ``records`` (the primary method's)."""
    records = _primary(records)
    focals = sorted({c.focal_mm for c in cells})
    heads = [h for h in HEADS if any(c.head == h for c in cells)]
    lo, hi = focals[0], focals[-1]
    out = []
    zoom = [c for head in heads for c in _paired_cells(records, (head, lo), (head, hi), head)]
    # A head with no trial converged at both focal lengths has nothing to
    # compare: it counts neither for nor against the finding.
    unpaired = sorted({c.label.split()[0] for c in zoom if not c.n}, key=heads.index)
    zoom = holm([c for c in zoom if c.n])
    out.append(("Accuracy improves as the focal length grows", verdict(zoom, -1),
                f"RMS at {lo:g} mm -> {hi:g} mm, {TEST_NAMED}: "
                + "; ".join(_shown(c) for c in zoom)
                + "".join(f"; {h} head: no seed converged at both {lo:g} and {hi:g} mm"
                          for h in unpaired)))
    if {"static", "fixating"} <= set(heads):
        gaps = [c for focal in focals for c in _paired_cells(
            records, ("static", focal), ("fixating", focal), f"{focal:g} mm") if c.n]
        margins = [NEGLIGIBLE * max(c.rms_a, c.rms_b) for c in gaps]
        inside = sum(1 for c, m in zip(gaps, margins) if -m <= c.low and c.high <= m)
        outside = sum(1 for c, m in zip(gaps, margins) if c.low > m or c.high < -m)
        said = ("reproduced" if gaps and inside == len(gaps) else "not reproduced" if outside
                else f"not resolved at {max((c.n for c in gaps), default=0)} seeds")
        out.append(("Fixation has a negligible effect", said,
                    f"fixating - static RMS, its 95 % bootstrap interval (paired by seed) "
                    f"inside ±{NEGLIGIBLE:g} x the larger RMS in {inside} of {len(gaps)} "
                    f"(focal, axis) pairs, wholly outside it in {outside}; the largest "
                    f"difference {max((abs(c.difference) for c in gaps), default=np.nan):.3f} mm"))
    for name, index, claim in (("depth (X)", [0], "Depth error within the one-pixel bound"),
                               ("lateral and vertical (Y, Z)", [1, 2],
                                "Lateral and vertical errors within the one-pixel bound "
                                "(the paper's were not: rounded corners)")):
        fractions = [c.inside_bound[i] for c in cells for i in index if c.converged]
        worst = min(fractions) if fractions else float("nan")
        out.append((claim, "yes" if worst == 1.0 else "no",
                    f"{name}: it holds where every converged trial is inside; the worst "
                    f"cell has {percent(worst)} inside"))
    vertical = []
    for c in cells:
        errors = np.array([e for e in _by_seed(records, c.head, c.focal_mm).values()]
                          ).reshape(-1, 3)
        if len(errors):
            vertical.append(paired(errors[:, 1], errors[:, 2], f"{c.head} {c.focal_mm:g} mm"))
    vertical = holm(vertical)
    if vertical:
        out.append(("Vertical error usually larger than horizontal (the paper: its arm's "
                    "inexact final move)", verdict(vertical, +1, usually=True),
                    "RMS Y -> RMS Z of the same trials, in most cells, " + TEST_NAMED
                    .replace("by seed", "by trial") + ": "
                    + "; ".join(_shown(c) for c in vertical)))
    return out


def findings_markdown(records: list[dict], cells: list[CellStatistics]) -> list[str]:
    """The paper's findings, against the ground truth and, where the records
    keep it, as the paper read its errors (the same claims, side by side)."""
    truth = findings(records, cells)
    read = as_the_paper_read_them(records)
    intro = [f"Each verdict is a stated test: {TEST_NAMED}. A finding is reproduced where "
             "its tests say so in the paper's direction, not reproduced where they say the "
             "opposite, and otherwise not resolved at the seeds run, with about the seeds "
             f"that would resolve it ({POWER:.0%} power, were the observed difference true). "
             "Within the bound is a count of trials.", ""]
    if read is None:
        return intro + (["| finding | these records | evidence |", "|---|---|---|"]
                        + [f"| {a} | **{b}** | {c} |" for a, b, c in truth])
    by_hand = findings(read, campaign_statistics(read))
    return intro + [
        "Each finding twice: scored against the ground truth (where the servo put the "
        "extrapolated corners), and as the paper scored its trials, reading the error by hand "
        "until the rounded corners touch (`error_paper_mm`, "
        "`activeeye_drake/referee/teach_pendant.py`). The reading adds nearly the same "
        "(2 - sqrt 2) r to Y and to Z, so on which of the two is larger it carries no "
        "evidence of its own: its verdict there is the ground truth's, shifted.", "",
        "| finding | ground truth | evidence | the paper's reading | evidence |",
        "|---|---|---|---|---|"] + [f"| {a} | **{b}** | {c} | **{b2}** | {c2} |"
                                    for (a, b, c), (_, b2, c2) in zip(truth, by_hand)]


def verdicts(records: list[dict]) -> tuple[dict[str, str], dict[str, str]]:
    """Each finding's verdict by its claim (without its parenthesis), against
    the ground truth and as the paper read the errors ({} where the records
    do not keep that reading)."""
    def by_claim(rs: list[dict]) -> dict[str, str]:
        return {claim.split(" (")[0]: said
                for claim, said, _ in findings(rs, campaign_statistics(rs))}
    read = as_the_paper_read_them(records)
    return by_claim(records), by_claim(read) if read is not None else {}


def short_verdict(said: str) -> str:
    """A verdict without its seeds estimate (for a table)."""
    return said.split(";")[0]


def findings_along_sweep(records: list[dict]) -> list[str]:
    """The paper's findings at each value of a swept campaign that ran more
    than one final focal length (its primary method's cells at that value),
    as a table; [] for a sweep of one focal length."""
    records = [r for r in records if r.get("sweep_parameter")]
    if not records or len({float(r["focal_mm"]) for r in records}) < 2:
        return []
    parameter = records[0]["sweep_parameter"]
    rows, vertical = [], {}
    for value in sorted({float(r["sweep_value"]) for r in records}):
        at = [r for r in records if float(r["sweep_value"]) == value]
        found, by_hand = verdicts(at)
        primary = _primary(at)
        gaps = [rms([e[2] for e in errors]) - rms([e[1] for e in errors])
                for c in campaign_statistics(at) if c.converged
                for errors in [list(_by_seed(primary, c.head, c.focal_mm).values())]]
        vertical[value] = (short_verdict(found.get(
            "Vertical error usually larger than horizontal", "not tested")), min(gaps), max(gaps))
        rows.append(
            f"| {value:g} | {short_verdict(found['Accuracy improves as the focal length grows'])} "
            f"| {short_verdict(found.get('Vertical error usually larger than horizontal', '-'))} "
            f"| {min(gaps):+.3f} to {max(gaps):+.3f} "
            f"| {by_hand.get('Lateral and vertical errors within the one-pixel bound', '-')} |")
    return [f"## The paper's findings at each value of `{parameter}`", "",
            "Each finding tested at each value as on the paper's own page "
            f"({TEST_NAMED}); RMS Z - RMS Y over the value's cells; and whether every "
            "converged trial's Y and Z errors, read by hand as the paper read them, are "
            "within the one-pixel bound.", "",
            "| value | accuracy improves with focal length | vertical above horizontal | "
            "RMS Z - RMS Y, mm | Y and Z inside the bound, by hand |",
            "|---|---|---|---|---|", *rows, "", *_cause_said(parameter, vertical)]


def _cause_said(parameter: str, vertical: dict) -> list[str]:
    """Whether the vertical-above-horizontal finding follows the swept
    value, said from the table: at 0 (the cause absent, where the sweep has
    it) against the sweep's largest value in size; it follows only where it
    is reproduced there and not at 0."""
    if 0.0 not in vertical or len(vertical) < 2:
        return []
    largest = max(vertical, key=abs)
    (at_zero, lo0, hi0), (at_most, lo, hi) = vertical[0.0], vertical[largest]
    if at_zero == "reproduced":
        needs = "on this arm the finding does not need the cause: Z is above Y without it"
    elif at_most == "reproduced":
        needs = "on this arm the finding follows the cause"
    else:
        needs = (f"the finding is reproduced at neither, so these seeds do not tell whether "
                 f"it follows `{parameter}`")
    return [f"With `{parameter}` at 0 the vertical-above-horizontal finding is {at_zero} "
            f"(RMS Z - RMS Y {lo0:+.3f} to {hi0:+.3f} mm over the cells); at {largest:g} it "
            f"is {at_most} ({lo:+.3f} to {hi:+.3f} mm): {needs}.", ""]

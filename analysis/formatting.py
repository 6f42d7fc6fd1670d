"""How study pages write numbers: signed errors, unsigned spreads, rates that
are never rounded to all or none, and the cells of their tables."""

from __future__ import annotations

import numpy as np

from activeeye_drake.analysis.statistics import CellStatistics


AXIS_NAMES = {"X": "X (depth)", "Y": "Y (lateral)", "Z": "Z (vertical)"}


def page_text(text: str) -> str:
    """``text`` as a UTF-8 page can hold it: a path's bytes that are not
    UTF-8 (read by Python as surrogates) shown as ``\\xff`` escapes."""
    return text.encode("utf-8", "surrogateescape").decode("utf-8", "backslashreplace")


def signed_mm(v) -> str:
    """A signed error, mm."""
    return "n/a" if not np.isfinite(v) else f"{v:+.3f}"


def unsigned_mm(v) -> str:
    """A spread or a magnitude (std, RMS), mm: no sign."""
    return "n/a" if not np.isfinite(v) else f"{v:.3f}"


def extreme_mm(v) -> str:
    """The largest error of one sign, mm; "-" where no error had that sign
    (the statistics hold 0 there)."""
    return "-" if np.isfinite(v) and v == 0 else signed_mm(v)


def one_decimal(value: float) -> str:
    return "n/a" if not np.isfinite(value) else f"{value:.1f}"


def percent(fraction: float) -> str:
    """A rate as a percentage, whole where that is exact enough, never
    rounded to 100 % or 0 % when it is not (299 of 300: 99.7 %)."""
    if not np.isfinite(fraction):
        return "n/a"
    for decimals in range(0, 6):
        text = f"{100 * fraction:.{decimals}f}"
        if not ((0 < fraction and float(text) == 0) or (fraction < 1 and float(text) == 100)):
            return f"{text} %"
    return f"{100 * fraction:g} %"


def rms_and_inside(c: CellStatistics) -> str:
    """``RMS X | RMS Y | RMS Z | inside X / Y / Z`` table cells."""
    inside = " / ".join(percent(v) for v in c.inside_bound)
    return " | ".join(f"{v:.3f}" for v in c.rms_mm) + f" | {inside}"


def converged_cell(c: CellStatistics) -> str:
    """``converged/trials``, and how many of those the final check saw apart."""
    return f"{c.converged}/{c.trials}" + apart_note(c)


def apart_note(c: CellStatistics) -> str:
    return f" ({c.final_check_apart} seen apart)" if c.final_check_apart else ""

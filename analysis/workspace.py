"""The workspace campaign's statistics: success and final error
against the reference's start distance (in bins) and direction, per head and
final focal length, with the one-pixel bound."""

from __future__ import annotations

import dataclasses as dc
from pathlib import Path

import numpy as np

from activeeye_drake.analysis.statistics import failure_code, rms_interval, wilson_interval
from activeeye_drake.referee.paper import one_pixel_error_mm

DISTANCE_BINS_M = (0.1, 0.2, 0.3, 0.4, 0.5)
# Horizontal directions of the start from the target, by the azimuth of
# TrialRandomization.reference_azimuth_deg (from +y, the head's right,
# towards -x: away from the head, towards the robot's base).
DIRECTIONS = ("right", "away from the head", "left", "towards the head")


def start_offset_m(record: dict) -> np.ndarray:
    """The reference corner's start minus the target corner, world frame, m."""
    return np.subtract(record["p_W_reference_start"], record["p_W_target_corner"])


def start_distance_m(record: dict) -> float:
    return float(np.linalg.norm(start_offset_m(record)))


def start_direction(record: dict) -> str:
    """The nearest of DIRECTIONS to the start's horizontal direction."""
    return _direction(start_offset_m(record))


def _direction(offset_m: np.ndarray) -> str:
    azimuth = np.degrees(np.arctan2(-offset_m[0], offset_m[1]))
    return DIRECTIONS[int(np.round(azimuth / 90.0)) % 4]


def is_workspace_campaign(records: list[dict]) -> bool:
    """Records of a campaign that started far: some trial went wide or ran
    with a fixed head."""
    return any(r.get("wide_search") or r.get("head") == "passive" for r in records)


@dc.dataclass(frozen=True)
class WorkspaceBin:
    head: str
    focal_mm: float
    low_m: float
    high_m: float
    trials: int
    converged: int
    # Over converged trials, per axis, mm: RMS and worst |error|; and how
    # many are inside the one-pixel bound on every axis.
    rms_mm: np.ndarray
    worst_mm: np.ndarray
    inside_bound: int
    # 95 % intervals: of the RMS per axis (bootstrap over the bin's converged
    # trials), (3, 2) mm.
    rms_interval_mm: np.ndarray = dc.field(default_factory=lambda: np.full((3, 2), np.nan))

    @property
    def success_rate(self) -> float:
        return self.converged / self.trials if self.trials else float("nan")

    @property
    def success_interval(self) -> tuple[float, float]:
        """Wilson's 95 % interval of the success rate."""
        return wilson_interval(self.converged, self.trials)


def _cells(records: list[dict]) -> list[tuple[str, float]]:
    order = {"static": 0, "fixating": 1, "passive": 2}
    return sorted({(r["head"], float(r["focal_mm"])) for r in records},
                  key=lambda c: (order.get(c[0], 9), c[1]))


def workspace_bins(records: list[dict], edges=DISTANCE_BINS_M) -> list[WorkspaceBin]:
    """One WorkspaceBin per (head, focal, distance bin) of the records."""
    out = []
    for head, focal in _cells(records):
        cell = [r for r in records if r["head"] == head and float(r["focal_mm"]) == focal
                and "p_W_reference_start" in r]
        bound = one_pixel_error_mm(focal)
        for low, high in zip(edges[:-1], edges[1:]):
            group = [r for r in cell if low <= start_distance_m(r) < high
                     or (high == edges[-1] and start_distance_m(r) == high)]
            errors = np.array([r["error_mm"] for r in group if r["converged"]]).reshape(-1, 3)
            rms = np.sqrt(np.mean(errors ** 2, axis=0)) if len(errors) else np.full(3, np.nan)
            worst = np.abs(errors).max(axis=0) if len(errors) else np.full(3, np.nan)
            inside = int(np.sum(np.all(np.abs(errors) <= bound, axis=1))) if len(errors) else 0
            interval = np.array([rms_interval(errors[:, i]) for i in range(3)])
            out.append(WorkspaceBin(head, focal, low, high, len(group), len(errors), rms, worst,
                                    inside, interval))
    return out


def success_by_direction(records: list[dict], head: str, focal_mm: float,
                         max_distance_m: float = 0.4) -> dict[str, tuple[int, int]]:
    """Direction -> (converged, trials) for starts out to ``max_distance_m``."""
    out = {d: [0, 0] for d in DIRECTIONS}
    for r in records:
        if r["head"] != head or float(r["focal_mm"]) != focal_mm or "p_W_reference_start" not in r:
            continue
        if start_distance_m(r) > max_distance_m:
            continue
        counts = out[start_direction(r)]
        counts[0] += int(r["converged"])
        counts[1] += 1
    return {d: tuple(c) for d, c in out.items()}


def start_draws_by_direction(records: list[dict]) -> dict[str, dict[str, int]]:
    """Direction -> {"kept", "unreachable", "touching"}: each seed's kept
    start and the starts drawn again before it, counted once per seed (every
    cell of a campaign draws the same starts for a seed). Empty for records
    without ``draws``."""
    out = {d: {"kept": 0, "unreachable": 0, "touching": 0} for d in DIRECTIONS}
    seen = set()
    for r in records:
        if "draws" not in r or "p_W_reference_start" not in r or r["seed"] in seen:
            continue
        seen.add(r["seed"])
        out[start_direction(r)]["kept"] += 1
        for rejected in r["draws"]["rejected_starts"]:
            d = np.subtract(rejected["p_W"], r["p_W_target_corner"])
            out[_direction(d)][rejected["why"]] += 1
    return out if seen else {}


def failure_reasons(records: list[dict], head: str, focal_mm: float,
                    distance_m: tuple[float, float] | None = None) -> dict[str, int]:
    """The failure reasons of a cell's trials whose start distance lies in
    ``distance_m`` (low exclusive, high inclusive), by their failure code;
    with ``distance_m`` None, of every failed trial, those with no start (a
    trial that crashed before its start was drawn) too. A trial with no
    start lies in no span."""
    counts: dict[str, int] = {}
    for r in records:
        if r["head"] != head or float(r["focal_mm"]) != focal_mm or r["converged"]:
            continue
        if distance_m is not None and not ("p_W_reference_start" in r and
                                           distance_m[0] < start_distance_m(r) <= distance_m[1]):
            continue
        name = failure_code(r)
        counts[name] = counts.get(name, 0) + 1
    return dict(sorted(counts.items(), key=lambda kv: -kv[1]))


def write_workspace_figures(bins: list[WorkspaceBin], out_dir: Path) -> list[str]:
    """fig_workspace_success.png and fig_workspace_error.png; their names."""
    import matplotlib.pyplot as plt
    cells = sorted({(b.head, b.focal_mm) for b in bins},
                   key=lambda c: ({"static": 0, "fixating": 1, "passive": 2}.get(c[0], 9), c[1]))
    fig, ax = plt.subplots(figsize=(9, 4))
    markers = "osD^vP"
    for i, (head, focal) in enumerate(cells):
        cell = [b for b in bins if (b.head, b.focal_mm) == (head, focal)]
        # Cells that coincide stay visible: each is shifted a little along x.
        x = [0.5 * (b.low_m + b.high_m) + 0.004 * (i - 0.5 * (len(cells) - 1)) for b in cell]
        rate = np.array([100 * b.success_rate for b in cell])
        interval = np.array([[100 * x for x in b.success_interval] for b in cell]).reshape(-1, 2)
        # (Wilson's bounds meet the rate at 0 and at n successes, to round-off.)
        yerr = np.maximum([rate - interval[:, 0], interval[:, 1] - rate], 0.0)
        ax.errorbar(x, rate, yerr=yerr, fmt="-",
                    marker=markers[i % len(markers)], capsize=2, label=f"{head} {focal:g} mm")
    ax.axhline(98, color="grey", ls=":", lw=1,
               label="goal: 98 % converged\n(active head, out to 0.4 m)")
    ax.set(xlabel="reference start distance from the target corner, m (bin centres)",
           ylabel="converged, % (bars: 95 % interval)", ylim=(-5, 105),
           title="Workspace: success against distance")
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    fig.tight_layout()
    fig.savefig(out_dir / "fig_workspace_success.png", dpi=110)
    plt.close(fig)

    fig, axes = plt.subplots(1, 3, figsize=(12, 4), sharex=True)
    for i, (axis_ax, name) in enumerate(zip(axes, ("X (depth)", "Y (lateral)", "Z (vertical)"))):
        for head, focal in cells:
            cell = [b for b in bins if (b.head, b.focal_mm) == (head, focal)]
            x = [0.5 * (b.low_m + b.high_m) for b in cell]
            line, = axis_ax.plot(x, [b.worst_mm[i] for b in cell], "o-",
                                 label=f"{head} {focal:g} mm worst")
            axis_ax.plot(x, [b.rms_mm[i] for b in cell], "s--", color=line.get_color(),
                         alpha=0.6, label=f"{head} {focal:g} mm RMS")
        for focal in sorted({c[1] for c in cells}):
            bound = one_pixel_error_mm(focal)[i]
            axis_ax.axhline(bound, color="grey", ls=":", lw=1)
            axis_ax.annotate(f"1 px at {focal:g} mm", (1.0, bound), xycoords=("axes fraction", "data"),
                             xytext=(-2, 2), textcoords="offset points", ha="right", va="bottom",
                             fontsize=7, color="dimgrey")
        axis_ax.set(title=name, xlabel="start distance, m", ylabel="|error|, mm")
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=4, fontsize=7)
    fig.suptitle("Workspace: final error against distance (solid: worst, dashed: RMS; "
                 "dotted: the one-pixel bound)")
    fig.tight_layout(rect=(0, 0.14, 1, 1))
    fig.savefig(out_dir / "fig_workspace_error.png", dpi=110)
    plt.close(fig)
    return ["fig_workspace_success.png", "fig_workspace_error.png"]


def workspace_markdown(records: list[dict], bins: list[WorkspaceBin]) -> str:
    lines = ["", "## Workspace", "",
             "Success and final error against the reference's start distance from the target "
             "corner (bins), per head and final focal length; `passive` is a fixed head at "
             "that focal length (no search, no zoom).", "",
             "![success](fig_workspace_success.png)", "", "![error](fig_workspace_error.png)", "",
             "The success rate's interval is Wilson's (95 %), the RMS's a bootstrap over the "
             "bin's converged trials (95 %).", "",
             "| head | focal | start distance | converged | success, 95 % | inside bound | "
             "RMS X [95 %] | RMS Y [95 %] | RMS Z [95 %] | worst X / Y / Z |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for b in bins:
        lo, hi = b.success_interval
        success = f"{100 * lo:.0f}-{100 * hi:.0f} %" if np.isfinite(lo) else "n/a"
        lines.append(
            f"| {b.head} | {b.focal_mm:g} mm | {b.low_m:.1f}-{b.high_m:.1f} m | "
            f"{b.converged}/{b.trials} | {success} | {b.inside_bound}/{b.converged} | "
            + " | ".join(f"{x:.3f} [{i[0]:.3f}, {i[1]:.3f}]" if np.isfinite(x) else "-"
                         for x, i in zip(b.rms_mm, b.rms_interval_mm)) + " | "
            + (" / ".join(f"{x:.3f}" for x in b.worst_mm) if b.converged else "-") + " |")
    lines += ["", "Out to 0.4 m, by the start's horizontal direction (converged / trials), "
              "and the failures by name, out to 0.4 m and beyond:", "",
              "| head | focal | " + " | ".join(DIRECTIONS) + " | failures out to 0.4 m | "
              "failures beyond |", "|---|---|" + "---|" * len(DIRECTIONS) + "---|---|"]
    for head, focal in _cells(records):
        by = success_by_direction(records, head, focal)
        near, far = (", ".join(f"{n} {k}" for k, n in failure_reasons(
            records, head, focal, span).items()) or "-"
            for span in ((0.0, 0.4), (0.4, float("inf"))))
        lines.append(f"| {head} | {focal:g} mm | "
                     + " | ".join(f"{c}/{n}" for c, n in by.values()) + f" | {near} | {far} |")
    no_start = [r for r in records if not r["converged"] and "p_W_reference_start" not in r]
    if no_start:
        seeds = sorted({r.get("seed") for r in no_start})
        lines += ["", f"{len(no_start)} trials (seeds {', '.join(map(str, seeds))}) have no "
                  "start, and lie in no distance bin: "
                  + "; ".join(sorted({r.get("reason", "") for r in no_start})) + "."]
    draws = start_draws_by_direction(records)
    if draws:
        lines += ["", "Starts drawn, once per seed, by direction: kept, and drawn again because "
                  "the arm cannot reach them inside the bounds it servoes in, or because the "
                  "disks would touch (so the kept starts are the directions the arm reaches):",
                  "", "| | " + " | ".join(DIRECTIONS) + " |", "|---|" + "---|" * len(DIRECTIONS)]
        for what in ("kept", "unreachable", "touching"):
            lines.append(f"| {what} | " + " | ".join(str(draws[d][what]) for d in DIRECTIONS)
                         + " |")
    return "\n".join(lines) + "\n"

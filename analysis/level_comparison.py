"""One campaign at two fidelity levels (or on two sets of seeds), compared
cell by cell on the seeds both ran, and what holds tested again."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from activeeye_drake.analysis.pages import (campaign_arm, campaign_level, fidelity_level,
                                            scenario_beyond_level)
from activeeye_drake.analysis.statistics import (record_estimator, record_method, holm_adjusted,
                                                 paired_rms_test, learns_jacobian,
                                                 record_estimator_name)
from activeeye_drake.referee.paper import one_pixel_error_mm
from activeeye_drake.scenario import HEADS


# What a comparison page calls a shipped arm.
ARM_LABELS = {"iiwa14": "IIWA", "ur5e": "UR5e"}
# Fewer pairs than this are not tested (a bootstrap of one or two pairs has
# no spread and would call any difference real).
MIN_PAIRED_SEEDS = 5


def _cell_key(r: dict, several_methods: bool, several_estimators: bool) -> tuple:
    return ((record_method(r) if several_methods else ""),
            (record_estimator_name(r) if several_estimators else ""), r["head"],
            float(r["focal_mm"]))


def _level_names(dir_a: Path, a: list[dict], dir_b: Path, b: list[dict]) -> tuple[str, str]:
    """What the page calls the two campaigns: their levels, their arms, or
    both, where that is all that tells them apart, else their directories."""
    level_a, level_b = fidelity_level(dir_a, a), fidelity_level(dir_b, b)
    arm_a, arm_b = campaign_arm(dir_a), campaign_arm(dir_b)
    beyond_a, beyond_b = scenario_beyond_level(dir_a), scenario_beyond_level(dir_b)
    for beyond in (beyond_a, beyond_b):
        if beyond is not None:
            beyond.pop("arm", None)
    if (level_a, arm_a) != (level_b, arm_b) and beyond_a == beyond_b:
        names = []
        for level, arm in ((level_a, arm_a), (level_b, arm_b)):
            parts = ([level] if level_a != level_b else []) + (
                [ARM_LABELS.get(arm, str(arm))] if arm_a != arm_b else [])
            names.append(" ".join(parts))
        return names[0], names[1]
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


def level_comparison(dir_a: Path, a: list[dict], dir_b: Path,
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
    lines = ["", f"## {name_a[:1].upper() + name_a[1:]} against {name_b}, cell by cell", "",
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
              f"correction ({plain} {'has' if plain == 1 else 'have'} a plain 95 % interval that excludes zero, where about "
              f"{0.05 * len(tests):.1f} would by chance alone).", ""]
    levels = [campaign_level(d) for d in (dir_a, dir_b)]
    if any(level is not None and level.ideal_motion for level in levels):
        rendered = all(level is not None and level.renders for level in levels)
        lines += _ideal_motion_differences(
            name_a, [r for r in a if r.get("sweep_value") is None],
            name_b, [r for r in b if r.get("sweep_value") is None], rendered)
    return "\n".join(lines) + "\n", held


def recheck_differences(held: list[tuple], dir_a: Path, a: list[dict], dir_b: Path, b: list[dict]) -> str:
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


def _ideal_motion_differences(name_a: str, a: list[dict], name_b: str, b: list[dict],
                              rendered: bool) -> list[str]:
    """What ideal motion leaves out, and how much simulated time it takes
    per trial and per stage beside the other level (medians); ``rendered``:
    both levels' trackers see rendered images."""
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
    seen = ("The cameras render the same scene on the same frame grid, but where a trial's "
            "timing differs a look is taken with the arm elsewhere, so errors of single trials "
            "differ by what that look saw." if rendered else
            "The observations come from the same error model on the same frame grid, but a "
            "frame is drawn at another frame number wherever the time a trial takes differs, "
            "so errors of single trials differ by a noise draw.")
    lines = ["### Where ideal motion differs", "",
             "Its arm stands exactly at each command once its move's profile ends: no PD "
             "servo ringing, no creep inside the settle rule, no sag; a move starts at the "
             "tick that commands it and lasts the profile's time at half the joints' speed "
             "and acceleration limits; the arm goes to the joint angles nearest its start "
             "that reach the command (differential IK's drift towards the nominal posture is "
             "absent), and the pan-tilt units and lenses follow their commands at their "
             f"rates exactly. {seen} The medians over converged trials:", "",
             f"| median | {name_a} | {name_b} |", "|---|---|---|"]
    lines += [f"| {label} | {median(a, value):.2f} | {median(b, value):.2f} |"
              for label, value in rows]
    return lines + [""]

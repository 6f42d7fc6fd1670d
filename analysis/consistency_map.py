"""Where the paper's findings hold together, over the lab arm's backlash and
repeatability: a map from campaigns of the paper's lab at the kinematic
level, one per repeatability, each sweeping the backlash.

At each (repeatability, backlash) the four findings the paper reports are
tested as on the paper's own page (:mod:`activeeye_drake.analysis.paper_findings`):

* depth inside the one-pixel bound (every converged trial, ground truth);
* lateral and vertical outside it as the paper read them (by hand, some
  converged trial outside);
* vertical above horizontal (ground truth: the hand reading adds the same
  to both);
* accuracy improving with focal length (ground truth).

    python -m activeeye_drake.analysis.consistency_map \\
        --campaigns docs/paper_lab_consistency --page docs/paper_lab_consistency.md
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from activeeye_drake.analysis.pages import command_line, scenario_tree, written_by
from activeeye_drake.analysis.paper_findings import TEST_NAMED, short_verdict, verdicts
from activeeye_drake.campaigns.provenance import read_manifest
from activeeye_drake.campaigns.results import RESULTS_FILE, read_results

FINDINGS = (
    ("depth inside", "Depth error within the one-pixel bound", False, "yes"),
    ("Y, Z outside by hand", "Lateral and vertical errors within the one-pixel bound", True,
     "no"),
    ("Z above Y", "Vertical error usually larger than horizontal", False, "reproduced"),
    ("falls with focal length", "Accuracy improves as the focal length grows", False,
     "reproduced"),
)


def findings_at(records: list[dict]) -> dict[str, str]:
    """Each of FINDINGS' verdicts for one (repeatability, backlash) cell."""
    truth, by_hand = verdicts(records)
    return {short: short_verdict((by_hand if hand else truth).get(claim, "not tested"))
            for short, claim, hand, _ in FINDINGS}


def _shown(short: str, said: str) -> str:
    """A verdict as its column asks it: "outside by hand" is the within-bound
    finding's "no"."""
    if short == "Y, Z outside by hand":
        return {"no": "yes", "yes": "no"}.get(said, said)
    return said


def arcmin(backlash_deg: float) -> str:
    return f"{backlash_deg * 60:.1f}'"


def holds(found: dict[str, str]) -> list[bool]:
    return [found[short] == wanted for short, _, _, wanted in FINDINGS]


def consistency_grid(campaigns: list[Path]) -> dict[tuple[float, float], dict[str, str]]:
    """(repeatability mm, backlash deg) -> each finding's verdict."""
    grid = {}
    for directory in campaigns:
        records = read_results(directory / RESULTS_FILE)
        effects = scenario_tree(read_manifest(directory) or {"scenario": ""}).get("arm_effects")
        repeatability = float((effects or {}).get("repeatability_mm", 0.0))
        for value in sorted({float(r["sweep_value"]) for r in records}):
            at = [r for r in records if float(r["sweep_value"]) == value]
            grid[(repeatability, value)] = findings_at(at)
    return grid


def map_figure(grid: dict, path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    reps = sorted({r for r, _ in grid})
    backs = sorted({b for _, b in grid})
    count = np.full((len(reps), len(backs)), np.nan)
    for (r, b), found in grid.items():
        count[reps.index(r), backs.index(b)] = sum(holds(found))
    fig, ax = plt.subplots(figsize=(6.4, 4.6))
    image = ax.imshow(count, origin="lower", cmap="viridis", vmin=0, vmax=len(FINDINGS),
                      aspect="auto")
    for i, r in enumerate(reps):
        for j, b in enumerate(backs):
            found = grid.get((r, b))
            if found is None:
                continue
            marks = "".join("+" if ok else "-" for ok in holds(found))
            ax.text(j, i, f"{int(count[i, j])}/{len(FINDINGS)}\n{marks}", ha="center",
                    va="center", color="white" if count[i, j] < 3 else "black", fontsize=9)
    ax.set_xticks(range(len(backs)), [arcmin(b) for b in backs])
    ax.set_yticks(range(len(reps)), [f"{r:g}" for r in reps])
    ax.set_xlabel("backlash per joint (arcmin)")
    ax.set_ylabel("ISO 9283 repeatability (mm)")
    ax.set_title("The paper's findings that hold\n(+ or -, in order: " + ", ".join(
        short for short, *_ in FINDINGS) + ")", fontsize=9)
    fig.colorbar(image, ax=ax, label="findings that hold")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def page(grid: dict, figure: str, command: str) -> str:
    reps = sorted({r for r, _ in grid})
    backs = sorted({b for _, b in grid})
    together = [(r, b) for (r, b), v in sorted(grid.items()) if all(holds(v))]
    lines = ["# Where the paper's findings hold together: the lab arm's backlash and "
             "repeatability", "", written_by(command), "",
             "The paper's lab (sims/paper_lab.yaml: its experiment, its rounded corners, joint "
             "offsets of 0.01 deg) at the kinematic level, one campaign per repeatability, "
             "each sweeping the backlash; 100 seeds a cell. At each pair the paper's four "
             "findings are tested as on its own page (" + TEST_NAMED + "): "
             + "; ".join(f"**{short}**" for short, *_ in FINDINGS) + ".", "",
             "A finding in bold holds at that pair; the map counts them.", "",
             f"![the map]({figure})", ""]
    if together:
        lines += ["All four hold together at " + ", ".join(
            f"repeatability {r:g} mm with backlash {arcmin(b)}" for r, b in together) + ".", ""]
    else:
        lines += ["At no pair of the map do all four hold together:", ""]
        for i, (short, *_) in enumerate(FINDINGS):
            where = [(r, b) for (r, b), v in sorted(grid.items()) if holds(v)[i]]
            if len(where) < len(grid):
                lines.append(f"- **{short}** holds at " + (", ".join(
                    f"{r:g} mm and {arcmin(b)}" for r, b in where) or "none") + ".")
        lines += [""]
    lines += ["| repeatability, mm | backlash | " + " | ".join(s for s, *_ in FINDINGS) + " |",
              "|---|---|" + "---|" * len(FINDINGS)]
    for r in reps:
        for b in backs:
            v = grid.get((r, b))
            if v is not None:
                lines.append(f"| {r:g} | {arcmin(b)} | " + " | ".join(
                    f"**{_shown(s, v[s])}**" if ok else _shown(s, v[s])
                    for (s, *_), ok in zip(FINDINGS, holds(v))) + " |")
    return "\n".join(lines) + "\n"


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--campaigns", type=Path, default=Path("docs/paper_lab_consistency"))
    parser.add_argument("--page", type=Path, default=Path("docs/paper_lab_consistency.md"))
    args = parser.parse_args(argv)
    campaigns = sorted(p.parent for p in args.campaigns.glob(f"*/{RESULTS_FILE}"))
    if not campaigns:
        parser.exit(2, f"consistency_map: no campaigns under {args.campaigns}\n")
    grid = consistency_grid(campaigns)
    figure = args.page.with_suffix(".png")
    map_figure(grid, figure)
    args.page.write_text(page(grid, figure.name, command_line(
        "python -m activeeye_drake.analysis.consistency_map", argv)))
    print(f"wrote {args.page} and {figure}")


if __name__ == "__main__":
    main()

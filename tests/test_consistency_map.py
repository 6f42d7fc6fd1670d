"""The consistency map: at each (repeatability, backlash) the paper's four
findings tested, and the pairs where all four hold named."""

import json

import numpy as np

from activeeye_drake.analysis.consistency_map import (FINDINGS, consistency_grid, holds,
                                                      main)


def _campaign(directory, repeatability, rng, z_over_y):
    """A swept campaign of synthetic records: errors falling with focal
    length, Z ``z_over_y`` times Y per backlash value, and a hand reading
    1.5 mm off on Y and Z."""
    directory.mkdir(parents=True)
    scenario = f"arm_effects:\n  repeatability_mm: {repeatability}\n"
    (directory / "campaign.json").write_text(json.dumps(dict(scenario=scenario)))
    lines = []
    for value, ratio in z_over_y.items():
        for seed in range(40):
            for head in ("static", "fixating"):
                for focal, scale in ((25.0, 1.0), (45.0, 0.4)):
                    e = rng.normal(0.0, [0.10, 0.05, 0.05 * ratio]) * scale
                    lines.append(json.dumps(dict(
                        seed=seed, head=head, focal_mm=focal, converged=True,
                        error_mm=e.tolist(), error_paper_mm=(e + [0, 1.5, 1.5]).tolist(),
                        iterations=5, looks=10, method="uncalibrated", estimator_config="",
                        sweep_parameter="arm_effects.backlash_deg", sweep_value=value,
                        campaign_key=["uncalibrated", "", head, focal, seed, value])))
    (directory / "trials.jsonl").write_text("\n".join(lines) + "\n")


def test_the_map_names_where_every_finding_holds(tmp_path):
    rng = np.random.default_rng(8)
    _campaign(tmp_path / "c" / "r0", 0.0, rng, {0.0: 1.0, 0.0167: 4.0})
    _campaign(tmp_path / "c" / "r1", 0.15, rng, {0.0: 4.0, 0.0167: 4.0})
    grid = consistency_grid(sorted((tmp_path / "c").iterdir()))
    assert sorted(grid) == [(0.0, 0.0), (0.0, 0.0167), (0.15, 0.0), (0.15, 0.0167)]
    # Z = Y at no backlash and no scatter: Z above Y does not hold there alone.
    assert holds(grid[(0.0, 0.0)]) == [True, True, False, True]
    assert all(holds(grid[(0.15, 0.0167)]))
    page = tmp_path / "map.md"
    main(["--campaigns", str(tmp_path / "c"), "--page", str(page)])
    text = page.read_text()
    assert "All four hold together at repeatability 0 mm with backlash 1.0'" in text
    assert (tmp_path / "map.png").stat().st_size > 10_000
    assert len(FINDINGS) == 4

import os

import pytest

os.environ.setdefault("MPLBACKEND", "Agg")

from activeeye_drake.rig_diagram import build_rig  # noqa: E402
from activeeye_drake.scenario import load_scenario  # noqa: E402


@pytest.fixture(scope="module")
def rig():
    """The default rig (sims/default.yaml), built once per test module, its
    cameras capturing every 0.1 s (they render at every frame when nothing
    asks for looks)."""
    from activeeye_drake.rig.resources import scenario_path
    return build_rig(load_scenario(scenario_path("default.yaml"),
                                   "{sensor: {frame_period_s: 0.1}}"))

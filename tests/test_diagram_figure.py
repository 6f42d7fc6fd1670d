"""`activeeye diagram`: the trial Diagram drawn by Drake's GraphViz, with the
blocks of the design card in it."""

import re
import shutil
import subprocess
import sys

import pytest

from activeeye_drake.views.diagram_figure import write_diagram_figure
from activeeye_drake.scenario import load_scenario
from activeeye_drake.trial import build_trial

# The design card's blocks, by the names the trial Diagram gives them.
BLOCKS = {
    "plant": "plant",
    "cameras": ["left_camera", "right_camera"],
    "lenses": ["left_camera.lens", "right_camera.lens"],
    "pan-tilt units": ["left_camera.pan_tilt_command_to_desired_state",
                       "right_camera.pan_tilt_command_to_desired_state"],
    "trackers": ["left_camera.tracker", "right_camera.tracker"],
    "pseudo image": "pseudo_image",
    "Jacobian estimator": "jacobian_estimator",
    "servo controller": "supervisor",
    "differential IK": "diff_ik",
}


def test_the_drawn_diagram_holds_the_design_cards_blocks(tmp_path):
    path = tmp_path / "trial.dot"
    write_diagram_figure(build_trial(load_scenario()).diagram, path)
    names = set(re.findall(r"name=([\w.]+)", path.read_text()))
    for block, expected in BLOCKS.items():
        for name in [expected] if isinstance(expected, str) else expected:
            assert name in names, f"{block}: no system {name} in the drawing"


@pytest.mark.skipif(shutil.which("dot") is None, reason="needs Graphviz's dot")
def test_the_command_draws_an_svg(tmp_path):
    path = tmp_path / "trial.svg"
    subprocess.run([sys.executable, "-m", "activeeye_drake.cli", "diagram", "--out", str(path)],
                   check=True, capture_output=True, timeout=300)
    svg = path.read_text()
    assert svg.lstrip().startswith("<?xml") and "supervisor" in svg


def test_an_unknown_picture_kind_is_one_line(tmp_path):
    result = subprocess.run([sys.executable, "-m", "activeeye_drake.cli", "diagram", "--out",
                             str(tmp_path / "trial.jpg")], capture_output=True, text=True,
                            timeout=120)
    assert result.returncode == 2 and "Traceback" not in result.stderr
    assert "a Diagram is written as .dot, .svg, .png" in result.stderr


def test_the_estimator_and_the_supervisor_are_wired_both_ways():
    """The supervisor sends learning steps to the estimator block and reads
    its model back, through ports of the Diagram."""
    trial = build_trial(load_scenario())
    estimator, supervisor = trial.jacobian_estimator, trial.supervisor
    connections = {
        (dst.get_name(), dst.get_input_port(i).get_name()):
        (src.get_name(), src.get_output_port(j).get_name())
        for (dst, i), (src, j) in trial.diagram.connection_map().items()}
    assert connections[("jacobian_estimator", "learning")] == ("supervisor", "learning")
    assert connections[("supervisor", "jacobian_model")] == ("jacobian_estimator", "model")
    for port in ("J", "condition_number", "covariance"):
        assert estimator.HasOutputPort(port)
    assert supervisor.HasInputPort("jacobian_model")


def test_the_default_drawing_is_the_trials_systems_readable_at_a_glance(tmp_path):
    """At the default depth the rig is one block, so the picture fits a
    screen's width at Graphviz's own scale; a deprecated port is named in
    words, not with a glyph the fonts lack."""
    dot = tmp_path / "trial.dot"
    subprocess.run([sys.executable, "-m", "activeeye_drake.cli", "diagram", "--out", str(dot)],
                   check=True, capture_output=True, timeout=300)
    text = dot.read_text()
    names = set(re.findall(r"name=([\w.]+)", text))
    assert {"rig", "supervisor", "diff_ik", "jacobian_estimator"} <= names
    assert "left_camera.tracker" not in names                  # inside the rig's block
    assert "\N{HEADSTONE}" not in text and "(deprecated)" in text
    if shutil.which("dot") is not None:
        png = tmp_path / "trial.png"
        subprocess.run([sys.executable, "-m", "activeeye_drake.cli", "diagram", "--out",
                        str(png)], check=True, capture_output=True, timeout=300)
        import cv2
        height, width = cv2.imread(str(png)).shape[:2]
        assert width <= 2560 and height <= 1440, (width, height)

"""The trial Diagram as a picture: Drake's GraphViz, written as .dot, or drawn
by Graphviz's ``dot`` as .svg or .png."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

from pydrake.systems.framework import Diagram

from activeeye_drake.scenario import ScenarioError

FIGURE_SUFFIXES = (".dot", ".svg", ".png")
DEPRECATED_MARK = "\N{HEADSTONE}"


def check_figure_path(path: Path) -> None:
    """Refuses, before any Diagram is built, a suffix that is not one of
    FIGURE_SUFFIXES, or a picture without Graphviz's ``dot`` to draw it."""
    suffix = path.suffix.lower()
    if suffix not in FIGURE_SUFFIXES:
        raise ScenarioError(f"--out {path}: a Diagram is written as {', '.join(FIGURE_SUFFIXES)}")
    if suffix != ".dot" and shutil.which("dot") is None:
        raise ScenarioError(f"--out {path}: drawing {suffix} needs Graphviz's dot "
                            "(apt-get install graphviz); .dot needs nothing")


def write_diagram_figure(diagram: Diagram, path: Path, max_depth: int = 2) -> None:
    """Writes ``diagram`` (its subsystems ``max_depth`` levels down) to
    ``path``, as the suffix says."""
    # Drake marks a deprecated port with a headstone emoji, a glyph Graphviz's
    # fonts here lack (drawn as a box): said in words instead.
    dot = diagram.GetGraphvizString(max_depth=max_depth).replace(DEPRECATED_MARK,
                                                                 " (deprecated)")
    path.parent.mkdir(parents=True, exist_ok=True)
    if path.suffix.lower() == ".dot":
        path.write_text(dot)
        return
    subprocess.run(["dot", f"-T{path.suffix.lower()[1:]}", "-o", str(path)], input=dot,
                   text=True, check=True, timeout=120)

"""What README and docs/ point at exists: every relative link and image
resolves, and every flag README shows is one the command line accepts."""

import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").rglob("*.md"))]
LINK = re.compile(r"!?\[[^\]]*\]\(([^)\s]+)\)")
COMMANDS = ("trial", "view", "campaign", "report", "diagram")


def relative_links(page: Path) -> list[str]:
    links = []
    for target in LINK.findall(page.read_text()):
        if re.match(r"[a-z]+:", target) or target.startswith("#"):
            continue
        links.append(target.split("#")[0])
    return links


@pytest.mark.parametrize("page", PAGES, ids=lambda p: str(p.relative_to(ROOT)))
def test_every_relative_link_and_image_resolves(page):
    missing = [t for t in relative_links(page) if not (page.parent / t).exists()]
    assert missing == [], f"{page.relative_to(ROOT)} links to {missing}"


def _help(command: str) -> str:
    return subprocess.run([sys.executable, "-m", "activeeye_drake.cli", command, "--help"],
                          capture_output=True, text=True, check=True, timeout=120).stdout


def test_every_flag_readme_shows_is_accepted():
    text = (ROOT / "README.md").read_text()
    helps = {command: _help(command) for command in COMMANDS}
    # `activeeye COMMAND ... --flag` in code spans and blocks, the flags after it.
    shown = set()
    command_line = r"activeeye (\w+)((?:(?!activeeye )[^`\n]|\n(?!\n|```))*)"
    for command, rest in re.findall(command_line, text):
        if command in COMMANDS:
            shown |= {(command, flag) for flag in re.findall(r"(--[a-z][a-z_-]*)", rest)}
    assert len(shown) > 15
    unknown = sorted((c, f) for c, f in shown if f not in helps[c] and f != "--help")
    assert unknown == [], f"README shows flags the command line does not have: {unknown}"

"""What a careless or hostile user hands the command line, each a clear line
(or a correct result), never a traceback, a screenful or a long wait: a
record edited by hand, a path that is not UTF-8, a YAML alias bomb, a grid
of a hundred million trials, a report of a campaign still running."""

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from activeeye_drake.campaigns.campaign import run_campaign
from activeeye_drake.campaigns.results import RESULTS_FILE
from activeeye_drake.scenario import load_scenario
from activeeye_drake.scenario.errors import MAX_MESSAGE_CHARS

CLI = [sys.executable, "-m", "activeeye_drake.cli"]
CELL = ("{sensor: {fidelity: %s}, "
        "campaign: {heads: [static], focal_lengths_mm: [25.0], trials_per_cell: %d}}")


def cli(*args, timeout=300):
    return subprocess.run([*CLI, *map(str, args)], capture_output=True, text=True,
                          timeout=timeout)


def said(result) -> list[str]:
    assert "Traceback" not in result.stderr, result.stderr[-3000:]
    return [line for line in result.stderr.splitlines() if line.startswith("activeeye:")]


@pytest.fixture(scope="module")
def campaign(tmp_path_factory):
    out = tmp_path_factory.mktemp("campaign") / "c"
    run_campaign(load_scenario(scenario_text=CELL % ("kinematic", 3)), out, workers=1,
                 progress=False)
    return out


def edited_copy(campaign: Path, to: Path, line: int, edit) -> Path:
    """A copy of ``campaign`` whose record on ``line`` (from 1) ``edit`` changed."""
    to.mkdir()
    (to / "campaign.json").write_bytes((campaign / "campaign.json").read_bytes())
    lines = (campaign / RESULTS_FILE).read_text().splitlines()
    record = json.loads(lines[line - 1])
    edit(record)
    lines[line - 1] = json.dumps(record)
    (to / RESULTS_FILE).write_text("\n".join(lines) + "\n")
    return to


def test_a_record_whose_seed_is_not_a_number_is_one_line_naming_its_line(campaign, tmp_path):
    bad = edited_copy(campaign, tmp_path / "c", 2,
                      lambda record: record["campaign_key"].__setitem__(4, "x"))
    result = cli("report", bad, "--out", tmp_path / "page")
    assert result.returncode == 2
    line, = said(result)
    assert f"{bad / RESULTS_FILE}: line 2: campaign key" in line and "is not a number" in line
    assert not (tmp_path / "page").exists()


def test_a_campaign_under_a_path_that_is_not_utf8_is_reported(campaign, tmp_path):
    odd = Path(os.fsdecode(bytes(tmp_path) + b"/bad\xffname"))
    odd.mkdir()
    for name in ("campaign.json", RESULTS_FILE):
        (odd / name).write_bytes((campaign / name).read_bytes())
    page = Path(os.fsdecode(bytes(tmp_path) + b"/page\xff"))
    result = subprocess.run([*CLI, "report", os.fsencode(odd), "--out", os.fsencode(page)],
                            capture_output=True, timeout=300)
    assert result.returncode == 0, result.stderr[-3000:]
    text = (page / "report.md").read_text(encoding="utf-8")       # a UTF-8 page
    assert "bad\\xffname" in text


def test_a_yaml_alias_bomb_is_a_short_line(tmp_path):
    # 300-odd bytes that expand to 9^7 strings.
    text = "campaign: {heads: [[&a0 [lol,lol,lol,lol,lol,lol,lol,lol,lol]"
    for i in range(1, 7):
        text += f", &a{i} [" + ",".join([f"*a{i - 1}"] * 9) + "]"
    text += "]]}\n"
    path = tmp_path / "bomb.yaml"
    path.write_text(text)
    assert len(text) < 400
    started = time.monotonic()
    result = cli("trial", "--scenario", path)
    assert result.returncode == 2
    line, = said(result)
    assert "campaign.heads[0] = [[" in line and len(line) < MAX_MESSAGE_CHARS + 100
    assert time.monotonic() - started < 60


def test_a_hundred_million_trials_are_refused_at_once(tmp_path):
    started = time.monotonic()
    result = cli("campaign", "--out", tmp_path / "c", "--trials", 100_000_000,
                 "--scenario_text", CELL % ("kinematic", 1))
    assert result.returncode == 2
    line, = said(result)
    assert "the campaign's grid holds up to 100000000 trials (--trials 100000000 a cell)" in line
    assert time.monotonic() - started < 30
    assert not (tmp_path / "c").exists()


def test_a_report_of_a_campaign_still_running_says_it_is_partial(tmp_path):
    out = tmp_path / "c"
    driver = subprocess.Popen([*CLI, "campaign", "--out", str(out), "--workers", "1",
                               "--scenario_text", CELL % ("projected", 40)],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        results = out / RESULTS_FILE
        deadline = time.time() + 240
        while time.time() < deadline and not (results.exists()
                                               and results.read_text().count("\n") >= 2):
            time.sleep(0.2)
        result = cli("report", out, "--out", tmp_path / "page")
        running = driver.poll() is None
    finally:
        driver.kill()
        driver.wait()
    assert running and result.returncode == 0, result.stderr
    note, = said(result)
    assert note.startswith(f"activeeye: {out} is still being written by a campaign (pid "
                           f"{driver.pid} on ")
    page = (tmp_path / "page" / "report.md").read_text()
    assert "**The campaign was still running when this page was written**" in page
    # Once it has stopped, the page is the campaign's, without the note.
    again = cli("report", out, "--out", tmp_path / "page2")
    assert again.returncode == 0 and said(again) == []
    assert "still running" not in (tmp_path / "page2" / "report.md").read_text()


def test_a_record_whose_seed_field_was_edited_is_one_line(campaign, tmp_path):
    bad = edited_copy(campaign, tmp_path / "c", 3, lambda record: record.update(seed="x"))
    result = cli("report", bad, "--out", tmp_path / "page")
    assert result.returncode == 2
    line, = said(result)
    assert f"{bad / RESULTS_FILE}: line 3: seed = \"x\" is not its campaign key's (2)" in line

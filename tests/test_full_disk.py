"""A disk that fills: every file a campaign or report writes is left whole
(the old or the new), the user is told in one line where and how much room
was needed, and the same command resumes once there is room.

The disk is filled by a budget of bytes on durable_files' one writing
function (in the process under test, or in a campaign's driver through a
plugin file), and by an ENOSPC from matplotlib for the report; a real small
file system needs root to mount."""

import errno
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

import activeeye_drake.durable_files as durable_files
from activeeye_drake.campaigns.campaign import run_campaign
from activeeye_drake.campaigns.campaign_lock import CampaignLock
from activeeye_drake.campaigns.provenance import MANIFEST_FILE
from activeeye_drake.campaigns.results import RESULTS_FILE, append_record, read_results
from activeeye_drake.durable_files import DiskFull, append_whole, replace_whole
from activeeye_drake.scenario import load_scenario

CELL = ("{sensor: {fidelity: kinematic}, "
        "campaign: {heads: [static], focal_lengths_mm: [25.0], trials_per_cell: %d}}")

# Installed in a campaign's driver: writes to trials.jsonl find room for
# ACTIVEEYE_TEST_ROOM_BYTES bytes in all (unset: all the room there is).
ROOM_PLUGIN = '''
import errno, os
import activeeye_drake.durable_files as durable_files

_room = os.environ.get("ACTIVEEYE_TEST_ROOM_BYTES")
if _room is not None:
    _left = [int(_room)]
    _write_all = durable_files._write_all

    def _budgeted(fd, data):
        if os.readlink(f"/proc/self/fd/{fd}").endswith("trials.jsonl"):
            if len(data) > _left[0]:
                os.write(fd, bytes(data[:_left[0]]))   # part of a line, as a disk would
                _left[0] = 0
                raise OSError(errno.ENOSPC, "No space left on device")
            _left[0] -= len(data)
        _write_all(fd, data)

    durable_files._write_all = _budgeted
'''


def no_room_after(monkeypatch, n_bytes: int) -> None:
    """Every write in this process finds room for ``n_bytes`` in all."""
    left = [n_bytes]
    write_all = durable_files._write_all

    def budgeted(fd, data):
        if len(data) > left[0]:
            os.write(fd, bytes(data[:left[0]]))
            left[0] = 0
            raise OSError(errno.ENOSPC, "No space left on device")
        left[0] -= len(data)
        write_all(fd, data)

    monkeypatch.setattr(durable_files, "_write_all", budgeted)


def test_a_file_replaced_on_a_full_disk_is_left_as_it_was(tmp_path, monkeypatch):
    path = tmp_path / "campaign.json"
    path.write_text('{"old": true}\n')
    new = '{"new": "a longer text than there is room for"}\n'
    no_room_after(monkeypatch, 5)
    with pytest.raises(DiskFull) as raised:
        replace_whole(path, new)
    assert path.read_text() == '{"old": true}\n'
    assert os.listdir(tmp_path) == ["campaign.json"]         # nothing left beside it
    assert f"for {path} ({len(new)} bytes needed)" in str(raised.value)


def test_an_append_on_a_full_disk_is_cut_back_to_whole_lines(tmp_path, monkeypatch):
    path = tmp_path / RESULTS_FILE
    append_record(path, dict(campaign_key=[1], seed=1))
    before = path.read_bytes()
    no_room_after(monkeypatch, 10)
    with pytest.raises(DiskFull):
        append_whole(path, json.dumps(dict(campaign_key=[2], seed=2)) + "\n")
    assert path.read_bytes() == before


def test_a_lock_that_cannot_be_written_is_a_full_disk_not_a_traceback(tmp_path, monkeypatch):
    import activeeye_drake.campaigns.campaign_lock as campaign_lock

    def no_room(*args):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(campaign_lock.os, "pwrite", no_room)
    with pytest.raises(DiskFull, match="campaign.lock"):
        CampaignLock(tmp_path).acquire()
    monkeypatch.undo()
    with CampaignLock(tmp_path):       # the lock was let go with its descriptor
        pass


def test_a_campaign_that_fills_the_disk_says_so_in_one_line_and_resumes(tmp_path):
    plugin = tmp_path / "room.py"
    plugin.write_text(ROOM_PLUGIN)
    out = tmp_path / "campaign"
    command = [sys.executable, "-m", "activeeye_drake.cli", "campaign", "--out", str(out),
               "--workers", "1", "--plugin", str(plugin), "--scenario_text", CELL % 10]
    # Room for about three records.
    full = subprocess.run(command, capture_output=True, text=True, timeout=600,
                          env=dict(os.environ, ACTIVEEYE_TEST_ROOM_BYTES="9000"))
    assert full.returncode == 1, full.stderr
    said = [line for line in full.stderr.splitlines() if line.startswith("activeeye:")]
    assert len(said) == 1 and "Traceback" not in full.stderr, full.stderr
    assert said[0].startswith(f"activeeye: error: no space left on the device for "
                              f"{out / RESULTS_FILE} (about ")
    kept = read_results(out / RESULTS_FILE)
    assert 1 <= len(kept) < 10
    assert f"{10 - len(kept)} trial(s) unwritten; the {len(kept)} record(s) before are kept" \
        in said[0]
    # Every line whole, and the manifest whole.
    assert (out / RESULTS_FILE).read_text().count("\n") == len(kept)
    manifest = json.loads((out / MANIFEST_FILE).read_text())
    assert len(manifest["runs"]) == 1
    # With room, the same command finishes it: every trial once.
    resumed = subprocess.run(command, capture_output=True, text=True, timeout=600)
    assert resumed.returncode == 0, resumed.stderr
    assert sorted(r["seed"] for r in read_results(out / RESULTS_FILE)) == list(range(10))


def test_a_report_that_fills_the_disk_leaves_nothing_and_says_so(tmp_path, monkeypatch):
    from activeeye_drake.analysis.report import write_report
    import matplotlib.figure

    run_campaign(load_scenario(scenario_text=CELL % 2), tmp_path / "c", workers=1,
                 progress=False)

    def no_room(*args, **kwargs):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", no_room)
    with pytest.raises(DiskFull, match="nothing of the report is left"):
        write_report(tmp_path / "c", tmp_path / "page")
    assert sorted(os.listdir(tmp_path)) == ["c"]

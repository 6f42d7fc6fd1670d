"""A campaign's results file (``trials.jsonl``): one JSON record a line,
appended as each trial finishes, read back with a cut last line set aside,
rewritten whole only beside-and-renamed."""

from __future__ import annotations

import dataclasses as dc
import json
import os
from pathlib import Path

from activeeye_drake.campaigns.grid import normal_key, key_text
from activeeye_drake.scenario import ScenarioError

RESULTS_FILE = "trials.jsonl"
_MENDING = "delete that line, and rerun the campaign's command to run its trial again"


@dc.dataclass(frozen=True)
class ResultsFile:
    """What a results file holds: its records (one per campaign key) and
    whether its last line was cut short (a run killed while writing it)."""

    records: list[dict]
    partial_last_line: bool = False


PARTIAL_LINE_NOTE = ("1 partial line at the end ignored: a run was killed while writing; "
                     "rerunning the campaign completes it")


def check_results_path(path: Path) -> None:
    """ScenarioError where a directory stands in the results file's place."""
    if Path(path).is_dir():
        raise ScenarioError(f"{path} is a directory, not a campaign's results file")


def read_results_file(path: Path) -> ResultsFile:
    """The records in a results file. A last line cut short by a crash is
    set aside (it is rerun) and said; any other unreadable line, or a second
    record of one campaign key, is an error naming the lines."""
    path = Path(path)
    if not path.exists():
        return ResultsFile([])
    check_results_path(path)
    lines = path.read_text().splitlines()
    records, line_of = [], {}
    partial = False
    for number, line in enumerate(lines, start=1):
        if not line.strip():
            continue
        try:
            record = json.loads(line)
        except json.JSONDecodeError:
            if number == len(lines):
                partial = True
                break
            raise ScenarioError(f"{path}: line {number} is not a JSON record; {_MENDING}") \
                from None
        if not isinstance(record, dict) or "campaign_key" not in record:
            raise ScenarioError(f"{path}: line {number} is not a campaign trial record; "
                                f"{_MENDING}")
        key = normal_key(record["campaign_key"])
        if key in line_of:
            raise ScenarioError(f"{path}: lines {line_of[key]} and {number} are both the record "
                                f"of one trial ({key_text(key)}); a campaign holds one record "
                                "a trial: delete one of them")
        line_of[key] = number
        records.append(record)
    return ResultsFile(records, partial)


def read_results(path: Path) -> list[dict]:
    """The records in a results file (see read_results_file)."""
    return read_results_file(path).records


def append_record(path: Path, record: dict) -> None:
    # One write per line, flushed and synced: a crash leaves whole lines.
    with path.open("a") as f:
        f.write(json.dumps(record) + "\n")
        f.flush()
        os.fsync(f.fileno())


def rewrite_results(path: Path, records: list[dict]) -> None:
    """Replaces a results file by ``records`` at once: written beside it,
    synced, then renamed over it, so a crash leaves the old file or the new."""
    _replace(path, "".join(json.dumps(r) + "\n" for r in records))


def _replace(path: Path, text: str) -> None:
    """``path`` holding ``text``: written beside it, synced, renamed over it."""
    temporary = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    with temporary.open("w") as f:
        f.write(text)
        f.flush()
        os.fsync(f.fileno())
    os.replace(temporary, path)


def repair_tail(path: Path) -> None:
    """Drops a last line that is not a JSON record (cut short by a crash,
    with or without its newline), so appends start on a whole line after the
    last whole record; the file is rewritten beside and renamed."""
    if not path.exists():
        return
    text = path.read_text()
    body = text.rstrip("\n")
    start = body.rfind("\n") + 1
    last = body[start:]
    try:
        whole = not last.strip() or isinstance(json.loads(last), dict)
    except json.JSONDecodeError:
        whole = False
    if whole:
        # (A whole record whose newline was not written reads as a record.)
        kept = text if not text or text.endswith("\n") else text + "\n"
    else:
        kept = text[:start]
    if kept != text:
        _replace(path, kept)

"""A campaign's results file (``trials.jsonl``): one JSON record a line,
appended as each trial finishes, read back with a cut last line set aside,
rewritten whole only beside-and-renamed.

Records are strict JSON: a number that is not finite (an undefined
condition number, say) is written ``null``, since JSON has no NaN and strict
readers refuse one. Files written before, with ``NaN`` or ``Infinity``, read
as they did.
"""

from __future__ import annotations

import dataclasses as dc
import json
import math
from pathlib import Path

from activeeye_drake.campaigns.grid import normal_key, key_text
from activeeye_drake.durable_files import append_whole, replace_whole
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
        try:
            key = normal_key(record["campaign_key"])
        except ScenarioError as e:
            raise ScenarioError(f"{path}: line {number}: {e}") from None
        for field, value in (("seed", key[4]), ("focal_mm", key[3])):
            if field in record and (isinstance(record[field], bool)
                                    or record[field] != value):
                raise ScenarioError(f"{path}: line {number}: {field} = "
                                    f"{json.dumps(record[field])[:80]} is not its campaign "
                                    f"key's ({value:g}); {_MENDING}")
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


def strict_json(value):
    """``value`` (plain data) with every non-finite float as None, so that
    ``json.dumps(..., allow_nan=False)`` writes it."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: strict_json(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [strict_json(v) for v in value]
    return value


def json_text(value, **dumps) -> str:
    """``value`` as strict JSON text (non-finite numbers as null)."""
    return json.dumps(strict_json(value), allow_nan=False, **dumps)


def record_line(record: dict) -> str:
    return json_text(record) + "\n"


def append_record(path: Path, record: dict) -> None:
    """One line, appended whole and synced: a crash or a full disk
    (durable_files.DiskFull) leaves whole lines."""
    append_whole(path, record_line(record))


def rewrite_results(path: Path, records: list[dict]) -> None:
    """Replaces a results file by ``records`` at once: written beside it,
    synced, then renamed over it, so a crash leaves the old file or the new."""
    replace_whole(path, "".join(record_line(r) for r in records))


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
        replace_whole(path, kept)

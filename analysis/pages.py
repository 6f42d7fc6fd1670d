"""What every generated page of ``docs/`` says first: which command wrote it,
with which version of the code, and where its records come from (the
campaign's manifest: the command that ran it, the scenario hash, the code's
version and revision).

A page is written whole by the command that makes its figures, so a number
on it is never typed by hand; rerunning that command regenerates it. What a
page reads from a campaign's manifest besides (its fidelity level, a number
of its resolved scenario) is here too.
"""

from __future__ import annotations

import re
import shlex
import sys
from pathlib import Path

from activeeye_drake.fidelity.levels import (Level, level_of_tree, without_implied_keys,
                                             without_level_keys)
from activeeye_drake.campaigns.campaign_lock import running_writer
from activeeye_drake.campaigns.provenance import is_dirty, package_version, read_manifest
from activeeye_drake.scenario import TagsAsKeys


def command_line(program: str, argv: list[str] | None = None) -> str:
    """The command as a person retypes it: ``program`` (``activeeye``,
    ``python -m module``, ``python path/script.py``) and its arguments
    (default: this process's)."""
    return " ".join([program, shlex.join(sys.argv[1:] if argv is None else argv)]).strip()


def written_by(command: str) -> str:
    """The page's first paragraph: the command that wrote it and the versions."""
    return (f"*Written by `{command}` (activeeye_drake "
            f"{package_version('activeeye_drake')}, drake {package_version('drake')}); "
            "rerun it to regenerate this page.*")


def records_provenance(results_dir: Path, records: list[dict], what: str = "Records") -> str:
    """Where the records of one campaign directory come from, from its
    manifest; says so plainly when the directory has none."""
    results_dir = Path(results_dir)
    manifest = read_manifest(results_dir)
    counted = f"{what}: `{results_dir.as_posix()}/trials.jsonl`, {len(records)} trials"
    if manifest is None:
        return (f"{counted}. The directory has no manifest (`campaign.json`): the records "
                "were made before campaigns wrote one, so the scenario hash and the source "
                "revision that made them are not recorded.")
    revision = manifest.get("source_revision") or "not recorded"
    text = (f"{counted}, made by `{manifest.get('command_line', '?')}` on "
            f"{str(manifest.get('created', '?'))[:10]} (activeeye_drake "
            f"{manifest.get('package_version')}, drake {manifest.get('drake_version')}, "
            f"revision `{_short(revision)}`); "
            f"scenario hash `{manifest.get('scenario_hash')}` (the resolved scenario is in "
            "its `campaign.json`).")
    # (A migration that wrote records as strict JSON changed no value.)
    migrations = [m for m in manifest.get("migrations") or [] if "to_hash" in m]
    if migrations:
        text += (f" Its scenario was brought to today's keys on "
                 f"{str(migrations[-1].get('date', '?'))[:10]}, the trials untouched "
                 "(`python -m activeeye_drake.migrations`; what moved is in `campaign.json`).")
    # Records name the revision that made them (those made before they did:
    # the manifest's); a campaign some of whose trials were made again, or
    # extended later, says how many each revision made.
    made_by: dict[str, int] = {}
    for r in records:
        key = r.get("source_revision") or revision
        made_by[key] = made_by.get(key, 0) + 1
    dirty = sum(1 for r in records if is_dirty(r.get("source_revision") or revision))
    if dirty:
        text += (f" **{dirty} of its {len(records)} trials were made from code with changes "
                 "not committed** (revision `+dirty`), which no commit holds.")
    writer = running_writer(results_dir)
    if writer is not None:
        text += (f" **The campaign was still running when this page was written** ({writer}): "
                 f"the page shows the {len(records)} trials finished then.")
    if len(made_by) > 1:
        runs = {run.get("source_revision"): run for run in manifest.get("runs", [])}
        parts = []
        for key, n in made_by.items():
            run = runs.get(key)
            when = f", {run['started'][:10]}" if run else ""
            parts.append(f"{n} by revision `{_short(key)}`{when}")
        text += " Its trials were made in several runs: " + "; ".join(parts) + "."
    return text


def _short(revision: str) -> str:
    """A git commit by its first 12 digits (with ``+dirty`` and the code's
    hash where it had uncommitted changes); a source hash (an install
    without git) or anything else whole."""
    found = re.fullmatch(r"([0-9a-f]{13,})(\+dirty(?::sha256:([0-9a-f]+))?)?", revision)
    if found is None:
        return revision
    commit, dirty, code = found.groups()
    if not dirty:
        return commit[:12]
    return f"{commit[:12]}+dirty" + (f" (code sha256:{code})" if code else "")


def campaign_level(results_dir: Path) -> Level | None:
    """The campaign's level, from its manifest (None without one)."""
    manifest = read_manifest(results_dir)
    return None if manifest is None else level_of_tree(scenario_tree(manifest))


def fidelity_level(results_dir: Path, records: list[dict] = ()) -> str:
    """The campaign's fidelity level (``levels.Level.name``), from its
    manifest; without one, what its records show (a projected trial renders
    nothing)."""
    manifest = read_manifest(results_dir)
    if manifest is None:
        calls = [r.get("render_calls") for r in records if r.get("render_calls") is not None]
        if not calls:
            return "unknown (no manifest)"
        return "projected" if max(calls) == 0 else "rendered"
    return level_of_tree(scenario_tree(manifest)).name


def scenario_beyond_level(results_dir: Path) -> dict | None:
    """How the campaign's trials run, less their level: its resolved
    scenario without the keys that set the level and without the
    ``campaign`` section (which trials, not how one runs); None without a
    manifest."""
    manifest = read_manifest(results_dir)
    if manifest is None:
        return None
    tree = without_level_keys(without_implied_keys(scenario_tree(manifest)))
    tree.pop("campaign", None)
    return tree


def campaign_arm(results_dir: Path) -> str | None:
    """The arm a campaign's trials ran with (``arm.model``; the IIWA for a
    manifest from before the arm was chosen); None without a manifest."""
    manifest = read_manifest(results_dir)
    if manifest is None:
        return None
    arm = scenario_tree(manifest).get("arm") or {}
    return str(arm.get("model", "iiwa14"))


def scenario_tree(manifest: dict) -> dict:
    """A manifest's resolved scenario as plain data (tags as keys)."""
    import yaml
    return yaml.load(manifest["scenario"], Loader=TagsAsKeys) or {}


def scenario_number(manifest: dict | None, section: str, key: str):
    if manifest is None:
        return None
    return scenario_tree(manifest).get(section, {}).get(key)

"""Where a campaign's records came from: the scenario that made them (and its
hash), the code's version and revision, the command line.

A campaign directory holds ``campaign.json`` (its manifest, written before
the first trial) beside ``trials.jsonl``; every record carries the hash of
the scenario that made it, so records of two scenarios are never taken for
one campaign.
"""

from __future__ import annotations

import datetime
import hashlib
import importlib.metadata
import json
import shlex
import subprocess
import sys
from pathlib import Path

import yaml
from pydrake.common.yaml import yaml_dump_typed

from activeeye_drake.campaigns.results import json_text
from activeeye_drake.durable_files import replace_whole
from activeeye_drake.fidelity.levels import without_implied_keys
from activeeye_drake.scenario import Scenario, ScenarioError, TagsAsKeys, law_schema

MANIFEST_FILE = "campaign.json"
# How many hex digits of the scenario's SHA-256 name it.
HASH_DIGITS = 16


def campaign_scenario_yaml(scenario: Scenario) -> str:
    """The scenario as every worker receives it (Drake's typed YAML)."""
    law_schema()
    return yaml_dump_typed(scenario)


def scenario_hash(scenario_yaml: str) -> str:
    """What names a campaign's scenario: the SHA-256 of its YAML with
    ``campaign.trials_per_cell`` and ``trials_per_law`` left out (the number of seeds a campaign
    runs does not change any one trial, so adding seeds stays the same
    campaign)."""
    text = json.dumps(_campaign_tree(scenario_yaml), sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:HASH_DIGITS]


def first_difference(old_yaml: str, new_yaml: str) -> str | None:
    """The first key (dotted, in the scenario's order) whose value differs
    between two scenario YAMLs, as ``key: old -> new``; None if none does
    (``campaign.trials_per_cell`` aside)."""
    return _difference(_campaign_tree(old_yaml), _campaign_tree(new_yaml), "")


def _difference(old, new, where: str) -> str | None:
    if isinstance(old, dict) and isinstance(new, dict) and old.get("_tag") == new.get("_tag"):
        for key in [*old, *(k for k in new if k not in old)]:
            if key == "_tag":
                continue
            found = _difference(old.get(key), new.get(key), f"{where}.{key}" if where else key)
            if found is not None:
                return found
        return None
    if isinstance(old, list) and isinstance(new, list) and len(old) == len(new):
        for i, (a, b) in enumerate(zip(old, new)):
            found = _difference(a, b, f"{where}[{i}]")
            if found is not None:
                return found
        return None
    if old == new:
        return None
    return f"{where or 'the scenario'}: {_show(old)} -> {_show(new)}"


def _show(value) -> str:
    if isinstance(value, dict) and "_tag" in value:
        fields = ", ".join(f"{k}: {v}" for k, v in value.items() if k != "_tag")
        return f"{value['_tag']} {{{fields}}}"
    return "(absent)" if value is None else json.dumps(value)


def _campaign_tree(scenario_yaml: str) -> dict:
    """The scenario as plain data, less what does not change a trial (the
    number of seeds a campaign runs)."""
    tree = yaml.load(scenario_yaml, Loader=TagsAsKeys) or {}
    for key in ("trials_per_cell", "trials_per_law"):
        tree.get("campaign", {}).pop(key, None)
    # A key added since, at the value that means what campaigns made before
    # it did, is no difference: they stay the same campaign.
    return without_implied_keys(tree)


def package_version(name: str) -> str | None:
    try:
        return importlib.metadata.version(name)
    except importlib.metadata.PackageNotFoundError:
        return None


# What an installed package's source is, for its hash: the code, the models
# and the scenarios it ships.
SOURCE_SUFFIXES = (".py", ".sdf", ".yaml")
# The package's own folder (activeeye_drake/), two above this file.
PACKAGE_DIR = Path(__file__).resolve().parents[1]
SOURCE_HASH_PREFIX = "sha256:"


# The checkout's paths that are the package's code, as pyproject installs it
# (a change anywhere else, docs/ or a campaign's output, is not the code's).
CODE_PATHS = ("activeeye_drake", "analysis", "models", "sims", "pyproject.toml")
# What marks a revision whose code had changes not committed; the SHA-256 of
# the code that ran follows it (``COMMIT+dirty:sha256:HEX``).
DIRTY = "+dirty"
# How many hex digits of the code's SHA-256 a dirty revision carries.
DIRTY_HASH_DIGITS = 16
# What a manifest says its revisions mean.
REVISIONS_NOTE = (
    "source_revision: the code that wrote this manifest (its first run); each run's "
    "source_revision made that run's trials, and each record names its own; a migration's "
    "rewrote the files, its trials untouched. A revision is a git commit, with "
    "'+dirty:sha256:HEX' where the package's code (not docs or the output) had uncommitted "
    "changes, HEX the SHA-256 of the code that ran; or, installed without git, 'sha256:' and "
    "the hash of the package's source")


def source_revision() -> str:
    """What names the code a record came from: the git commit the package was
    imported from (``+dirty:sha256:HEX`` after it where the package's code,
    CODE_PATHS, has changes not committed: HEX names the code that ran), or,
    installed without git, ``sha256:`` and the SHA-256 of the package's
    source files (``package_source_hash``)."""
    return git_revision() or SOURCE_HASH_PREFIX + package_source_hash()


def is_dirty(revision: str | None) -> bool:
    """Whether a revision names code with changes not committed."""
    return DIRTY in str(revision or "")


def git_revision() -> str | None:
    """The git commit of the checkout the package was imported from (with
    ``+dirty:sha256:HEX`` where its code has changes), or None when it is not
    a git checkout's."""
    root = PACKAGE_DIR.parent
    try:
        def git(*args):
            return subprocess.run(["git", "-C", str(root), *args], capture_output=True,
                                  text=True, timeout=10, check=True).stdout.strip()
        if Path(git("rev-parse", "--show-toplevel")).resolve() != root:
            return None
        revision = git("rev-parse", "HEAD")
        changed = [line[3:].split(" -> ")[-1] for line in
                   git("status", "--porcelain", "--", *CODE_PATHS).splitlines()]
        if any(_is_code(name) for name in changed):
            code = checkout_code_hash(root)[:DIRTY_HASH_DIGITS]
            return f"{revision}{DIRTY}:{SOURCE_HASH_PREFIX}{code}"
        return revision
    except (OSError, subprocess.SubprocessError):
        return None


def _is_code(name: str) -> bool:
    """Whether a path git names (a folder ends in /) holds or is code."""
    path = Path(name.rstrip("/"))
    return (name.endswith("/") or path.suffix in SOURCE_SUFFIXES or path.name == "pyproject.toml") \
        and "__pycache__" not in path.parts


def checkout_code_hash(root: Path) -> str:
    """The SHA-256 (hex) of a checkout's code (CODE_PATHS' source files)."""
    digest = hashlib.sha256()
    for name in CODE_PATHS:
        path = Path(root) / name
        files = [path] if path.is_file() else sorted(
            p for p in path.rglob("*") if p.is_file() and p.suffix in SOURCE_SUFFIXES
            and "__pycache__" not in p.parts)
        for file in files:
            digest.update(file.relative_to(root).as_posix().encode() + b"\0")
            digest.update(file.read_bytes() + b"\0")
    return digest.hexdigest()


def package_source_hash(package_dir: Path | None = None) -> str:
    """The SHA-256 (hex) of an installed package's source files: each file's
    path relative to the package and its bytes, in path order (compiled
    caches left out), so two installs of the same source hash alike."""
    root = PACKAGE_DIR if package_dir is None else Path(package_dir)
    digest = hashlib.sha256()
    for path in sorted(p for p in root.rglob("*") if p.is_file()
                       and p.suffix in SOURCE_SUFFIXES and "__pycache__" not in p.parts):
        digest.update(path.relative_to(root).as_posix().encode() + b"\0")
        digest.update(path.read_bytes() + b"\0")
    return digest.hexdigest()


def new_manifest(scenario_yaml: str, command_line: list[str] | None = None) -> dict:
    """A campaign's manifest: the resolved scenario, its hash, the versions of
    this package and of drake, the source revision, the command line."""
    argv = sys.argv if command_line is None else command_line
    return dict(
        scenario_hash=scenario_hash(scenario_yaml),
        package_version=package_version("activeeye_drake"),
        source_revision=source_revision(),
        drake_version=package_version("drake"),
        python_version=sys.version.split()[0],
        command_line=shlex.join(argv),
        created=datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
        about_revisions=REVISIONS_NOTE,
        scenario=scenario_yaml)


def new_run(command_line: list[str] | None = None, trials_before: int = 0) -> dict:
    """One run of a campaign command: what made the trials it adds (a
    campaign extended with more seeds, or with records removed to be made
    again, holds trials of several runs)."""
    argv = sys.argv if command_line is None else command_line
    return dict(
        source_revision=source_revision(), package_version=package_version("activeeye_drake"),
        drake_version=package_version("drake"), command_line=shlex.join(argv),
        started=datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
        trials_before=trials_before)


def read_manifest(out_dir: Path) -> dict | None:
    path = Path(out_dir) / MANIFEST_FILE
    if not path.exists():
        return None
    try:
        manifest = json.loads(path.read_text())
    except (OSError, json.JSONDecodeError) as e:
        raise ScenarioError(f"{path} is not a campaign manifest ({e}); move it away to start "
                            "the campaign afresh") from None
    if not isinstance(manifest, dict) or "scenario" not in manifest:
        raise ScenarioError(f"{path} is not a campaign manifest (no scenario in it)")
    return manifest


def check_same_scenario(out_dir: Path, manifest: dict, scenario_yaml: str) -> None:
    """Refuses (ScenarioError) a scenario other than the one the campaign in
    ``out_dir`` was started with, naming the first key that differs."""
    if scenario_hash(manifest["scenario"]) == scenario_hash(scenario_yaml):
        return
    difference = first_difference(manifest["scenario"], scenario_yaml) or "its YAML"
    raise ScenarioError(
        f"{out_dir} holds a campaign of another scenario (first difference {difference}); "
        "rerun it with that scenario to resume, or give a new --out")


def write_manifest(out_dir: Path, manifest: dict) -> None:
    """Replaces the manifest whole (a crash or a full disk leaves the old)."""
    replace_whole(Path(out_dir) / MANIFEST_FILE, json_text(manifest, indent=1) + "\n")


def scenarios_in(records: list[dict]) -> dict[str | None, int]:
    """How many records each scenario hash made (None: records made before
    records carried one)."""
    counts: dict[str | None, int] = {}
    for r in records:
        counts[r.get("scenario_hash")] = counts.get(r.get("scenario_hash"), 0) + 1
    return counts

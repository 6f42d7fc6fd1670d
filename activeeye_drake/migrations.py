"""Campaign directories made before a scenario key moved, brought to today's
keys: the manifest's resolved scenario rewritten, its hash recomputed (and
every record's with it), the migration logged in the manifest. The trials
themselves are not touched: only where a key is written moved, not what a
trial did. Records written before records were strict JSON have their NaN
and Infinity written null (which reads back as an undefined number).

    python -m activeeye_drake.migrations DIR [DIR ...]

Moves known: a law's own knobs left ``servo`` for the law's config
(``scenario.MOVED_SERVO_KEYS``): ``servo: {zoom_step_mm: 10}`` is
``servo: {controller: !Uncalibrated {zoom_step_mm: 10}}`` and the same in
each ``campaign.methods`` entry of a law that reads it. The ``iiwa``
section became ``arm`` (the arm chosen by ``arm.model``, the IIWA by
default): its values move there, those equal to the IIWA's own (its start
and gains, rig/arms.py) left out, as a scenario written today leaves them.
"""

from __future__ import annotations

import argparse
import datetime
import json
import math
import sys
from pathlib import Path

import yaml

from activeeye_drake.campaigns.results import (RESULTS_FILE, read_results, rewrite_results,
                                               strict_json)
from activeeye_drake.campaigns.provenance import (REVISIONS_NOTE, campaign_scenario_yaml,
                                                  read_manifest, scenario_hash, source_revision,
                                                  write_manifest)
from activeeye_drake.rig.arms import SHIPPED_ARMS
from activeeye_drake.scenario import MOVED_SERVO_KEYS, ScenarioError, TagsAsKeys, load_scenario

# An untagged law in a scenario written before the law's knobs moved: the
# one law there was then.
LAW_BEFORE_THE_MOVE = "Uncalibrated"


def moved_arm_tree(tree: dict) -> list[str]:
    """Moves the ``iiwa`` section of a scenario tree to ``arm`` (in place),
    leaving out the values equal to the shipped IIWA's; returns what moved,
    as ``iiwa.key -> arm.key`` (or ``-> the IIWA's own``)."""
    if "iiwa" not in tree:
        return []
    old = tree.pop("iiwa") or {}
    iiwa = SHIPPED_ARMS["iiwa14"]
    own = {"q0_deg": iiwa.q0_deg, "kp_Nm_per_rad": iiwa.kp_Nm_per_rad,
           "kd_Nms_per_rad": iiwa.kd_Nms_per_rad}
    arm, said = {}, []
    for key, value in old.items():
        if key in own and [float(v) for v in value] == list(own[key]):
            said.append(f"iiwa.{key} -> the IIWA's own (arm.{key} left out)")
        else:
            arm[key] = value
            said.append(f"iiwa.{key} -> arm.{key}")
    tree["arm"] = arm
    return said


def moved_keys_tree(tree: dict) -> tuple[dict, list[str]]:
    """The scenario tree (plain data, tags as ``_tag``) with each key of
    MOVED_SERVO_KEYS moved from ``servo`` into the law configs that read it
    (``servo.controller`` and every ``campaign.methods`` entry, where the law
    does not set it itself), and the ``iiwa`` section moved to ``arm``
    (moved_arm_tree); and what moved, as ``servo.key -> where``."""
    arm_said = moved_arm_tree(tree)
    servo = tree.get("servo") or {}
    moved = {key: servo.pop(key) for key in list(servo) if key in MOVED_SERVO_KEYS}
    said = []
    laws = [("servo.controller", servo.setdefault("controller", {}))]
    laws += [(f"campaign.methods[{i}]", law) for i, law in
             enumerate((tree.get("campaign") or {}).get("methods") or [])]
    for key, value in moved.items():
        for where, law in laws:
            tag = str(law.get("_tag", f"!{LAW_BEFORE_THE_MOVE}")).lstrip("!")
            if tag in MOVED_SERVO_KEYS[key] and key not in law:
                law[key] = value
                said.append(f"servo.{key} -> {where} !{tag} {key}")
    return tree, said + arm_said


def yaml_text(value) -> str:
    """Plain data (tags as ``_tag``) as YAML flow text that reads back the same."""
    if isinstance(value, dict):
        tag = value.get("_tag")
        items = ", ".join(f"{json.dumps(str(k))}: {yaml_text(v)}" for k, v in value.items()
                          if k != "_tag")
        return (f"{tag} " if tag else "") + "{" + items + "}"
    if isinstance(value, list):
        return "[" + ", ".join(yaml_text(v) for v in value) + "]"
    if isinstance(value, float):
        if math.isnan(value):
            return ".nan"
        if math.isinf(value):
            return ".inf" if value > 0 else "-.inf"
        text = repr(value)
        # YAML 1.1 reads 1e-05 as a string: its floats need a point.
        if "e" in text and "." not in text:
            mantissa, exponent = text.split("e")
            text = f"{mantissa}.0e{exponent}"
        return text
    return json.dumps(value)


def migrate_campaign(directory: Path) -> list[str]:
    """Brings one campaign directory to today's keys and to strict JSON
    records; returns what changed (empty: nothing to do). Raises
    ScenarioError when its scenario does not load even so."""
    directory = Path(directory)
    manifest = read_manifest(directory)
    if manifest is None:
        raise ScenarioError(f"{directory}: no campaign manifest (campaign.json) to migrate")
    tree = yaml.load(manifest["scenario"], Loader=TagsAsKeys) or {}
    tree, moved = moved_keys_tree(tree)
    path = directory / RESULTS_FILE
    records = read_results(path)
    # Records written before they were strict JSON: NaN and Infinity become
    # null (the reader takes either); no other value changes.
    loose = sum(1 for r in records if strict_json(r) != r)
    if not moved and not loose:
        return []
    migration = dict(
        date=datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
        source_revision=source_revision())
    if moved:
        new_yaml = campaign_scenario_yaml(load_scenario(scenario_text=yaml_text(tree)))
        old_hash, new_hash = manifest["scenario_hash"], scenario_hash(new_yaml)
        for r in records:
            if r.get("scenario_hash") == old_hash:
                r["scenario_hash"] = new_hash
        manifest.update(scenario=new_yaml, scenario_hash=new_hash)
        migration.update(from_hash=old_hash, to_hash=new_hash, moved=moved)
    said = list(moved)
    if loose:
        migration["strict_json_records"] = loose
        said.append(f"{loose} record(s) with NaN or Infinity written as strict JSON (null)")
    manifest.setdefault("migrations", []).append(migration)
    manifest.setdefault("about_revisions", REVISIONS_NOTE)
    if records:
        rewrite_results(path, records)
    write_manifest(directory, manifest)
    return said


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("directories", type=Path, nargs="+", metavar="DIR")
    args = parser.parse_args(argv)
    try:
        for directory in args.directories:
            moved = migrate_campaign(directory)
            print(f"{directory}: " + ("; ".join(moved) if moved else "already in today's keys"))
    except ScenarioError as e:
        print(f"migrations: error: {e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())

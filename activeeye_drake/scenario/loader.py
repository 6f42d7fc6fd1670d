"""Reading a scenario: YAML text onto the defaults with Drake's
``yaml_load_typed``, every key and type checked first with a one-line error
naming the bad one, then the values validated."""

import dataclasses as dc
import difflib
import types
import typing
from pathlib import Path

import yaml
from pydrake.common.yaml import yaml_load_typed

from activeeye_drake.registry import schema_type, tagged_schema
from activeeye_drake.scenario.errors import ScenarioError
from activeeye_drake.scenario.errors import shown as shown_value
from activeeye_drake.scenario.experiment import Scenario
from activeeye_drake.scenario.rig import SHORTHAND_FIDELITY
from activeeye_drake.scenario.servo_config import MOVED_SERVO_KEYS
from activeeye_drake.scenario.validation import validate_scenario


def law_schema() -> type:
    """The Scenario schema with its tagged fields (control laws, Jacobian
    estimators) reading the registry as it is now. Returns Scenario."""
    return tagged_schema(Scenario)


def load_scenario(filename: "str | Path | None" = None, scenario_text: str = "{}",
                  *more_texts: str) -> Scenario:
    """Reads a scenario from a YAML file (or the defaults), then applies
    ``scenario_text`` and any ``more_texts`` (YAML) on top of it in turn, and
    validates the result.

    Raises ScenarioError with a one-line message on a missing file, a YAML
    syntax error (with its line and column), an unknown key, a value of the
    wrong type (naming its key and the type expected) or a value out of range.
    """
    law_schema()
    scenario = Scenario()
    if filename is not None:
        if not str(filename).strip():
            raise ScenarioError("the scenario file's name is empty")
        path = Path(filename)
        if path.is_dir():
            raise ScenarioError(f"{path} is a directory, not a scenario file")
        if not path.is_file():
            raise ScenarioError(f"scenario file not found: {path}")
        try:
            text = path.read_text()
        except (OSError, UnicodeDecodeError) as e:
            raise ScenarioError(f"scenario file {path} cannot be read: {e}") from None
        if _is_empty_yaml(text):
            raise ScenarioError(f"scenario file {path} is empty (a scenario is a mapping of "
                                "keys; sims/default.yaml is an example)")
        scenario = _load(text, scenario, str(path))
    for text in (scenario_text, *more_texts):
        scenario = _load(text, scenario, "scenario text")
    validate_scenario(scenario)
    return scenario


class TagsAsKeys(getattr(yaml, "CSafeLoader", yaml.SafeLoader)):
    """Reads Drake's tagged variants (``!Rls {forgetting: 0.9}``) as mappings
    with a ``_tag`` entry (``"!Rls"``): a scenario as plain data, to check and
    compare key by key (with libyaml's parser where PyYAML has it)."""


class DuplicateKey(yaml.YAMLError):
    """A mapping that names one key twice (YAML would silently keep the last)."""

    def __init__(self, key, first: tuple[int, int], second: tuple[int, int]):
        where = (f"line {first[0]}, columns {first[1]} and {second[1]}" if first[0] == second[0]
                 else f"lines {first[0]} and {second[0]}")
        super().__init__(f"key {key!r} appears twice, at {where}; keep one")


def _construct_mapping_once(loader, node, deep=False):
    seen: dict = {}
    for key_node, _ in node.value:
        if isinstance(key_node, yaml.ScalarNode):
            key = key_node.value
            line = (key_node.start_mark.line + 1, key_node.start_mark.column + 1)
            if key in seen:
                raise DuplicateKey(key, seen[key], line)
            seen[key] = line
    return yaml.SafeLoader.construct_mapping(loader, node, deep=deep)


TagsAsKeys.construct_mapping = _construct_mapping_once


def _is_empty_yaml(text: str) -> bool:
    try:
        return yaml.load(text, Loader=TagsAsKeys) is None
    except yaml.YAMLError:
        return False


def _tagged(loader, tag, node):
    value = (loader.construct_mapping(node, deep=True)
             if isinstance(node, yaml.MappingNode) else {})
    return {"_tag": f"!{tag}", **value}


TagsAsKeys.add_multi_constructor("!", _tagged)


def _load(text: str, defaults: Scenario, where: str) -> Scenario:
    try:
        data = yaml.load(text, Loader=TagsAsKeys)
    except DuplicateKey as e:
        raise ScenarioError(f"{where}: {e}") from None
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        at = f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
        problem = getattr(e, "problem", None) or str(e).strip().splitlines()[0]
        raise ScenarioError(f"{where}: YAML syntax error{at}: {problem}") from None
    if data is not None and not isinstance(data, dict):
        raise ScenarioError(f"{where}: a scenario is a mapping of keys, not {data!r}")
    if data is None:
        return defaults     # empty text, or comments only: nothing to apply
    sensor = data.get("sensor")
    fidelity = (sensor.get("fidelity", defaults.sensor.fidelity) if isinstance(sensor, dict)
                else defaults.sensor.fidelity)
    implied = SHORTHAND_FIDELITY.get(fidelity)
    if implied is not None and data.get("motion", implied[1]) != implied[1]:
        # (A scenario dumped from a kinematic one says motion: ideal.)
        raise ScenarioError(f"{where}: motion = {data['motion']!r} contradicts sensor.fidelity "
                            f"= {fidelity!r} ({implied[0]} observations on {implied[1]} "
                            f"motion): for the plant's dynamics write sensor.fidelity: "
                            f"{implied[0]}")
    problem = _type_problem(data, Scenario, "")
    if problem is not None:
        raise ScenarioError(f"{where}: {problem}")
    try:
        scenario = yaml_load_typed(schema=Scenario, defaults=defaults, data=text)
    except (RuntimeError, ValueError, TypeError, yaml.YAMLError) as e:
        first_line = str(e).strip().splitlines()[0] if str(e).strip() else repr(e)
        raise ScenarioError(f"{where}: {first_line}") from None
    if isinstance(sensor, dict) and sensor.get("fidelity") in SHORTHAND_FIDELITY:
        # The shorthand sets the motion it implies.
        scenario.motion = SHORTHAND_FIDELITY[sensor["fidelity"]][1]
    elif (defaults.sensor.fidelity in SHORTHAND_FIDELITY
          and scenario.sensor.fidelity not in SHORTHAND_FIDELITY and "motion" not in data):
        # Leaving the shorthand leaves what it implied.
        scenario.motion = Scenario().motion
    return scenario


# Sections of the scenario that were renamed, and what to write instead.
MOVED_SECTIONS = {
    "iiwa": ("arm (arm.model: iiwa14 is the default; q0_deg, kp_Nm_per_rad, "
             "kd_Nms_per_rad and joint_centering_gain_per_s keep their names there)"),
}


def _type_problem(value, schema, key: str) -> str | None:
    """What is wrong with the type of a YAML value for ``schema`` (the
    dataclass field's type), naming its dotted ``key``, or an unknown key or
    tag; None if nothing is."""
    shown = f"{key} = {shown_value(value)}"
    # Drake's bound C++ configs (MultibodyPlantConfig) list their fields too.
    fields = getattr(schema, "__fields__", None)
    if dc.is_dataclass(schema) or fields is not None:
        if not isinstance(value, dict):
            return f"{shown} must be a mapping (the fields of {schema.__name__})"
        hints = ({name: schema_type(t) for name, t in typing.get_type_hints(schema).items()}
                 if dc.is_dataclass(schema) else {f.name: f.type for f in fields})
        for name, item in value.items():
            where = f"{key}.{name}" if key else str(name)
            if name == "_tag":
                continue
            if name not in hints and key == "servo" and name in MOVED_SERVO_KEYS:
                tags = MOVED_SERVO_KEYS[name]
                return (f"{where} is now a knob of the law that reads it: give it as "
                        f"servo: {{controller: !{tags[0]} {{{name}: ...}}}} (and in each "
                        f"campaign.methods entry of {' or '.join('!' + t for t in tags)})")
            if name not in hints and not key and name in MOVED_SECTIONS:
                return f"{name} is now {MOVED_SECTIONS[name]}"
            if name not in hints:
                close = difflib.get_close_matches(str(name), list(hints), n=1)
                known = (f"did you mean {close[0]}?" if close
                         else f"its keys: {', '.join(hints)}" if len(hints) <= 12
                         else "sims/default.yaml lists every key")
                return f"{where} is not a key of {key or 'the scenario'} ({known})"
            problem = _type_problem(item, hints[name], where)
            if problem is not None:
                return problem
        return None
    origin, args = typing.get_origin(schema), typing.get_args(schema)
    if origin in (typing.Union, types.UnionType) and type(None) in args and len(args) == 2:
        # An optional value: null, or the other type's.
        if value is None:
            return None
        return _type_problem(value, next(a for a in args if a is not type(None)), key)
    if origin is typing.Union:
        variants = {f"!{a.__name__}": a for a in args}
        if not isinstance(value, dict):
            return f"{shown} must be one of {', '.join(f'{t} {{...}}' for t in variants)}"
        # Untagged, it is the first variant (as Drake reads and writes it).
        variant = variants.get(value["_tag"]) if "_tag" in value else args[0]
        if variant is None:
            return (f"{key} = {value['_tag']} is not a known tag "
                    f"(one of {', '.join(variants)})")
        return _type_problem(value, variant, key)
    if origin is list:
        if not isinstance(value, list):
            return f"{shown} must be a list of {_type_name(args[0])}"
        for i, item in enumerate(value):
            problem = _type_problem(item, args[0], f"{key}[{i}]")
            if problem is not None:
                return problem
        return None
    if origin is dict:
        if not isinstance(value, dict):
            return f"{shown} must be a mapping of {_type_name(args[0])} to {_type_name(args[1])}"
        for name, item in value.items():
            problem = _type_problem(item, args[1], f"{key}.{name}")
            if problem is not None:
                return problem
        return None
    if schema is float and not (_is_number(value) or _parses(value, float)):
        return f"{shown} must be a number (float)"
    if schema is int and not (_is_integer(value) or _parses(value, int)):
        return f"{shown} must be an integer"
    if schema is bool and not isinstance(value, bool):
        return f"{shown} must be true or false"
    if schema is str and not isinstance(value, str):
        return f"{shown} must be a string"
    return None


def _type_name(schema) -> str:
    if typing.get_origin(schema) is typing.Union:
        return "tagged values"
    return {float: "numbers", int: "integers", bool: "booleans", str: "strings"}.get(
        schema, getattr(schema, "__name__", str(schema)))


def _is_number(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _is_integer(value) -> bool:
    return _is_number(value) and float(value).is_integer()


def _parses(value, kind) -> bool:
    """Drake's loader reads a quoted number for a number field."""
    if not isinstance(value, str):
        return False
    try:
        kind(value)
    except ValueError:
        return False
    return True

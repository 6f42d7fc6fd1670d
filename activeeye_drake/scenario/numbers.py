"""A scenario number named by a dotted key (``servo.gain``,
``head.imperfections.roll_deg[1]``): read, and set, for sweeps."""

import typing

from activeeye_drake.scenario.errors import ScenarioError

if typing.TYPE_CHECKING:
    from activeeye_drake.scenario.experiment import Scenario


def _parse_key(key: str) -> list:
    """``a.b[2].c`` -> ``["a", "b", 2, "c"]``."""
    parts = []
    for name in key.split("."):
        index = None
        if name.endswith("]") and "[" in name:
            name, _, rest = name.partition("[")
            index = rest[:-1]
            if not index.isdigit():
                raise ScenarioError(f"campaign.sweep.parameter {key!r}: [{index}] is not an index")
        if not name.isidentifier():
            raise ScenarioError(f"campaign.sweep.parameter {key!r}: {name!r} is not a key")
        parts.append(name)
        if index is not None:
            parts.append(int(index))
    return parts


def _get(holder, part):
    return holder[part] if isinstance(part, int) else getattr(holder, part)


def _number_slot(scenario: "Scenario", key: str) -> tuple:
    """(holder, last part, current value) of the number a dotted key names."""
    parts = _parse_key(key)
    holder, value = None, scenario
    for part in parts:
        try:
            holder, value = value, _get(value, part)
        except (AttributeError, IndexError, TypeError):
            raise ScenarioError(f"campaign.sweep.parameter {key!r}: the scenario has no "
                                f"{part!r} there") from None
    last = parts[-1]
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ScenarioError(f"campaign.sweep.parameter {key!r} is not a number "
                            f"(it is {value!r})")
    return holder, last, value


def scenario_number(scenario: "Scenario", key: str) -> float:
    """The number a dotted key (with ``[i]`` for list elements) names."""
    return float(_number_slot(scenario, key)[2])


def set_scenario_number(scenario: "Scenario", key: str, value: float) -> None:
    """Sets the number a dotted key names (an int key keeps int values)."""
    holder, last, current = _number_slot(scenario, key)
    if isinstance(current, int):
        if float(value) != int(value):
            raise ScenarioError(f"campaign.sweep: {key} is an integer, not {value}")
        value = int(value)
    if isinstance(last, int):
        holder[last] = value
    else:
        setattr(holder, last, value)

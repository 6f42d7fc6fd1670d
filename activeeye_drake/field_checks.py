"""One-field rules declared with the fields of the scenario's dataclasses.

A field declared as ``gain: float = within(0.7, 0, 1, open_low=True)`` keeps
its rule in its ``dataclasses.field`` metadata; :func:`field_problems` walks a
dataclass tree and says, for the first value that breaks its field's rule,
``servo.gain = 1.5 must lie in (0, 1]``. Rules that relate several fields
live with the scenario's validation, apart.
"""

from __future__ import annotations

import dataclasses as dc
import math
import types
import typing
from collections.abc import Callable, Iterator
from typing import Any

CHECK = "check"


@dc.dataclass(frozen=True)
class Check:
    """Whether a value is allowed, and what it must be if it is not."""

    allows: Callable[[Any], bool]
    requirement: str
    # How the value is written in the message (strings quoted).
    show: Callable[[Any], str] = str
    # The whole message, where "key = value requirement" does not fit (a
    # list's bad item): ``message(key, value)``.
    message: Callable[[str, Any], str] | None = None

    def problem(self, where: str, value) -> str | None:
        try:
            allowed = bool(self.allows(value))
        except (TypeError, ValueError):
            allowed = False
        if allowed:
            return None
        if self.message is not None:
            return self.message(where, value)
        return f"{where} = {self.show(value)} {self.requirement}"


def checked(default=dc.MISSING, *, check: Check, default_factory=dc.MISSING,
            also: tuple[Check, ...] = ()) -> Any:
    """A dataclass field with a rule (and ``also`` these, in order)."""
    return dc.field(default=default, default_factory=default_factory,
                    metadata={CHECK: (check, *also)})


def each_of(default_factory: Callable[[], list], choices: tuple[str, ...]) -> Any:
    """A list whose every item is one of ``choices``."""
    def message(where: str, value) -> str:
        bad = next(v for v in value if v not in choices)
        return f"{where} has {bad!r}; each must be one of {', '.join(choices)}"
    return checked(default_factory=default_factory, check=Check(
        lambda v: all(x in choices for x in v), "", message=message))


def is_finite(value) -> bool:
    """A number (not a boolean) that is neither NaN nor infinite."""
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def _integer(value) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def _number(x: float) -> str:
    return f"{x:g}"


def positive(default: float, requirement: str = "must be a positive number",
             also: tuple[Check, ...] = ()) -> Any:
    return checked(default, check=Check(lambda v: is_finite(v) and v > 0, requirement), also=also)


def at_least(default: float, low: float, requirement: str | None = None) -> Any:
    return checked(default, check=Check(lambda v: is_finite(v) and v >= low,
                                        requirement or f"must be a number >= {_number(low)}"))


def finite(default: float) -> Any:
    return checked(default, check=Check(is_finite, "must be a finite number"))


def positive_integer(default: int) -> Any:
    return checked(default, check=Check(lambda v: _integer(v) and v > 0,
                                        "must be a positive integer"))


def integer_at_least(default: int, low: int) -> Any:
    return checked(default, check=Check(lambda v: _integer(v) and v >= low,
                                        f"must be an integer >= {low}"))


def within(default: float, low: float, high: float, *, open_low: bool = False,
           open_high: bool = False, integer: bool = False, unit: str = "") -> Any:
    """``low <= value <= high`` (or strictly, on an open side)."""
    def allows(v) -> bool:
        if not (_integer(v) if integer else is_finite(v)):
            return False
        return (low < v if open_low else low <= v) and (v < high if open_high else v <= high)
    interval = (f"{'(' if open_low else '['}{_number(low)}, {_number(high)}"
                f"{')' if open_high else ']'}{unit}")
    what = "an integer in" if integer else "lie in"
    return checked(default, check=Check(allows, f"must {'be ' if integer else ''}{what} "
                                                f"{interval}"))


def _choice_requirement(choices: tuple[str, ...]) -> str:
    if len(choices) == 2:
        return f"must be {choices[0]!r} or {choices[1]!r}"
    return f"must be one of {', '.join(choices)}"


def one_of(default: str, choices: tuple[str, ...]) -> Any:
    return checked(default, check=Check(lambda v: v in choices, _choice_requirement(choices),
                                        repr))


def registered_name(default: str, names: Callable[[], tuple[str, ...]]) -> Any:
    """A string that is one of ``names()`` as they are when it is checked (a
    registry a plugin may add to)."""
    def message(where: str, value) -> str:
        return f"{where} = {value!r} {_choice_requirement(names())}"
    return checked(default, check=Check(lambda v: v in names(), "", message=message))


def numbers(default_factory: Callable[[], list], count: int, *, non_negative: bool = False,
            requirement: str | None = None) -> Any:
    """A list of ``count`` finite numbers (non-negative ones)."""
    def allows(v) -> bool:
        return len(v) == count and all(is_finite(x) and (x >= 0 or not non_negative) for x in v)
    requirement = requirement or (f"must be {count} non-negative numbers" if non_negative
                                  else f"must be {count} numbers")
    return checked(default_factory=default_factory, check=Check(allows, requirement))


def number_range(default_factory: Callable[[], list], low: float, high: float, *,
                 may_be_empty: bool = False) -> Any:
    """``[a, b]`` with ``low <= a <= b <= high`` (or ``[]`` where allowed)."""
    def allows(v) -> bool:
        if may_be_empty and len(v) == 0:
            return True
        return (len(v) == 2 and all(is_finite(x) for x in v) and low <= v[0] <= v[1] <= high)
    return checked(default_factory=default_factory, check=Check(
        allows, f"must be a range [low, high] within [{_number(low)}, {_number(high)}]"))


def _is_tagged(field_type) -> bool:
    """Whether a field holds one of several tagged dataclasses (a Union;
    an optional value, ``T | None``, is not)."""
    args = typing.get_args(field_type)
    optional = len(args) == 2 and type(None) in args
    return typing.get_origin(field_type) in (typing.Union, types.UnionType) and not optional


# The largest magnitude a quantity may have, by the unit its name ends in:
# far beyond anything this 2 m rig means (a simulated hour; 100 m; a lens of
# 10 m), and small enough that a typo such as 1e308 is caught before a
# simulation runs into it.
UNIT_LIMITS = {"_s": (3600.0, "s", "an hour simulated"), "_m": (100.0, "m", "100 m"),
               "_mm": (10000.0, "mm", "10 m")}


def unit_problem(name: str, value) -> str | None:
    """What is wrong with a number of a float field (or a list of numbers)
    whatever its declared rule: NaN, an infinity, or a magnitude beyond its
    unit's ``UNIT_LIMITS`` (a field ``..._s``, ``..._m``, ``..._mm``)."""
    items = value if isinstance(value, list) else [value]
    if not all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in items):
        return None
    for x in items:
        if not math.isfinite(x):
            return f"{name} = {value} must be a finite number"
    bare = name.split(" ")[-1].split(".")[-1]
    for suffix, (limit, unit, meaning) in UNIT_LIMITS.items():
        if bare.endswith(suffix) and any(abs(x) > limit for x in items):
            return (f"{name} = {value} is beyond {limit:g} {unit} ({meaning}), more than "
                    "a simulation of this rig can mean")
    return None


def _numeric(field_type) -> bool:
    return field_type in (float, list[float])


def field_problems(node, where: str = "", joiner: str = ".") -> Iterator[str]:
    """Every value in a dataclass tree that breaks its field's rule, in
    declaration order, named by its dotted key (a tagged value's fields as
    ``servo.estimator !Rls forgetting``, a list's items as ``key[i]``).
    Every float field, declared rule or not, must be finite and within its
    unit's magnitude (``unit_problem``)."""
    hints = typing.get_type_hints(type(node))
    for field in dc.fields(node):
        value = getattr(node, field.name)
        name = f"{where}{joiner}{field.name}" if where else field.name
        problem = None
        for check in field.metadata.get(CHECK, ()):
            if problem := check.problem(name, value):
                break
        if problem is None and _numeric(hints.get(field.name)):
            problem = unit_problem(name, value)
        if problem:
            yield problem
            continue
        # A tagged value: of a Union's variants, or a subclass of the
        # field's declared class (a control law chosen by its tag).
        declared = hints.get(field.name)
        tagged = _is_tagged(declared) or (isinstance(declared, type)
                                          and type(value) is not declared)
        if dc.is_dataclass(value) and not isinstance(value, type):
            yield from _children(value, name, tagged)
        elif isinstance(value, list):
            for i, item in enumerate(value):
                if dc.is_dataclass(item) and not isinstance(item, type):
                    yield from _children(item, f"{name}[{i}]", True)


def _children(value, name: str, tagged: bool) -> Iterator[str]:
    if tagged:
        yield from field_problems(value, f"{name} !{type(value).__name__}", " ")
    else:
        yield from field_problems(value, name)

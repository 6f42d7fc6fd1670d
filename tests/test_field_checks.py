"""One-field rules declared with dataclass fields, and the walk that names
the first value breaking one."""

import dataclasses as dc
import typing

import pytest

from activeeye_drake.field_checks import (at_least, each_of, field_problems, integer_at_least,
                                          number_range, one_of, positive, within)
from activeeye_drake.scenario import ScenarioError, load_scenario


@dc.dataclass
class Fast:
    rate: float = within(0.5, 0, 1, open_low=True)


@dc.dataclass
class Slow:
    steps: int = integer_at_least(3, 1)


@dc.dataclass
class Inner:
    speed: float = positive(1.0)
    mode: str = one_of("a", ("a", "b"))


@dc.dataclass
class Outer:
    inner: Inner = dc.field(default_factory=Inner)
    law: typing.Union[Fast, Slow] = dc.field(default_factory=Fast)
    laws: list[typing.Union[Fast, Slow]] = dc.field(default_factory=list)
    names: list[str] = each_of(lambda: ["x"], ("x", "y"))
    span: list[float] = number_range(lambda: [0.0, 1.0], 0.0, 2.0)
    margin: float = at_least(0.0, 0)


@pytest.mark.parametrize("value, message", [
    (Outer(), None),
    (Outer(inner=Inner(speed=-2.0)), "inner.speed = -2.0 must be a positive number"),
    (Outer(inner=Inner(speed=float("nan"))), "inner.speed = nan must be a positive number"),
    (Outer(inner=Inner(mode="c")), "inner.mode = 'c' must be 'a' or 'b'"),
    (Outer(law=Fast(rate=0.0)), "law !Fast rate = 0.0 must lie in (0, 1]"),
    (Outer(law=Slow(steps=0)), "law !Slow steps = 0 must be an integer >= 1"),
    (Outer(law=Slow(steps=2.5)), "law !Slow steps = 2.5 must be an integer >= 1"),
    (Outer(laws=[Fast(), Slow(steps=-1)]), "laws[1] !Slow steps = -1 must be an integer >= 1"),
    (Outer(names=["x", "z"]), "names has 'z'; each must be one of x, y"),
    (Outer(span=[1.5, 0.5]), "span = [1.5, 0.5] must be a range [low, high] within [0, 2]"),
    (Outer(margin=-0.1), "margin = -0.1 must be a number >= 0"),
])
def test_the_first_broken_rule_is_named(value, message):
    assert next(field_problems(value), None) == message


def test_problems_come_in_declaration_order():
    value = Outer(inner=Inner(speed=0.0), margin=-1.0)
    assert list(field_problems(value)) == ["inner.speed = 0.0 must be a positive number",
                                           "margin = -1.0 must be a number >= 0"]


def test_the_scenario_names_the_list_item_it_refuses():
    """A campaign's estimator is named as the campaign's, not as the servo's."""
    with pytest.raises(ScenarioError, match=r"campaign.estimators\[1\] !Rls forgetting = 2.0 "
                                            r"must lie in \(0, 1\]"):
        load_scenario(scenario_text="{campaign: {estimators: [!Broyden {}, "
                                    "!Rls {forgetting: 2}]}}")


def test_a_field_rule_comes_before_a_rule_relating_it_to_others():
    """A non-positive look time-out is named as such, not as a look that
    arrives after it."""
    with pytest.raises(ScenarioError, match="servo.look_timeout_s = 0.0 must be a positive"):
        load_scenario(scenario_text="{servo: {look_timeout_s: 0}}")

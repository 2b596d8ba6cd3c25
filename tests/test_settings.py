"""Settings classes: exact types, bounds and the dotted key of the first problem."""

from __future__ import annotations

from typing import Annotated, ClassVar

import dataclasses

import pytest
from pydantic import Field, model_validator

from hitl_study.errors import UserInputError
from hitl_study.settings import (
    build_settings,
    invalid,
    nested,
    setting,
    setting_default,
    setting_fields,
    settings,
)

Positive = Annotated[float, Field(gt=0.0)]


@settings
class Inner:
    key_prefix: ClassVar[str] = "inner"
    low: int = setting(1, "low end", ge=0)
    high: int = setting(2, "high end", ge=0)

    @model_validator(mode="after")
    def _ordered(self):
        if self.low >= self.high:
            raise invalid("high", self.high, f"must be above low ({self.low})")
        return self


@settings
class Outer:
    gain: float = setting(1.0, "K, 1/s", ge=0.0)
    steps: int = setting(10, "steps", ge=1)
    fast: bool = setting(False, "fast path")
    caps: tuple[Positive, Positive] = setting((0.1, 0.2), "caps")
    dims: tuple[int, ...] | None = setting(None, "widths", sequence=True)
    inner: nested(Inner) = setting(Inner(), "nested settings")


@pytest.mark.parametrize(("values", "key", "message"), [
    ({"gain": -1}, "gain", "'gain' = -1: expected >= 0.0"),
    ({"gain": "1"}, "gain", "'gain' = '1': expected a number"),
    ({"gain": float("nan")}, "gain", "expected a finite number"),
    ({"steps": 2.0}, "steps", "'steps' = 2.0: expected an integer"),
    ({"fast": 1}, "fast", "'fast' = 1: expected true/false"),
    ({"caps": [0.1]}, "caps", "'caps' = [0.1]: expected 2 values"),
    ({"caps": [0.1, 0.0]}, "caps", "'caps' = 0.0: expected > 0.0"),
    ({"caps": "wide"}, "caps", "expected a list"),
    ({"dims": [8, "x"]}, "dims", "'dims' = 'x': expected an integer"),
    ({"inner": {"low": -1}}, "inner.low", "'inner.low' = -1: expected >= 0"),
    ({"inner": {"low": 3}}, "inner.high", "'inner.high' = 2: must be above low (3)"),
    ({"inner": {"depth": 3}}, "inner.depth", "unknown key (known: high, low)"),
    ({"inner": 5}, "inner", "expected a mapping of Inner fields"),
    ({"speed": 3}, "speed", "unknown setting 'speed' (known: caps, dims, fast, gain, inner, steps)"),
])
def test_a_bad_value_names_its_dotted_key(values, key, message):
    with pytest.raises(UserInputError) as info:
        build_settings(Outer, values, "setting")
    assert info.value.key == key
    assert message in info.value.message


def test_good_values_are_converted_and_frozen():
    built = build_settings(Outer, {"gain": 2, "caps": [0.3, 0.4], "dims": [4]}, "setting")
    assert built.gain == 2.0 and isinstance(built.gain, float)
    assert built.caps == (0.3, 0.4) and built.dims == (4,)
    with pytest.raises(Exception):
        built.gain = 3.0  # type: ignore[misc]
    assert setting_fields(Outer)["gain"].description == "K, 1/s"
    assert setting_default(setting_fields(Outer)["steps"]) == 10
    with pytest.raises(TypeError, match="tuple default"):
        setting([1, 2], "a list default would be shared between instances")


def test_building_directly_or_by_replace_names_the_prefixed_key():
    with pytest.raises(UserInputError) as info:
        Inner(low=5)
    assert info.value.key == "inner.high" and "must be above low (5)" in info.value.message
    with pytest.raises(UserInputError, match="'gain' = -2.0: expected >= 0.0"):
        dataclasses.replace(Outer(), gain=-2.0)
    assert build_settings(Outer, {"inner": {"low": 0, "high": 9}}).inner == Inner(low=0, high=9)

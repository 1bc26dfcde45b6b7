"""architecture.interfaces.json_floats: one JSON spelling of NaN and infinity (bus, trace)."""

from __future__ import annotations

import math

import pytest

from forethought.architecture.interfaces.json_floats import float_to_json, json_float


def test_non_finite_floats_have_one_json_spelling() -> None:
    assert [float_to_json(x) for x in (math.nan, math.inf, -math.inf, 0.5)] == [
        "NaN", "Infinity", "-Infinity", 0.5]
    assert math.isnan(json_float("NaN")) and json_float("-Infinity") == -math.inf
    assert json_float(2) == 2.0
    with pytest.raises(TypeError):
        json_float("nan")
    with pytest.raises(TypeError):
        json_float(True)

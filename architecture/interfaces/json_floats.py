"""Non-finite floats in strict JSON: how every Forethought record spells NaN and infinity.

Standard JSON has no NaN or infinity, and ``null`` could not tell one from
the other, so bus payloads (:mod:`architecture.bus.codec`) and trace lines
(:mod:`architecture.trace`) both write a non-finite float as one of the
strings ``"NaN"``, ``"Infinity"``, ``"-Infinity"`` and read those strings
back as the float. One spelling, here, below both (the bus may not import
the trace).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

#: The strings that stand for the non-finite floats, and the floats they stand for.
NON_FINITE: Mapping[str, float] = {"NaN": math.nan, "Infinity": math.inf, "-Infinity": -math.inf}


def float_to_json(x: float) -> float | str:
    """``x`` itself if finite, else its string: ``"NaN"``, ``"Infinity"`` or ``"-Infinity"``."""
    if math.isfinite(x):
        return x
    return "NaN" if math.isnan(x) else ("Infinity" if x > 0 else "-Infinity")


def json_float(value: Any) -> float:
    """A float read back from JSON: numbers as they are, the strings of :data:`NON_FINITE`
    as the non-finite floats they stand for; anything else is a ``TypeError``."""
    if isinstance(value, str) and value in NON_FINITE:
        return NON_FINITE[value]
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise TypeError(f"expected a number or 'NaN'/'Infinity'/'-Infinity', got {value!r}")
    return float(value)

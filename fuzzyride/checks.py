"""Input checks shared by the floors, raised before any work starts (ValueError)."""

from __future__ import annotations

import math


def check_int(name: str, value, low: int | None = None, high: int | None = None) -> int:
    """``value`` if it is an integer (not a bool) in [low, high]; else ValueError naming
    ``name`` and the range."""
    ok = not isinstance(value, bool) and isinstance(value, int)
    if ok and (low is None or value >= low) and (high is None or value <= high):
        return value
    if low is not None and high is not None:
        span = f" from {low} to {high}"
    elif low is not None:
        span = f" >= {low}"
    elif high is not None:
        span = f" <= {high}"
    else:
        span = ""
    raise ValueError(f"{name} = {value!r} must be an integer{span}")


def is_number(value) -> bool:
    """True for an int or a float, not a bool."""
    return not isinstance(value, bool) and isinstance(value, (int, float))


def check_positive(name: str, value, unit: str = "") -> float:
    """``value`` as a float if it is a finite number > 0 (an int or a float, not a bool);
    else ValueError "NAME = VALUE UNIT must be a finite number > 0", the form the FMUs'
    checks use (fmus/fmi_support.check_positive)."""
    if not (is_number(value) and math.isfinite(value) and value > 0):
        raise ValueError(f"{name} = {value!r}{' ' + unit if unit else ''} must be a finite "
                         "number > 0")
    return float(value)

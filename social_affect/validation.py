"""Checks shared by every entry point, so that bad input fails alike everywhere: before any
work starts, with a ValueError that names the field and what is allowed."""

from __future__ import annotations

import math
from typing import Any

import numpy as np


def require_int(
    name: str, value: Any, minimum: int | None = None, maximum: int | None = None
) -> int:
    """``value`` as a Python int, if it is an integer (Python or numpy, not bool) in range.

    Raises
    ------
    ValueError
        Naming ``name`` and the allowed range.
    """
    if minimum is not None and maximum is not None:
        allowed = f"an integer in {minimum}..{maximum}"
    elif minimum is not None:
        allowed = f"an integer >= {minimum}"
    else:
        allowed = "an integer"
    if isinstance(value, bool | np.bool_) or not isinstance(value, int | np.integer):
        raise ValueError(f"{name} must be {allowed}, got {value!r}")
    if (minimum is not None and value < minimum) or (maximum is not None and value > maximum):
        raise ValueError(f"{name} must be {allowed}, got {value!r}")
    return int(value)


def require_number(name: str, value: Any, positive: bool = False) -> float:
    """``value`` as a finite float (Python or numpy number, not bool); > 0 if ``positive``."""
    allowed = "a finite number" + (" > 0" if positive else "")
    if isinstance(value, bool | np.bool_) or not isinstance(
        value, int | float | np.integer | np.floating
    ):
        raise ValueError(f"{name} must be {allowed}, got {value!r}")
    value = float(value)
    if not math.isfinite(value) or (positive and value <= 0):
        raise ValueError(f"{name} must be {allowed}, got {value!r}")
    return value


def require_detection(value: Any) -> float:
    """A detection probability ``P(visible | agent on the object)`` in (0.5, 1]."""
    if (
        isinstance(value, int | float | np.integer | np.floating)
        and not isinstance(value, bool | np.bool_)
        and 0.5 < float(value) <= 1.0
    ):
        return float(value)
    raise ValueError(f"detection probability must lie in (0.5, 1], got {value!r}")


def is_integer(value: Any) -> bool:
    """Whether ``value`` is a Python or numpy integer (not a bool)."""
    return isinstance(value, int | np.integer) and not isinstance(value, bool | np.bool_)


def is_finite_number(value: Any) -> bool:
    """Whether ``value`` is a finite Python or numpy number (not a bool)."""
    return (
        isinstance(value, int | float | np.integer | np.floating)
        and not isinstance(value, bool | np.bool_)
        and math.isfinite(float(value))
    )


def preview(labels: tuple, limit: int = 8) -> str:
    """The first few labels, for error messages."""
    shown = ", ".join(repr(x) for x in labels[:limit])
    return shown + (", ..." if len(labels) > limit else "")

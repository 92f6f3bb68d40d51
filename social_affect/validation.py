"""Checks shared by every entry point, so that bad input fails alike everywhere: before any
work starts, with a ValueError that names the field and what is allowed."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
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


SELECTIONS: tuple[str, ...] = ("stochastic", "deterministic")
"""Action selection: sample ``softmax(alpha ln marginal)``, or take the argmax."""
STANDINS: tuple[str, ...] = ("self", "prior")
"""Whose belief a theory-of-mind observer simulates for the other: its own prior, or D."""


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


@dataclass(frozen=True)
class Setting:
    """What one agent setting allows: a test of the value, its plain form and, in words, why.

    ``choices`` (a setting naming one of a few strings) and ``bool`` settings describe
    themselves with the caller's ``show``, so a file's errors can read as the file does.
    """

    accepts: Callable[[Any], bool]
    convert: Callable[[Any], Any]
    allowed: str = ""
    choices: tuple[str, ...] = ()

    def describe(self, show: Callable[[Any], str] = repr) -> str:
        if self.choices:
            return "one of " + ", ".join(show(c) for c in self.choices)
        if self.convert is bool:
            return f"{show(True)} or {show(False)}"
        return self.allowed


def _number(test: Callable[[float], bool], allowed: str) -> Setting:
    return Setting(lambda v: is_finite_number(v) and test(float(v)), float, allowed)


def _choice(choices: tuple[str, ...]) -> Setting:
    return Setting(lambda v: isinstance(v, str) and v in choices, str, choices=choices)


AGENT_SETTINGS: dict[str, Setting] = {
    "detection": _number(lambda x: 0.5 < x <= 1.0, "a number in (0.5, 1]"),
    "preference": _number(lambda x: True, "a finite number"),
    "horizon": Setting(lambda v: is_integer(v) and v >= 1, int, "an integer >= 1"),
    "gamma": _number(lambda x: x > 0, "a number > 0"),
    "alpha": _number(lambda x: x > 0, "a number > 0"),
    "selection": _choice(SELECTIONS),
    "tom": Setting(lambda v: isinstance(v, bool | np.bool_), bool),
    "tom_noise": _number(
        lambda x: 0.0 < x <= 1.0, "a number in (0, 1] (epsilon; 0 would make labels certain)"
    ),
    "tom_standin": _choice(STANDINS),
    "contagion": _number(lambda x: 0.0 <= x <= 1.0, "a number in [0, 1]"),
}
"""The rule of every agent setting that is the same wherever an agent is made (the paper's
scenarios, the social agents, an experiment file)."""


def agent_setting(name: str, value: Any) -> Any:
    """``value`` of the agent setting ``name`` in its plain form (float, int, str or bool).

    Raises
    ------
    ValueError
        ``"<name> must be <what is allowed>, got <value>"``.
    """
    rule = AGENT_SETTINGS[name]
    if not rule.accepts(value):
        raise ValueError(f"{name} must be {rule.describe()}, got {value!r}")
    return rule.convert(value)


def preview(labels: tuple, limit: int = 8) -> str:
    """The first few labels, for error messages."""
    shown = ", ".join(repr(x) for x in labels[:limit])
    return shown + (", ..." if len(labels) > limit else "")

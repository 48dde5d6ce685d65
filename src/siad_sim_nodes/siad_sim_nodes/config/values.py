"""Strict readers of YAML values shared by the scenario, dispersion and requirement parsers.

Each raises a ConfigurationError whose message starts with the dotted key and says what is
accepted (one line, the value shown short)."""

from __future__ import annotations

import math
from collections.abc import Iterable
from typing import Any

from ..errors import ConfigurationError


def short(value: Any) -> str:
    """VALUE for a one-line message: its repr, at most 60 characters. Safe for any value a
    file can hold: nested too deep to repr, integers beyond Python's int-to-text limit."""
    try:
        text = repr(value)
    except RecursionError:
        return f"<a {type(value).__name__} nested too deeply>"
    except ValueError:  # an int of more than sys.get_int_max_str_digits() digits
        return f"<an integer of {value.bit_length()} bits>" if isinstance(value, int) else "<a value>"
    return text if len(text) <= 60 else text[:57] + "..."


def key_name(name: Any) -> str:
    """A mapping key as shown in a message: itself if it is plain printable text, else its
    short repr (a key can be anything in YAML: newlines, control characters, numbers, ...)."""
    if isinstance(name, str) and name.isprintable() and 0 < len(name) <= 60:
        return name
    return short(name)


def finite(value: Any) -> bool:
    """VALUE is an int or float (not a bool) that a float holds finitely."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return False
    try:
        return math.isfinite(value)
    except OverflowError:  # an int too large for a float
        return False


def mapping(value: Any, key: str, allowed: Iterable[str]) -> dict:
    """VALUE as a dict whose keys are all in ALLOWED; None gives {}."""
    allowed = tuple(allowed)
    if value is None:
        return {}
    if not isinstance(value, dict):
        raise ConfigurationError(
            f"{key or 'the file'}: accepted is a mapping with keys {', '.join(allowed)}; "
            f"got {type(value).__name__}"
        )
    for name in value:
        if name not in allowed:
            where = f"{key}.{key_name(name)}" if key else key_name(name)
            raise ConfigurationError(f"{where}: unknown key; accepted are {', '.join(allowed)}")
    return value


def number(
    value: Any,
    key: str,
    low: float | None = None,
    high: float | None = None,
    low_open: bool = False,
    nullable: bool = False,
) -> float | None:
    if value is None and nullable:
        return None
    if not finite(value):
        raise ConfigurationError(
            f"{key}={short(value)}: accepted is a finite number" + (" or null" if nullable else "")
        )
    if low is not None and (value <= low if low_open else value < low):
        raise ConfigurationError(
            f"{key}={short(value)}: accepted is a number {'>' if low_open else '>='} {low:g}"
        )
    if high is not None and value > high:
        raise ConfigurationError(f"{key}={short(value)}: accepted is a number <= {high:g}")
    return float(value)


def integer(value: Any, key: str, low: int | None = None, high: int | None = None) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise ConfigurationError(f"{key}={short(value)}: accepted is an integer")
    if (low is not None and value < low) or (high is not None and value > high):
        raise ConfigurationError(f"{key}={short(value)}: accepted is an integer in [{low}, {high}]")
    return int(value)


def text(value: Any, key: str, choices: Iterable[str] | None = None) -> str:
    choices = tuple(choices) if choices is not None else None
    if not isinstance(value, str):
        raise ConfigurationError(
            f"{key}={short(value)}: accepted is a string"
            + (f", one of {', '.join(choices)}" if choices else "")
        )
    if choices is not None and value not in choices:
        raise ConfigurationError(f"{key}={short(value)}: accepted are {', '.join(choices)}")
    return value

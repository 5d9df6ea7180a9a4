"""Input checks that raise errors naming the offending field and its allowed range."""

from __future__ import annotations

import enum
import math
import numbers
from collections.abc import Sequence


class ConfigError(ValueError):
    """A configuration or input value outside its allowed range."""


class Choice(enum.StrEnum):
    """A string-valued enum: its members compare, hash, format and print (repr too) as their
    values, so configs, logs, outputs and messages hold the same strings as plain text."""

    def __repr__(self) -> str:
        return repr(self.value)


def _as_float(name: str, value: object) -> float:
    """`value` as a float, or raise naming `name` if it is not a real number."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ConfigError(f"{name} = {show(value)}: must be a number")
    try:
        return float(value)
    except OverflowError as err:
        raise ConfigError(f"{name} = {show(value)}: is too large, must be a finite "
                          "number") from err


SHOW_CHARS = 60  #: longer values are shortened when echoed in an error


def show(value: object, limit: int = SHOW_CHARS) -> str:
    """`value` as YAML-ish text for an error message, shortened beyond `limit` characters."""
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int) and value.bit_length() > 200:
        return f"an integer of {len(str(value)) if value.bit_length() < 10_000 else 'many'} digits"
    text = repr(value)
    if len(text) > limit:
        if isinstance(value, str):  # keep the quotes paired
            return f"{repr(value[:limit - 5])[:-1]}...' ({len(value)} characters)"
        text = f"{text[:limit - 3]}... ({len(text)} characters)"
    return text


def check_finite(name: str, value: float) -> float:
    """Return `value` as float, or raise if it is not a number, NaN or infinite."""
    value = _as_float(name, value)
    if not math.isfinite(value):
        raise ConfigError(f"{name} = {value}: must be a finite number")
    return value


def check_range(
    name: str,
    value: float,
    lo: float = -math.inf,
    hi: float = math.inf,
    *,
    lo_open: bool = False,
    hi_open: bool = False,
    unit: str = "",
) -> float:
    """Return `value` as float if it lies in the interval, else raise naming the interval.

    The interval is [lo, hi], with either end open when `lo_open`/`hi_open`.
    Infinite ends are always open. NaN and non-numbers are always rejected.
    """
    value = value if type(value) is float else _as_float(name, value)
    lo_open = lo_open or math.isinf(lo)
    hi_open = hi_open or math.isinf(hi)
    below = value <= lo if lo_open else value < lo
    above = value >= hi if hi_open else value > hi
    if math.isnan(value) or below or above:
        left = "(" if lo_open else "["
        right = ")" if hi_open else "]"
        suffix = f" {unit}" if unit else ""
        raise ConfigError(
            f"{name} = {value}{suffix}: must be in {left}{_fmt(lo)}, {_fmt(hi)}{right}{suffix}"
        )
    return value


def check_positive(name: str, value: float, unit: str = "") -> float:
    """Return `value` if it is finite and > 0."""
    return check_range(name, value, 0.0, math.inf, lo_open=True, unit=unit)


def check_integer(name: str, value: int, lo: int, hi: int) -> int:
    """Return `value` if it is an integer in [lo, hi]."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or not lo <= value <= hi:
        raise ConfigError(f"{name} = {show(value)}: must be an integer in [{lo}, {hi}]")
    return int(value)


def check_choice(name: str, value: str, choices: Sequence[str]) -> str:
    """Return `value` if it is one of `choices`."""
    if not isinstance(value, str) or value not in choices:
        raise ConfigError(f"{name} = {show(value)}: must be one of {list(choices)}")
    return value


def _fmt(x: float) -> str:
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    return f"{x:g}"



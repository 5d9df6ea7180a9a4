"""Input checks that raise errors naming the offending field and its allowed range."""

from __future__ import annotations

import dataclasses as dc
import math
import numbers
import typing
from collections.abc import Sequence
from pathlib import Path
from typing import TypeVar

from pydrake.common.yaml import yaml_load_typed

T = TypeVar("T")


class ConfigError(ValueError):
    """A configuration or input value outside its allowed range."""


def _as_float(name: str, value: object) -> float:
    """`value` as a float, or raise naming `name` if it is not a real number."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ConfigError(f"{name} = {_show(value)}: must be a number")
    try:
        return float(value)
    except OverflowError as err:
        raise ConfigError(f"{name} = {_show(value)}: is too large, must be a finite "
                          "number") from err


def _show(value: object) -> str:
    from drake_dcm.yaml_input import show

    return show(value)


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
    value = _as_float(name, value)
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
        raise ConfigError(f"{name} = {_show(value)}: must be an integer in [{lo}, {hi}]")
    return int(value)


def check_choice(name: str, value: str, choices: Sequence[str]) -> str:
    """Return `value` if it is one of `choices`."""
    if not isinstance(value, str) or value not in choices:
        raise ConfigError(f"{name} = {_show(value)}: must be one of {list(choices)}")
    return value


def _fmt(x: float) -> str:
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    return f"{x:g}"


def _resolve_field_types(schema: object, seen: set | None = None) -> None:
    """Replace string annotations (from `from __future__ import annotations`) with types.

    `yaml_load_typed` reads `dataclasses.fields(schema)[i].type`, which is a
    string under postponed evaluation; resolve them once, recursively.
    """
    seen = set() if seen is None else seen
    if schema in seen:
        return
    if dc.is_dataclass(schema) and isinstance(schema, type):
        seen.add(schema)
        hints = typing.get_type_hints(schema)
        for field in dc.fields(schema):
            field.type = hints[field.name]
            _resolve_field_types(field.type, seen)
    for arg in typing.get_args(schema):
        _resolve_field_types(arg, seen)


def load_yaml(schema: type[T], path: str | Path | None = None, *, text: str | None = None) -> T:
    """Load a dataclass config with `yaml_load_typed`, then run its `validate()`.

    The text, its YAML syntax and the document's shape are checked first
    (`drake_dcm.yaml_input`), so unknown keys, wrong types and shapes,
    syntax errors and out-of-range values all raise `ConfigError` naming the
    file and the field. A mapping in the YAML replaces the default mapping
    rather than merging into it (a robot's joint seeds must not inherit
    another robot's).
    """
    from drake_dcm.yaml_input import check_shape, parse_yaml, read_yaml_text, shorten_quoted

    if (path is None) == (text is None):
        raise ValueError("load_yaml needs exactly one of path or text")
    where = str(path) if path is not None else "<text>"
    if path is not None:
        text = read_yaml_text(path)
    document = parse_yaml(text, where)
    if document is None:
        raise ConfigError(f"{where}: the file is empty: must be a mapping of the "
                          f"{schema.__name__} fields")
    _resolve_field_types(schema)
    try:
        check_shape(document, schema)
    except ConfigError as err:
        raise ConfigError(f"{where}: {err}") from err
    try:
        config = yaml_load_typed(schema=schema, data=text, retain_map_defaults=False)
    except (RuntimeError, ValueError, TypeError) as err:
        raise ConfigError(f"{where}: {err}") from err
    validate = getattr(config, "validate", None)
    if validate is not None:
        try:
            validate()
        except ConfigError as err:
            raise ConfigError(f"{where}: {shorten_quoted(str(err))}") from err
    return config

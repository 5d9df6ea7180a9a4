"""Every JSON file and line drake_dcm writes: valid JSON, with null for NaN and infinities."""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from pathlib import Path

import numpy as np


def to_json_data(value: object) -> object:
    """`value` with numpy scalars and arrays as Python numbers and lists, tuples as lists, and
    every NaN or infinite float replaced by None (JSON null)."""
    if isinstance(value, Mapping):
        return {str(k): to_json_data(v) for k, v in value.items()}
    if isinstance(value, np.ndarray):
        return to_json_data(value.tolist())
    if isinstance(value, (list, tuple)):
        return [to_json_data(v) for v in value]
    if isinstance(value, np.generic):
        return to_json_data(value.item())
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def json_text(value: object, indent: int | None = 2) -> str:
    """`value` as strict JSON text (`allow_nan=False`: NaN and inf become null first)."""
    return json.dumps(to_json_data(value), indent=indent, allow_nan=False)


def write_json(path: str | Path, value: object, indent: int | None = 2) -> None:
    """Write `value` to `path` as strict JSON with a trailing newline."""
    Path(path).write_text(json_text(value, indent) + "\n")

"""Reading YAML input: the file's text, its syntax, and its shape against a dataclass schema.

`read_yaml_text` turns a path into UTF-8 text or a `ConfigError` (not found, a
directory, too long, not UTF-8, NUL bytes). `parse_yaml` reports syntax
errors with their line and column, and rejects duplicate keys, unknown tags
and complex keys. `check_shape` walks the parsed document along the schema's
field types before Drake's typed loader sees it, so every wrong type, wrong
shape, unknown key (including keys starting with "_") and unrepresentable
number is reported with its field path, list indices included
(`push.force[1]`). Values are echoed shortened (`show`). `load_yaml` runs
these checks, Drake's `yaml_load_typed` and the config's `validate()`.
"""

from __future__ import annotations

import dataclasses as dc
import math
import re
import types
import typing
from collections.abc import Mapping
from pathlib import Path
from typing import TypeVar

import yaml
from pydrake.common.yaml import yaml_load_typed

from drake_dcm.validation import SHOW_CHARS, ConfigError, show

T = TypeVar("T")

MAX_FILE_BYTES = 1_000_000  #: a scenario or robot file is a few kB
MAX_PATH_CHARS = 1024  #: characters of a path given in a file or on the command line
MAX_NAME_CHARS = 255  #: characters of one path component (the file system's limit)
MAX_STRING_CHARS = 1024  #: characters of any string value
MAX_LIST_ENTRIES = 10_000  #: entries of any list or mapping value
MAX_INTEGER = 2**53  #: larger integers do not survive the conversion to float


_LONG_QUOTED = re.compile(rf"'([^'\n]{{{SHOW_CHARS + 1},}})'")


def shorten_quoted(message: str) -> str:
    """`message` with every quoted value longer than `SHOW_CHARS` shortened (as `show` does):
    a net under the messages that echo names with `!r`."""
    return _LONG_QUOTED.sub(lambda m: show(m.group(1)), message)


def check_path_text(name: str, value: object) -> str:
    """Return `value` if it can name a file: a non-empty string without NUL or control
    characters, at most `MAX_PATH_CHARS` long, each component at most `MAX_NAME_CHARS`."""
    if not isinstance(value, str) or not value:
        raise ConfigError(f"{name} = {show(value)}: must be a non-empty path")
    if any(ord(c) < 32 for c in value):
        raise ConfigError(f"{name} = {show(value)}: must not contain NUL or control characters")
    if len(value) > MAX_PATH_CHARS:
        raise ConfigError(f"{name} = {show(value)}: is {len(value)} characters long, must be at "
                          f"most {MAX_PATH_CHARS}")
    longest = max(Path(value).parts, key=len, default="")
    if len(longest) > MAX_NAME_CHARS:
        raise ConfigError(f"{name} = {show(value)}: has a component of {len(longest)} "
                          f"characters, must be at most {MAX_NAME_CHARS}")
    return value


def read_yaml_text(path: str | Path) -> str:
    """The UTF-8 text of a YAML file (a leading byte-order mark is dropped)."""
    where = check_path_text("file", str(path))
    p = Path(path)
    try:
        if p.is_dir():
            raise ConfigError(f"{where}: is a directory, must be a YAML file")
        if not p.is_file():
            raise ConfigError(f"{where}: file not found")
        size = p.stat().st_size
        if size > MAX_FILE_BYTES:
            raise ConfigError(f"{where}: is {size} bytes, a YAML input must be at most "
                              f"{MAX_FILE_BYTES}")
        data = p.read_bytes()
    except OSError as err:
        raise ConfigError(f"{where}: cannot be read: {err.strerror}") from err
    if data.startswith((b"\xff\xfe", b"\xfe\xff")):
        raise ConfigError(f"{where}: is UTF-16 text, must be UTF-8")
    if b"\x00" in data:
        raise ConfigError(f"{where}: holds NUL bytes: not a text file, must be UTF-8 YAML")
    try:
        return data.decode("utf-8").removeprefix("\ufeff")
    except UnicodeDecodeError as err:
        line = data[:err.start].count(b"\n") + 1
        raise ConfigError(f"{where}:{line}: byte {err.start} is not UTF-8: must be UTF-8 "
                          "text") from err


class _StrictLoader(yaml.SafeLoader):
    """PyYAML's safe loader that also rejects duplicate keys."""

    def construct_mapping(self, node, deep=False):
        if isinstance(node, yaml.MappingNode):
            seen = set()
            for key_node, _ in node.value:
                if key_node.tag == "tag:yaml.org,2002:merge" or \
                        not isinstance(key_node, yaml.ScalarNode):
                    continue
                if key_node.value in seen:
                    raise yaml.constructor.ConstructorError(
                        None, None, f"duplicate key {show(key_node.value)}", key_node.start_mark)
                seen.add(key_node.value)
        return super().construct_mapping(node, deep)


def parse_yaml(text: str, where: str) -> object:
    """The document in `text` as plain Python data; syntax errors name the line and column."""
    loader = _StrictLoader(text)
    try:
        return loader.get_single_data()
    except yaml.MarkedYAMLError as err:
        mark = err.problem_mark or err.context_mark
        problem = " ".join(str(err.problem or err.context or "invalid YAML").split())
        at = f":{mark.line + 1}:{mark.column + 1}" if mark is not None else ""
        raise ConfigError(f"{where}{at}: YAML syntax error: {problem}") from err
    except yaml.reader.ReaderError as err:
        line = text[:err.position].count("\n") + 1
        raise ConfigError(f"{where}:{line}: character {err.character!r} is not allowed in "
                          "YAML") from err
    except yaml.YAMLError as err:
        raise ConfigError(f"{where}: YAML error: {show(str(err), 200)}") from err
    except RecursionError as err:
        raise ConfigError(f"{where}: the YAML is nested too deeply") from err
    except ValueError as err:  # e.g. an integer of more than 4300 digits
        raise ConfigError(f"{where}: {show(str(err), 200)}") from err
    finally:
        loader.dispose()


def describe(schema: object) -> str:
    """What a value of type `schema` must be, in words."""
    args = typing.get_args(schema)
    if _is_union(schema):
        return " or ".join("null" if a is type(None) else describe(a) for a in args)
    if _fields(schema) is not None:
        return f"a mapping with keys among {list(_fields(schema))}"
    origin = typing.get_origin(schema)
    if origin is list:
        return f"a list of {_plural(args[0])}"
    if origin is dict:
        return f"a mapping from names to {_plural(args[1])}"
    return {float: "a number", int: "an integer", bool: "true or false",
            str: "a string"}.get(schema, str(schema))


def _plural(schema: object) -> str:
    return {float: "numbers", int: "integers", bool: "booleans", str: "strings"}.get(
        schema, describe(schema))


def _is_union(schema: object) -> bool:
    return typing.get_origin(schema) in (typing.Union, types.UnionType)


def _fields(schema: object) -> dict[str, object] | None:
    """Field name -> type of a dataclass or of a Drake struct (`MultibodyPlantConfig`,
    `SimulatorConfig`: their `__fields__`), else None."""
    if dc.is_dataclass(schema):
        return {f.name: f.type for f in dc.fields(schema)}
    drake_fields = getattr(schema, "__fields__", None) if isinstance(schema, type) else None
    if isinstance(drake_fields, tuple):
        return {f.name: f.type for f in drake_fields}
    return None


def _fits(value: object, schema: object) -> bool:
    """Whether `value` is of the kind `schema` asks for (a union picks its alternative)."""
    if schema is type(None):
        return value is None
    if _fields(schema) is not None or typing.get_origin(schema) is dict:
        return isinstance(value, Mapping)
    if typing.get_origin(schema) is list:
        return isinstance(value, list)
    if schema in (float, int):
        return isinstance(value, (int, float, str)) and not isinstance(value, bool)
    return isinstance(value, schema) if isinstance(schema, type) else True


def check_shape(value: object, schema: object, path: str = "") -> None:
    """Raise `ConfigError` naming the field where `value` does not fit `schema`.

    `value` is a parsed YAML node, `schema` a field type: a dataclass, list[X],
    dict[str, X], a union (X | None, X | str), float, int, bool or str.
    """
    here = path or "the document"
    if _is_union(schema):
        for alternative in typing.get_args(schema):
            if _fits(value, alternative):
                return check_shape(value, alternative, path)
        raise ConfigError(f"{here} = {show(value)}: must be {describe(schema)}")
    if not _fits(value, schema):
        raise ConfigError(f"{here} = {show(value)}: must be {describe(schema)}")
    if isinstance(value, (Mapping, list)) and len(value) > MAX_LIST_ENTRIES:
        raise ConfigError(f"{here} has {len(value)} entries: must have at most "
                          f"{MAX_LIST_ENTRIES}")
    fields = _fields(schema)
    if fields is not None:
        for key, item in value.items():
            if not isinstance(key, str):
                raise ConfigError(f"{here}: key {show(key)} is not a field name: must be one of "
                                  f"{list(fields)}")
            name = f"{path}.{key}" if path else key
            if key not in fields:
                label = name if len(name) <= 2 * SHOW_CHARS else \
                    f"{name[:2 * SHOW_CHARS - 3]}... ({len(name)} characters)"
                raise ConfigError(f"{label}: unknown key: must be one of {list(fields)}")
            check_shape(item, fields[key], name)
    elif typing.get_origin(schema) is dict:
        key_type, item_type = typing.get_args(schema)
        for key, item in value.items():
            if not isinstance(key, key_type):
                raise ConfigError(f"{here}: key {show(key)}: must be {describe(key_type)}")
            label = f"{path}[{key if len(str(key)) <= SHOW_CHARS else show(key)}]"
            if isinstance(key, str):
                check_shape(key, str, label)
            check_shape(item, item_type, label)
    elif typing.get_origin(schema) is list:
        (item_type,) = typing.get_args(schema)
        for i, item in enumerate(value):
            check_shape(item, item_type, f"{path}[{i}]")
    elif schema in (float, int) and isinstance(value, str):
        # YAML 1.1 reads 1e7 as a string; Drake's loader converts it with float() or int()
        try:
            number = schema(value)
        except ValueError:
            raise ConfigError(f"{here} = {show(value)}: must be {describe(schema)}") from None
        if not math.isfinite(number) or abs(number) > (1e300 if schema is float else MAX_INTEGER):
            raise ConfigError(f"{here} = {show(value)}: must be a finite number")
    elif schema is float:
        if isinstance(value, int) and abs(value) > 1e300:
            raise ConfigError(f"{here} = {show(value)}: is too large, must be a finite number")
        if not math.isfinite(value):
            raise ConfigError(f"{here} = {show(value)}: must be a finite number")
    elif schema is int:
        if isinstance(value, float) and not value.is_integer():
            raise ConfigError(f"{here} = {show(value)}: must be an integer")
        if abs(value) > MAX_INTEGER:
            raise ConfigError(f"{here} = {show(value)}: is too large, must be an integer of "
                              f"magnitude at most 2**53")
    elif schema is str:
        if len(value) > MAX_STRING_CHARS:
            raise ConfigError(f"{here} = {show(value)}: is {len(value)} characters long, must "
                              f"be at most {MAX_STRING_CHARS}")
        if "\x00" in value:
            raise ConfigError(f"{here} = {show(value)}: must not contain NUL characters")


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
    return _load_checked(schema, text, document, where, where, retain_map_defaults=False)


def _load_checked(schema: type[T], text: str, document: object, where: str, validated: str,
                  **options) -> T:
    """`text` (parsed: `document`) through the shape check and `yaml_load_typed(**options)`,
    errors naming `where`, then the config's `validate()`, errors naming `validated`."""
    try:
        check_shape(document, schema)
        config = yaml_load_typed(schema=schema, data=text, **options)
    except (ConfigError, RuntimeError, ValueError, TypeError) as err:
        raise ConfigError(f"{where}: {err}") from err
    validate = getattr(config, "validate", None)
    if validate is not None:
        try:
            validate()
        except ConfigError as err:
            raise ConfigError(f"{validated}: {shorten_quoted(str(err))}") from err
    return config


def overlay_yaml(config: T, text: str, name: str, where: str) -> T:
    """`config` with the YAML mapping `text` layered over it, as Drake's `hardware_sim` does
    (`yaml_load_typed(defaults=config)`: keys the text leaves out keep the config's values),
    then validated. `text` is checked as a file is, with errors naming `name` (a
    command-line flag); `validate()`'s errors name `where` and `name`."""
    if len(text.encode()) > MAX_FILE_BYTES or "\x00" in text:
        raise ConfigError(f"{name}: must be at most {MAX_FILE_BYTES} bytes of text without NUL "
                          "characters")
    document = parse_yaml(text, name)
    if not isinstance(document, Mapping):
        raise ConfigError(f"{name} = {show(text)}: must be a YAML mapping of "
                          f"{type(config).__name__} fields, as {{run: {{duration: 2}}}}")
    return _load_checked(type(config), text, document, name, f"{where} with {name}",
                         defaults=config)

"""Reading and writing a WalkConfig (`biped_drake.config`) as YAML.

``load_config(path)`` checks the untyped YAML first (unknown keys, non-mapping sections,
values of the wrong kind, duplicate keys: a ConfigError naming the field and the file), then
loads it with ``pydrake.common.yaml.yaml_load_typed`` and validates the result;
``dump_config`` writes one back (``yaml_dump_typed``); ``config_to_dict`` gives a plain dict.

Imports: yaml, pydrake.common.yaml, biped_drake.config.
"""

import copy
import dataclasses
import re
import typing
from pathlib import Path

import yaml
from pydrake.common.yaml import yaml_dump_typed, yaml_load_typed

from biped_drake.config import (
    CommandConfig,
    ConfigError,
    ContactConfig,
    GaitConfig,
    PostureConfig,
    PushConfig,
    WalkConfig,
)

__all__ = ["config_to_dict", "dump_config", "load_config"]

_SECTIONS = {"gait": GaitConfig, "posture": PostureConfig, "contact": ContactConfig}


_DECIMAL = re.compile(r"^[+-]?(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?$")


def _is_number(value) -> bool:
    """Return True for a YAML number: an int or float, or a decimal string such as '1e-1'
    (YAML 1.2 reads it as a number, YAML 1.1 parsers as a string; Drake's typed loader
    reads it as a number)."""
    if isinstance(value, bool):
        return False
    return isinstance(value, (int, float)) or (
        isinstance(value, str) and bool(_DECIMAL.match(value))
    )


def _check_keys(data, schema, where: str, prefix: str = "") -> None:
    """Raise ConfigError for unknown keys or non-mapping sections in untyped YAML data."""
    if not isinstance(data, dict):
        if not prefix:
            raise ConfigError(where, f"must hold a mapping of fields, got {data!r}")
        raise ConfigError(
            prefix.rstrip("."), f"must be a mapping of fields, got {data!r} (in {where})"
        )
    known = {f.name: f for f in dataclasses.fields(schema)}
    for key, value in data.items():
        name = f"{prefix}{key}"
        if key not in known:
            raise ConfigError(
                name, f"unknown field (in {where}); known fields: {', '.join(sorted(known))}"
            )
        kind = known[key].type  # a real type: pydrake's yaml needs them (no string annotations)
        if prefix == "" and key in _SECTIONS:
            _check_keys(value, _SECTIONS[key], where, prefix=f"{name}.")
        elif kind in (list[PushConfig], list[CommandConfig]):
            what = "pushes" if kind == list[PushConfig] else "commands"
            if not isinstance(value, list):
                raise ConfigError(name, f"must be a list of {what}, got {value!r} (in {where})")
            item_schema = PushConfig if kind == list[PushConfig] else CommandConfig
            for i, item in enumerate(value):
                _check_keys(item, item_schema, where, prefix=f"{name}[{i}].")
        elif kind == typing.Optional[float] and not _is_number(value):  # noqa: UP045
            raise ConfigError(name, f"must be a number, got {value!r} (in {where})")
        elif kind is float and not _is_number(value):
            raise ConfigError(name, f"must be a number, got {value!r} (in {where})")
        elif kind is int and (isinstance(value, bool) or not isinstance(value, int)):
            raise ConfigError(name, f"must be an integer, got {value!r} (in {where})")
        elif kind is bool and not isinstance(value, bool):
            raise ConfigError(name, f"must be true or false, got {value!r} (in {where})")
        elif kind is str and not isinstance(value, str):
            raise ConfigError(name, f"must be a string, got {value!r} (in {where})")
        elif kind == list[float] and not (
            isinstance(value, list) and all(_is_number(v) for v in value)
        ):
            raise ConfigError(name, f"must be a list of numbers, got {value!r} (in {where})")


class _UniqueKeyLoader(yaml.SafeLoader):
    """PyYAML's safe loader that rejects a key repeated in one mapping."""


def _unique_mapping(loader, node, deep=False):
    seen = set()
    for key_node, _ in node.value:
        key = loader.construct_object(key_node, deep=deep)
        if key in seen:
            raise yaml.constructor.ConstructorError(
                None, None, f"duplicate key {key!r}", key_node.start_mark
            )
        seen.add(key)
    return loader.construct_mapping(node, deep)


_UniqueKeyLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _unique_mapping)


def _read_text(path: Path) -> str:
    """Return the UTF-8 text of a config file, or raise ConfigError naming what it is not."""
    try:
        data = path.read_bytes()
    except OSError as err:
        raise ConfigError(str(path), f"cannot read the file: {err.strerror or err}") from None
    if b"\0" in data:
        raise ConfigError(str(path), "a binary file, not a YAML text file")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as err:
        raise ConfigError(
            str(path), f"not a UTF-8 text file (byte 0x{data[err.start]:02x} at offset {err.start})"
        ) from None


def load_config(path, defaults: WalkConfig | None = None) -> WalkConfig:
    """Return the validated WalkConfig of a YAML file; fields absent from it keep `defaults`.

    Raises FileNotFoundError for a missing file, ConfigError (naming the field, or the file)
    for a folder, a binary or non-UTF-8 file, invalid YAML, a duplicate key, an unknown
    field or a bad value. Numbers may be written as YAML 1.2 allows (``1e-1``).
    """
    path = Path(path)
    if path.is_dir():
        raise ConfigError(str(path), "is a directory, not a YAML file")
    if not path.is_file():
        raise FileNotFoundError(f"config file not found: {path}")
    text = _read_text(path)
    base = copy.deepcopy(defaults) if defaults is not None else WalkConfig()
    if not text.strip():
        return base
    where = str(path)
    try:
        raw = yaml.load(text, Loader=_UniqueKeyLoader)  # a SafeLoader subclass
    except yaml.YAMLError as err:
        first = str(err).strip().splitlines()
        problem = getattr(err, "problem", None)
        mark = getattr(err, "problem_mark", None)
        what = f"{problem} (line {mark.line + 1})" if problem and mark else first[-1]
        raise ConfigError(where, f"not valid YAML: {what}") from None
    if raw is None:
        return base
    _check_keys(raw, WalkConfig, where)
    try:
        config = yaml_load_typed(schema=WalkConfig, data=text, defaults=base)
    except ConfigError:
        raise
    except (RuntimeError, ValueError, TypeError, AssertionError) as err:
        first = str(err).strip().splitlines()[0] if str(err).strip() else type(err).__name__
        raise ConfigError(where, first) from err
    try:  # yaml_load_typed sets fields after construction: validate the result
        config.validate()
    except ConfigError as err:
        raise ConfigError(err.field, f"{err.reason} (in {where})") from None
    return config


def dump_config(config: WalkConfig) -> str:
    """Return the YAML text of a config (all fields), loadable again by load_config."""
    return yaml_dump_typed(config)


def config_to_dict(config: WalkConfig) -> dict:
    """Return the config as a plain JSON-serializable dict (nested sections as dicts)."""
    return dataclasses.asdict(config)

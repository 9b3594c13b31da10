"""ROS parameters → a configuration dataclass, typed by the dataclass's defaults (no rclpy here).

YAML and ``-p name:=value`` give loosely typed values (an integer where a float is meant, a list for
a tuple); nodes declare every field of their configuration as a parameter, then build it here, so
that a misspelt or mistyped parameter is an error naming it, never silently ignored.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterable, Mapping
from typing import Any


def _is_parameter(value: object) -> bool:
    if isinstance(value, tuple):  # non-empty: an empty list has no parameter type in ROS
        return bool(value) and all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in value)
    return isinstance(value, (bool, int, float, str))


def scalar_fields(config: type | object, prefix: str = "") -> dict[str, Any]:
    """The parameters of a configuration dataclass (or instance) with their defaults.

    Numbers, strings, booleans and tuples of numbers are parameters; a nested dataclass gives
    dotted names (``uplink.bandwidth_bps``), as a nested YAML mapping does in a params file.
    """
    instance = config() if isinstance(config, type) else config
    found: dict[str, Any] = {}
    for f in dataclasses.fields(instance):  # type: ignore[arg-type]
        value = getattr(instance, f.name)
        if dataclasses.is_dataclass(value):
            found.update(scalar_fields(value, f"{prefix}{f.name}."))
        elif _is_parameter(value):
            found[prefix + f.name] = value
    return found


def _coerce(name: str, default: object, raw: object) -> object:
    try:
        if isinstance(default, bool):
            if not isinstance(raw, bool):
                raise TypeError
            return raw
        if isinstance(default, tuple):
            return tuple(float(x) for x in raw)  # type: ignore[union-attr]
        if isinstance(default, int):
            if isinstance(raw, float) and not raw.is_integer():
                raise TypeError
            return int(raw)  # type: ignore[call-overload]
        if isinstance(default, float):
            return float(raw)  # type: ignore[arg-type]
        return str(raw)
    except (TypeError, ValueError):
        kind = type(default).__name__
        raise ValueError(f"parameter {name} must be a {kind} like {default!r}, got {raw!r}") from None


def _rebuild(instance: Any, typed: Mapping[str, object]) -> Any:
    changes: dict[str, object] = {}
    for f in dataclasses.fields(instance):
        value = getattr(instance, f.name)
        if dataclasses.is_dataclass(value):
            inner = {k.partition(".")[2]: v for k, v in typed.items() if k.startswith(f.name + ".")}
            if inner:
                changes[f.name] = _rebuild(value, inner)
        elif f.name in typed:
            changes[f.name] = typed[f.name]
    return dataclasses.replace(instance, **changes)  # runs the dataclass's own checks


def from_parameters[Config](config: type[Config] | Config, values: Mapping[str, object], what: str) -> Config:
    """The configuration with ``values`` (dotted names for nested ones), each converted to its
    default's type; ValueError names an unknown or mistyped one."""
    instance = config() if isinstance(config, type) else config
    known = scalar_fields(instance)
    unknown = sorted(set(values) - set(known))
    if unknown:
        raise ValueError(f"unknown {what} parameters {unknown}")
    return _rebuild(instance, {name: _coerce(name, known[name], raw) for name, raw in values.items()})


def check_known(given: Iterable[str], declared: Iterable[str], node: str) -> None:
    """ValueError for a parameter given (params file, ``-p``) that the node never declared.

    rclpy silently ignores such overrides; a misspelt name in a YAML file would then be a default
    quietly in force. The nodes pass rclpy's ``Node._parameter_overrides`` and ``Node._parameters``: Jazzy's rclpy
    has no public accessor for the overrides it was given (the alternative, ``automatically_declare_parameters_
    from_overrides``, declares every one of them, so a misspelt name is then a declared parameter, not an error).
    """
    unknown = sorted(set(given) - set(declared))
    if unknown:
        raise ValueError(f"unknown {node} parameters {unknown}")


def parse_windows(text: str, name: str) -> tuple[tuple[float, float], ...]:
    """Time windows as a string parameter: ``"10:20, 35.5:40"`` → ((10, 20), (35.5, 40)) simulated
    seconds (a list of pairs has no ROS parameter type); ValueError names ``name`` and the bad part."""
    windows = []
    for part in filter(None, (p.strip() for p in text.split(","))):
        try:
            start, end = (float(x) for x in part.split(":"))
        except ValueError:
            raise ValueError(f"{name}: {part!r} is not start:end in simulated seconds") from None
        windows.append((start, end))
    return tuple(windows)

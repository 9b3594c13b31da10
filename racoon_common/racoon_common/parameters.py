"""ROS parameters → a configuration dataclass, typed by the dataclass's defaults (no rclpy here).

YAML and ``-p name:=value`` give loosely typed values (an integer where a float is meant, a list for
a tuple); nodes declare every field of their configuration as a parameter, then build it here, so
that a misspelt or mistyped parameter is an error naming it, never silently ignored.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterable, Mapping
from typing import Any


def scalar_fields(cls: type) -> dict[str, Any]:
    """The fields of ``cls`` that are parameters (numbers, strings, booleans, tuples of numbers) with defaults."""
    defaults = cls()
    return {
        f.name: getattr(defaults, f.name)
        for f in dataclasses.fields(cls)
        if isinstance(getattr(defaults, f.name), (bool, int, float, str, tuple))
    }


def from_parameters[Config](cls: type[Config], values: Mapping[str, object], what: str) -> Config:
    """``cls(**values)`` with each value converted to its default's type; ValueError names a bad one."""
    known = scalar_fields(cls)
    unknown = sorted(set(values) - set(known))
    if unknown:
        raise ValueError(f"unknown {what} parameters {unknown}")
    typed: dict[str, object] = {}
    for name, raw in values.items():
        default = known[name]
        try:
            if isinstance(default, bool):
                if not isinstance(raw, bool):
                    raise TypeError
                typed[name] = raw
            elif isinstance(default, tuple):
                typed[name] = tuple(float(x) for x in raw)  # type: ignore[union-attr]
            elif isinstance(default, int):
                if isinstance(raw, float) and not raw.is_integer():
                    raise TypeError
                typed[name] = int(raw)  # type: ignore[call-overload]
            elif isinstance(default, float):
                typed[name] = float(raw)  # type: ignore[arg-type]
            else:
                typed[name] = str(raw)
        except (TypeError, ValueError):
            kind = type(default).__name__
            raise ValueError(f"parameter {name} must be a {kind} like {default!r}, got {raw!r}") from None
    return cls(**typed)


def check_known(given: Iterable[str], declared: Iterable[str], node: str) -> None:
    """ValueError for a parameter given (params file, ``-p``) that the node never declared.

    rclpy silently ignores such overrides; a misspelt name in a YAML file would then be a default
    quietly in force.
    """
    unknown = sorted(set(given) - set(declared))
    if unknown:
        raise ValueError(f"unknown {node} parameters {unknown}")

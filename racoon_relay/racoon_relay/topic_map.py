"""The relay's topic map (YAML): which topics cross between the domains, with which QoS and link policy."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import yaml

from racoon_relay.link import KINDS

QOS_KINDS = ("state", "joint_command", "telecommand", "telemetry", "status", "diagnostics")


@dataclass(frozen=True)
class Route:
    source: str  # topic on the sending side
    destination: str  # topic on the receiving side
    type_name: str  # package/msg/Name
    qos: str  # a kind of racoon_common.qos
    kind: str  # a frame kind of racoon_relay.link
    uplink: bool


@dataclass(frozen=True)
class TopicMap:
    routes: tuple[Route, ...]
    relay_acks: str  # ground topic of the relay's own nacks


def load_topic_map(path: str | Path) -> TopicMap:
    """Read and check a topic map; ValueError names the file and what is wrong."""
    path = Path(path)
    try:
        document = yaml.safe_load(path.read_text())
    except (OSError, yaml.YAMLError) as error:
        raise ValueError(f"cannot read the topic map {path}: {error}") from None
    if not isinstance(document, dict):
        raise ValueError(f"topic map {path}: expected a mapping with uplink and downlink lists")
    routes = []
    for direction, source_side, destination_side in (("uplink", "ground", "space"), ("downlink", "space", "ground")):
        entries = document.get(direction) or []
        if not isinstance(entries, list):
            raise ValueError(f"topic map {path}: {direction} must be a list")
        for index, entry in enumerate(entries):
            where = f"topic map {path}: {direction}[{index}]"
            if not isinstance(entry, dict):
                raise ValueError(f"{where} must be a mapping")
            missing = sorted({source_side, destination_side, "type", "qos", "kind"} - set(entry))
            if missing:
                raise ValueError(f"{where} lacks {', '.join(missing)}")
            if entry["kind"] not in KINDS:
                raise ValueError(f"{where}: kind must be one of {', '.join(KINDS)}, got {entry['kind']!r}")
            if entry["qos"] not in QOS_KINDS:
                raise ValueError(f"{where}: qos must be one of {', '.join(QOS_KINDS)}, got {entry['qos']!r}")
            if str(entry["type"]).count("/") != 2:
                raise ValueError(f"{where}: type must be package/msg/Name, got {entry['type']!r}")
            for side in (source_side, destination_side):
                if not str(entry[side]).startswith("/"):
                    raise ValueError(f"{where}: {side} topic must be absolute, got {entry[side]!r}")
            routes.append(Route(str(entry[source_side]), str(entry[destination_side]), str(entry["type"]),
                                str(entry["qos"]), str(entry["kind"]), direction == "uplink"))  # fmt: skip
    if not any(r.uplink for r in routes) or all(r.uplink for r in routes):
        raise ValueError(f"topic map {path}: needs at least one uplink and one downlink route")
    seen: set[tuple[bool, str]] = set()
    for route in routes:
        key = (route.uplink, route.destination)
        if key in seen:
            raise ValueError(f"topic map {path}: two routes publish {route.destination}")
        seen.add(key)
    relay_acks = str(document.get("relay_acks", ""))
    if not relay_acks.startswith("/"):
        raise ValueError(f"topic map {path}: relay_acks must name the ground topic of the relay's nacks")
    return TopicMap(tuple(routes), relay_acks)

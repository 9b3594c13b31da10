"""Ground, relay and space as three hosts on one machine: network namespaces joined by veth (docs/architecture.md §8).

    ground 10.23.1.1 ── veth ── 10.23.1.2 relay 10.23.2.1 ── veth ── 10.23.2.2 space

The relay host has no IP forwarding, so the ground host has no route to the space host at all: the
relay process is the only path between the segments, as the GEO relay is in orbit. DDS runs over
UDPv4 only (Fast DDS would wrongly try shared memory across the namespaces of one machine),
discovery by static peers (``ROS_STATIC_PEERS``) within each link's subnet.

A process goes onto a host by ``ip netns exec`` (``Hosts.command``) with that host's DDS
environment (``Hosts.environment``); a thread of this process by ``Hosts.enter`` (``setns``: the
namespace is per thread, and the DDS participant a thread creates keeps its sockets there). Making
namespaces needs root (CAP_SYS_ADMIN and CAP_NET_ADMIN); ``three_hosts`` raises ``HostsUnavailableError``
with the system's reason where it cannot. No rclpy here.
"""

from __future__ import annotations

import os
import subprocess
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass

ROLES = ("ground", "relay", "space")
LINKS = (("g", ("ground", "relay"), 1), ("s", ("relay", "space"), 2))  # veth name letter, ends, subnet 10.23.N.0/24
PEERS = {"ground": "10.23.1.2", "relay": "10.23.1.1;10.23.2.2", "space": "10.23.2.1"}  # whom each host's DDS asks


class HostsUnavailableError(RuntimeError):
    """This machine cannot make network namespaces (not root, no ``ip``, or a container without the rights)."""


def ip(*arguments: str, namespace: str | None = None) -> str:
    command = ["ip", *arguments] if namespace is None else ["ip", "netns", "exec", namespace, "ip", *arguments]
    return subprocess.run(command, check=True, capture_output=True, text=True).stdout


@dataclass(frozen=True)
class Hosts:
    names: dict[str, str]  # role → namespace name

    def command(self, role: str, command: list[str]) -> list[str]:
        """``command`` run on ``role``'s host (``ip netns exec`` execs it: the PID stays the command's)."""
        return ["ip", "netns", "exec", self.names[role], *command]

    @staticmethod
    def environment(role: str) -> dict[str, str]:
        """The DDS settings of a process on ``role``'s host."""
        return {"ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET", "ROS_STATIC_PEERS": PEERS[role],
                "FASTDDS_BUILTIN_TRANSPORTS": "UDPv4"}  # fmt: skip

    def enter(self, role: str) -> None:
        """Move the calling thread onto ``role``'s host (sockets it creates from now on live there)."""
        fd = os.open(f"/var/run/netns/{self.names[role]}", os.O_RDONLY)
        try:
            os.setns(fd, os.CLONE_NEWNET)
        finally:
            os.close(fd)


@contextmanager
def three_hosts(suffix: str | None = None) -> Iterator[Hosts]:
    """Make the three hosts (named ``racoon-ROLE-SUFFIX``, default the PID); remove them on leaving."""
    suffix = suffix or str(os.getpid())
    names = {role: f"racoon-{role}-{suffix}" for role in ROLES}
    try:
        ip("netns", "add", names["ground"])
    except (OSError, subprocess.CalledProcessError) as error:
        reason = (getattr(error, "stderr", "") or str(error)).strip()
        raise HostsUnavailableError(f"cannot create network namespaces here: {reason}") from None
    try:
        ip("netns", "add", names["relay"])
        ip("netns", "add", names["space"])
        for name in names.values():
            ip("link", "set", "lo", "up", namespace=name)
        for letter, (left, right), subnet in LINKS:
            a, b = f"rc{letter}a{suffix}"[:15], f"rc{letter}b{suffix}"[:15]  # interface names: 15 characters at most
            ip("link", "add", a, "type", "veth", "peer", "name", b)
            ip("link", "set", a, "netns", names[left])
            ip("link", "set", b, "netns", names[right])
            ip("addr", "add", f"10.23.{subnet}.1/24", "dev", a, namespace=names[left])
            ip("addr", "add", f"10.23.{subnet}.2/24", "dev", b, namespace=names[right])
            ip("link", "set", a, "up", namespace=names[left])
            ip("link", "set", b, "up", namespace=names[right])
        # A route for DDS's multicast discovery at either end (the relay finds both by its static peers).
        ip("route", "add", "224.0.0.0/4", "dev", f"rcga{suffix}"[:15], namespace=names["ground"])
        ip("route", "add", "224.0.0.0/4", "dev", f"rcsb{suffix}"[:15], namespace=names["space"])
        yield Hosts(names)
    finally:
        for name in names.values():
            subprocess.run(["ip", "netns", "del", name], capture_output=True, check=False)

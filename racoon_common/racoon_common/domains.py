"""DDS domain ids of the lab's segments (docs/architecture.md §2), and leases of free ids for tests.

The thesis isolates applications by DDS domain (§2.2.3). The ground segment (MCC, dashboard)
and the space segment (dynamics, OBDH, recorder) live on different domain ids; only the relay
joins both. Defaults are 21 (ground) and 22 (space); the environment variables
``RACOON_GROUND_DOMAIN`` and ``RACOON_SPACE_DOMAIN`` override them, which is how every test run
gets its own pair.

This module does not import rclpy.
"""

from __future__ import annotations

import fcntl
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import IO

DEFAULT_DOMAINS: dict[str, int] = {"ground": 21, "space": 22}
ENVIRONMENT_VARIABLES: dict[str, str] = {
    "ground": "RACOON_GROUND_DOMAIN",
    "space": "RACOON_SPACE_DOMAIN",
}
# Fast DDS derives its UDP ports from the domain id (7400 + 250·id + …): ids above 232 give
# ports beyond 65535, so they are refused here rather than failing inside the middleware.
MAX_DOMAIN_ID = 232
# Ids handed out to tests; the lab's defaults (21, 22) and low ids other software uses stay free.
TEST_DOMAIN_RANGE = range(30, 100)


class DomainError(ValueError):
    """A domain name or id that cannot be used."""


def _parse_id(text: str, origin: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise DomainError(f"{origin}: {text!r} is not a domain id (an integer 0..{MAX_DOMAIN_ID})") from None
    if not 0 <= value <= MAX_DOMAIN_ID:
        raise DomainError(f"{origin}: domain id {value} is outside 0..{MAX_DOMAIN_ID}")
    return value


def segment_domain(segment: str, environ: dict[str, str] | None = None) -> int:
    """Domain id of a segment ("ground" or "space"), honouring the environment override."""
    if segment not in DEFAULT_DOMAINS:
        raise DomainError(f"unknown segment {segment!r}; expected one of {sorted(DEFAULT_DOMAINS)}")
    env = os.environ if environ is None else environ
    variable = ENVIRONMENT_VARIABLES[segment]
    if variable in env and env[variable] != "":
        return _parse_id(env[variable], variable)
    return DEFAULT_DOMAINS[segment]


def resolve_domain(spec: str, environ: dict[str, str] | None = None) -> int:
    """Turn a user's ``--domain`` value (``ground``, ``space`` or a number) into a domain id."""
    if spec in DEFAULT_DOMAINS:
        return segment_domain(spec, environ)
    return _parse_id(spec, "--domain")


@dataclass
class DomainLease:
    """Exclusive use of a pair of domain ids on this machine while the lease is held.

    The lock files live in a shared directory and are held with ``flock``: two test runs (or two
    tests of one run) never get the same ids, and a crashed holder frees its ids automatically
    because the kernel drops the lock with the process.
    """

    ground: int
    space: int
    _handles: list[IO[str]]

    def environment(self) -> dict[str, str]:
        """Environment variables that put a child process on this lease's domains."""
        return {
            ENVIRONMENT_VARIABLES["ground"]: str(self.ground),
            ENVIRONMENT_VARIABLES["space"]: str(self.space),
        }

    def release(self) -> None:
        for handle in self._handles:
            fcntl.flock(handle, fcntl.LOCK_UN)
            handle.close()
        self._handles.clear()

    def __enter__(self) -> DomainLease:
        return self

    def __exit__(self, *exc: object) -> None:
        self.release()


def lock_directory() -> Path:
    path = Path(os.environ.get("RACOON_DOMAIN_LOCK_DIR", Path(tempfile.gettempdir()) / "racoon-domain-locks"))
    path.mkdir(parents=True, exist_ok=True)
    return path


def _try_lock(directory: Path, domain_id: int) -> IO[str] | None:
    handle = (directory / f"domain-{domain_id}.lock").open("a+")  # held open for the lease
    try:
        fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        handle.close()
        return None
    return handle


def lease_domain_pair(candidates: range = TEST_DOMAIN_RANGE, directory: Path | None = None) -> DomainLease:
    """Lease two free domain ids (ground, space) from ``candidates``."""
    directory = lock_directory() if directory is None else directory
    held: list[tuple[int, IO[str]]] = []
    for domain_id in candidates:
        handle = _try_lock(directory, domain_id)
        if handle is None:
            continue
        held.append((domain_id, handle))
        if len(held) == 2:
            (ground, ground_handle), (space, space_handle) = held
            return DomainLease(ground, space, [ground_handle, space_handle])
    for _, handle in held:
        fcntl.flock(handle, fcntl.LOCK_UN)
        handle.close()
    raise DomainError(f"no two free domain ids in {candidates.start}..{candidates.stop - 1} (all leased)")

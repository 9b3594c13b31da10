"""Fixtures of the system tests: every test gets its own pair of DDS domain ids."""

from __future__ import annotations

from collections.abc import Iterator

import pytest

from racoon_common.domains import DomainLease, lease_domain_pair
from racoon_testing import ProcessGroup


@pytest.fixture
def domains() -> Iterator[DomainLease]:
    with lease_domain_pair() as lease:
        yield lease


@pytest.fixture
def processes(domains: DomainLease) -> Iterator[ProcessGroup]:
    group = ProcessGroup(domains)
    try:
        yield group
    finally:
        group.stop_all()

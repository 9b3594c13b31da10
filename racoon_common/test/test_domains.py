"""Segment domain ids, the --domain option, and the leases that keep test runs apart."""

from __future__ import annotations

import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from racoon_common.domains import (
    DEFAULT_DOMAINS,
    DomainError,
    lease_domain_pair,
    resolve_domain,
    segment_domain,
)


def test_defaults_and_overrides() -> None:
    assert segment_domain("ground", {}) == DEFAULT_DOMAINS["ground"] == 21
    assert segment_domain("space", {}) == DEFAULT_DOMAINS["space"] == 22
    assert segment_domain("space", {"RACOON_SPACE_DOMAIN": "57"}) == 57
    assert resolve_domain("ground", {"RACOON_GROUND_DOMAIN": "40"}) == 40
    assert resolve_domain("7", {}) == 7


@pytest.mark.parametrize(("spec", "message"), [("orbit", "not a domain id"), ("233", "outside"), ("-1", "outside")])
def test_bad_domain_specs_are_refused(spec: str, message: str) -> None:
    with pytest.raises(DomainError, match=message):
        resolve_domain(spec, {})


def test_a_bad_environment_override_names_the_variable() -> None:
    with pytest.raises(DomainError, match="RACOON_GROUND_DOMAIN"):
        segment_domain("ground", {"RACOON_GROUND_DOMAIN": "x"})
    with pytest.raises(DomainError, match="unknown segment"):
        segment_domain("moon", {})


def test_leases_are_exclusive_and_freed(tmp_path: Path) -> None:
    first = lease_domain_pair(range(30, 35), tmp_path)
    second = lease_domain_pair(range(30, 35), tmp_path)
    assert {first.ground, first.space}.isdisjoint({second.ground, second.space})
    with pytest.raises(DomainError, match="no two free domain ids"):
        lease_domain_pair(range(30, 35), tmp_path)  # one id left: not a pair
    first.release()
    third = lease_domain_pair(range(30, 35), tmp_path)
    assert (third.ground, third.space) == (first.ground, first.space)
    assert third.environment() == {"RACOON_GROUND_DOMAIN": str(third.ground), "RACOON_SPACE_DOMAIN": str(third.space)}
    second.release()
    third.release()


def test_a_lease_held_by_another_process_is_skipped(tmp_path: Path) -> None:
    holder = subprocess.Popen(
        [sys.executable, "-c", textwrap.dedent(f"""
            import sys, time
            from pathlib import Path
            from racoon_common.domains import lease_domain_pair
            lease = lease_domain_pair(range(30, 40), Path({str(tmp_path)!r}))
            print(lease.ground, lease.space, flush=True)
            sys.stdin.read()
        """)],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        text=True,
    )  # fmt: skip
    try:
        held = {int(x) for x in holder.stdout.readline().split()}
        with lease_domain_pair(range(30, 40), tmp_path) as mine:
            assert held == {30, 31}
            assert {mine.ground, mine.space}.isdisjoint(held)
    finally:
        holder.communicate("", timeout=10)
    # The holder is gone: the kernel dropped its locks.
    with lease_domain_pair(range(30, 40), tmp_path) as after:
        assert (after.ground, after.space) == (30, 31)

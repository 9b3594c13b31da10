"""``./racoon test``: ruff (lint and format), then pytest over every package's tests and ``test/``.

Runs inside the workspace environment (``./racoon`` sources it). The run leases its own pair of
DDS domain ids and keeps discovery on this host, so parallel runs never see each other; system
tests lease a further pair each (``test/racoon_testing.py``).
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
from pathlib import Path
from xml.etree import ElementTree

from racoon_common.domains import lease_domain_pair

ROOT = Path(__file__).resolve().parent.parent
PYTEST_NO_TESTS_COLLECTED = 5


def main(argv: list[str]) -> int:
    for command in (["ruff", "check", "."], ["ruff", "format", "--check", "."]):
        print("$ " + " ".join(command), flush=True)
        if subprocess.run(command, cwd=ROOT).returncode != 0:
            print("ruff found problems (`ruff check --fix . && ruff format .` mends most)", file=sys.stderr)
            return 1
    with lease_domain_pair() as lease:
        env = dict(os.environ)
        env.update(lease.environment())
        env["ROS_DOMAIN_ID"] = str(lease.space)
        env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
        print(f"test run on DDS domains ground={lease.ground} space={lease.space} (localhost only)", flush=True)
        with tempfile.TemporaryDirectory() as scratch:
            report = Path(scratch) / "junit.xml"
            command = [sys.executable, "-m", "pytest", f"--junitxml={report}", *argv]
            code = subprocess.run(command, cwd=ROOT, env=env).returncode
            counts = junit_counts(report)
    if counts is not None:
        # The last line: the counts, skips included (each skip's reason is in pytest's summary above).
        print(f"tests: {counts['passed']} passed, {counts['failed']} failed, {counts['skipped']} skipped", flush=True)
    if code == PYTEST_NO_TESTS_COLLECTED:
        print("pytest collected no tests: that is a failure here", file=sys.stderr)
        return 1
    return code


def junit_counts(report: Path) -> dict[str, int] | None:
    """passed / failed (errors included) / skipped from pytest's JUnit XML report; None without one."""
    if not report.exists():
        return None
    suites = ElementTree.parse(report).getroot()
    totals = {"tests": 0, "failures": 0, "errors": 0, "skipped": 0}
    for suite in suites.iter("testsuite"):
        for key in totals:
            totals[key] += int(suite.get(key, 0))
    failed = totals["failures"] + totals["errors"]
    return {"passed": totals["tests"] - failed - totals["skipped"], "failed": failed, "skipped": totals["skipped"]}


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))

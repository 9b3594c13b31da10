"""The test command's closing line: its counts come from pytest's own JUnit report."""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
import run_tests


def test_the_closing_counts_add_errors_to_failures_and_keep_skips(tmp_path: Path) -> None:
    report = tmp_path / "junit.xml"
    report.write_text(
        '<testsuites><testsuite name="pytest" tests="12" failures="2" errors="1" skipped="3"/>'
        '<testsuite name="more" tests="4" failures="0" errors="0" skipped="1"/></testsuites>'
    )
    assert run_tests.junit_counts(report) == {"passed": 9, "failed": 3, "skipped": 4}
    assert run_tests.junit_counts(tmp_path / "none.xml") is None

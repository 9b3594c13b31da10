"""``./racoon test``: ruff (lint and format), then pytest over every package's tests and ``test/``.

Runs inside the workspace environment (``./racoon`` sources it). The run leases its own pair of
DDS domain ids and keeps discovery on this host, so parallel runs never see each other; system
tests lease a further pair each (``test/racoon_testing.py``).
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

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
        code = subprocess.run([sys.executable, "-m", "pytest", *argv], cwd=ROOT, env=env).returncode
    if code == PYTEST_NO_TESTS_COLLECTED:
        print("pytest collected no tests: that is a failure here", file=sys.stderr)
        return 1
    return code


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))

"""``./racoon run``: the main job — the full capture mission, headless, in lockstep (issue 9).

It is ``./racoon lab capture`` with the run folder under ``runs/<timestamp>-capture`` (or ``--out``):
every node, the recorder and the dashboard's ``.rrd``; a progress line; then the one-screen summary,
``summary.json``, the phase timeline, and how to open what was written. Any ``./racoon lab`` option
passes through (``--set target.omega_deg_s=[1.5,-1.0,2.5]``, ``--viewer serve``, ``--screenshot``).
Exit code: 0 on success, 1 when the mission or a success check failed, 2 on bad usage.
"""

from __future__ import annotations

import sys

from racoon_bringup import lab


def main(argv: list[str]) -> int:
    if argv and not argv[0].startswith("-"):
        print("./racoon run flies the capture scenario; for another one use ./racoon lab SCENARIO", file=sys.stderr)
        return lab.EXIT_BAD_USAGE
    return lab.main(["capture", *argv])


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))

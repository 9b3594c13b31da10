"""``./racoon run``: the main job, the full capture mission (issue 9).

The mission needs the dynamics, OBDH, relay and MCC nodes; the dashboard and the bringup do not exist yet. Until they
do, this says plainly what the lab can and cannot do, and exits non-zero: there is no fake mission.
"""

from __future__ import annotations

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

CAN = [
    "build the workspace: racoon_msgs interfaces and the ament_python packages (./racoon setup)",
    "inspect a live ROS graph on either segment: ./racoon topic list|echo|hz, ./racoon node list",
    "run any installed executable like `ros2 run`: ./racoon exec PKG EXECUTABLE",
    "simulate the servicer, arm and tumbling target: ./racoon exec racoon_dynamics dynamics",
    "reproduce thesis §3.5 (CRBA/ABA costs): ./racoon repro crba-cost --out DIR",
    "benchmark the simulation core, the planner and the NMPC: ./racoon bench dynamics planning nmpc",
    "reproduce thesis ch. 5 (NMPC): ./racoon repro unfold-rmac-nmpc / ring-obstacles / line-singularity",
    "reproduce thesis ch. 4 (STR, DLS, collision avoidance): ./racoon repro str-dls-single (and others)",
    "fly the capture mission on the space segment: the dynamics and obdh nodes (racoon_obdh/README.md),\n"
    "    commanded by signed telecommands; test/test_obdh_node.py runs it end to end in lockstep",
    "relay telecommands and telemetry through the simulated GEO link: ./racoon exec racoon_relay relay\n"
    "    (racoon_relay/README.md; ./racoon bench relay)",
    "operate from the ground through the relay: ./racoon mcc start|soft-stop|resume|abort|mode|status,\n"
    "    and Joy tele-operation with the mcc node (racoon_mcc/README.md)",
    "run the test suite: ./racoon test",
]
CANNOT = [
    "watch it: the predictive display and the Rerun dashboard (racoon_mcc, issue 8)",
    "start the whole lab, record and replay bags (racoon_bringup, issue 9)",
]
EXIT_NOT_AVAILABLE = 3


def main() -> int:
    print("RACOON: the whole lab cannot run yet; the dashboard and the one-command bringup are not built.\n")
    print("What works today:")
    for line in CAN:
        print(f"  + {line}")
    print("\nNot yet:")
    for line in CANNOT:
        print(f"  - {line}")
    print(f"\nSee README.md in {ROOT}.")
    return EXIT_NOT_AVAILABLE


if __name__ == "__main__":
    sys.exit(main())

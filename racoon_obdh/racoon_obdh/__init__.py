"""On-board data handling: AMM state machine, planning and NMPC (thesis §2.3.2-2.3.4, ch. 4-5).

``racoon_obdh.planning`` holds chapter 4 (task-priority IK, STR, DLS). The control and mission
cores and the ``obdh`` node arrive with issues 5 and 6.
"""

"""On-board data handling: AMM state machine, planning and NMPC (thesis §2.3.2-2.3.4, ch. 4-5).

The planning, control and mission cores and the `obdh` node arrive with issues 4-6; metadata only for now."""

"""On-board data handling: AMM state machine, planning and NMPC (thesis §2.3.2-2.3.4, ch. 4-5).

``racoon_obdh.planning`` holds chapter 4 and the reference paths (task-priority IK, STR, DLS,
collision avoidance, the generalized Jacobian, trajectories, manoeuvres); ``racoon_obdh.control``
chapter 5 (reduced dynamics, Kalman observer, condensed MPC, constraints, the prioritised QP,
RMAC). ``onboard.OnboardComputer`` runs one control period — target estimation
(``target_estimation``), the AMM (``amm``), planning and control — without ROS; ``telecommands``
verifies the operator's commands; the ``obdh`` node (``node.py``) runs it on the space domain.
"""

"""Free-floating multibody simulation of servicer, arm and target (thesis §2.3.1, ch. 3).

The ``dynamics`` node (``node.py``) owns simulated time and publishes the simulated world. Its core,
with no rclpy, is ``core.DynamicsCore`` (one control period: command watchdog, grasp, physics,
sensors, collisions) on ``simulator.Simulator`` (Pinocchio's ABA, RK4 at 1 kHz), with the tumbling
target (``rigid_body``), collision monitoring with coal (``collision``), ``sensors`` and
``lighting``. ``graph_tools`` holds chapter 3's graph tools and ``repro_crba_cost`` their
reproduction. The URDFs in ``urdf/`` (``models``) are also racoon_obdh's robot description.
"""

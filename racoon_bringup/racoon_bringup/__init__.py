"""Lab bringup, configuration, recording, replay and introspection.

``./racoon lab`` (``lab``) runs a scenario (``scenarios/*.yaml``, ``scenario``) with every node in
its own process, configured by ``config/NODE.yaml``. The ``record`` node (``recorder``, ``bag``)
writes every topic of both domains to one rosbag2/MCAP bag, from which ``summary`` computes the
run's summary; ``replay`` plays a bag back; ``hosts`` and ``space_agent`` put the segments on three
network namespaces. ``topic`` and ``node`` (``introspection``) stand in for the ``ros2`` CLI,
which the PyPI wheels do not ship.
"""

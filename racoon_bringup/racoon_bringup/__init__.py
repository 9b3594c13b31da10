"""Lab bringup, configuration, introspection, bag record and replay.

Today it carries the introspection tools (`topic`, `node`) that stand in for the `ros2` CLI,
which the PyPI wheels do not ship. The bringup, recorder and replay arrive with issue 9."""

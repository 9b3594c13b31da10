"""TM/TC relay through a simulated GEO satellite (thesis §2.2.1).

The ``relay`` node (``node.py``) is the only process that carries data between the ground and the
space DDS domain: the topics of ``config/topics.yaml`` (``topic_map``) cross it through the link
model (``link``: delay, jitter, loss, outages, bandwidth and bounded queues, in simulated time),
with a fixed delay or one from the orbits' geometry (``geometry``). It holds no telecommand key.
"""

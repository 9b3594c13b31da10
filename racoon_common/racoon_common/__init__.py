"""Small pieces every RACOON node shares: QoS profiles, DDS domains, node runners, conversions.

``qos`` holds the per-topic QoS profiles, ``domains`` the segments' DDS domain ids and the tests'
leases, ``nodes`` how every node's ``main`` runs; ``parameters``, ``conversions``, ``rotations``,
``telecommand_auth`` (signing on the ground, verifying on board), ``processes`` and
``reproduction`` are the rest.
"""

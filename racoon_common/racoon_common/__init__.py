"""Small pieces every RACOON node shares: the per-topic QoS profiles and the DDS domain ids."""

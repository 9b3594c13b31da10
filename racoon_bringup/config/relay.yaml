# Parameters of the `relay` node (racoon_relay). Nested names are the fields of
# racoon_relay.link.LinkConfig (uplink.*, downlink.*, geometry.*); unknown names are an error.
relay:
  ros__parameters:
    topic_map_file: ""             # empty: the installed racoon_relay/config/topics.yaml
    time_source: sim               # sim (the space side's /clock) | wall (benchmarks)
    mode: fixed                    # fixed | geometry (thesis §2.2.1, Fig. 2.5)
    fixed_delay_s: 0.27            # fixed mode, one way: light time over ~77 000 km + processing
    outages: ""                    # fixed mode: "start:end,..." simulated seconds with the link down
    status_period_s: 1.0           # LinkStatus on both sides, and at every change
    telemetry_deadline_s: 1.0      # QoS deadline of the telemetry: the ground's "link lost"
    seed: 11                       # jitter and loss draws
    geometry:
      ground_latitude_deg: 48.265  # Garching
      ground_longitude_deg: 11.670
      geo_longitude_deg: 13.0      # a data-relay satellite over Europe
      leo_altitude_km: 500.0
      leo_inclination_deg: 51.6
      leo_raan_deg: 0.0
      leo_phase_deg: 0.0
      min_elevation_deg: 5.0
      grazing_altitude_km: 100.0
      processing_delay_s: 0.02
    uplink:
      bandwidth_bps: 64000.0       # telecommands
      queue_limit: 100             # beyond: NACK_LINK to the operator
      jitter_s: 0.0
      retransmit_timeout_s: 1.0
      max_attempts: 5
      loss:
        model: none                # none | independent | gilbert_elliott
        probability: 0.0
    downlink:
      bandwidth_bps: 256000.0      # telemetry, status, acks
      queue_limit: 100
      jitter_s: 0.0
      loss:
        model: none
        probability: 0.0

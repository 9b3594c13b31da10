# The relay's topic map: the only things that cross between the ground and the space domain.
# kind: how the link treats a frame (racoon_relay.link): telecommand (reliable, never dropped
# silently), status (reliable, oldest dropped on overflow), telemetry (best effort, decimated).
# qos: a kind of racoon_common.qos (docs/architecture.md §4), the same on both sides.
relay_acks: /mcc/telecommand_ack    # where the relay answers a telecommand it cannot deliver (NACK_LINK)
uplink:                             # ground → space
  - ground: /mcc/telecommand
    space: /obdh/telecommand
    type: racoon_msgs/msg/Telecommand
    qos: telecommand
    kind: telecommand
downlink:                           # space → ground
  - space: /obdh/telemetry
    ground: /mcc/telemetry
    type: racoon_msgs/msg/Telemetry
    qos: telemetry
    kind: telemetry
  - space: /obdh/mission_status
    ground: /mcc/mission_status
    type: racoon_msgs/msg/MissionStatus
    qos: status
    kind: status
  - space: /obdh/telecommand_ack
    ground: /mcc/telecommand_ack
    type: racoon_msgs/msg/TelecommandAck
    qos: telecommand
    kind: status

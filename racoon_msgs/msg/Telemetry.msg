# One downlink telemetry frame from the servicer's OBDH to the ground, through the GEO relay.

std_msgs/Header header                # stamp: on-board simulated time when the frame was built [s]
uint64 frame_counter                  # increments by one per frame; gaps reveal downlink loss
ServicerState servicer                # servicer state as known on board
TargetState target                    # target state as estimated on board
MissionStatus mission                 # current AMM phase, mode and last transition
ControllerStatus controller           # last motion-controller diagnostics

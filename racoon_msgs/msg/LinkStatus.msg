# State of the TM/TC link through the GEO relay, as seen by one side (thesis §2.2.1).
# Published reliable + transient local on both the ground and the space domain.

std_msgs/Header header            # stamp: simulated time [s]
bool up                           # true when both hops are visible and the link is not in outage
string mode                       # link model: "fixed" or "geometry"
float64 uplink_delay_s            # current one-way ground → space delay, light time + processing [s]
float64 downlink_delay_s          # current one-way space → ground delay [s]
float64 uplink_loss               # fraction of uplink packets lost over the last window [0..1]
float64 downlink_loss             # fraction of downlink packets lost over the last window [0..1]
uint32 uplink_queue               # telecommands queued, waiting for the link or bandwidth
uint32 downlink_queue             # telemetry frames queued
float64 time_to_next_change_s     # time until the link next opens (if down) or closes (if up) [s]; -1 if unknown

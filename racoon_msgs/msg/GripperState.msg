# The gripper's own sensors (published by the dynamics node with the other measurements).
# The OBDH learns whether a grasp held from the latch switch, never from the simulator's truth.

uint8 OPEN = 0                # fingers open
uint8 CLOSED = 1              # fingers closed

std_msgs/Header header     # stamp: simulated time of the reading [s]
uint8 fingers              # OPEN or CLOSED
bool latched               # the latch switch: the grapple fixture is held

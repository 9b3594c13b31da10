# The servicer's contact skin (every arm link, the gripper, the bus), published by the dynamics node
# with the other measurements (racoon_dynamics.sensors.contact_sensors). The OBDH learns of a contact
# from it, never from the simulator's truth (/servicer/collisions).

std_msgs/Header header     # stamp: simulated time of the period the contacts were felt in [s]
string[] bodies            # the servicer's bodies that felt a touch above the skin's threshold
float64[] force            # the largest contact force on each [N], same order

# Target satellite state (ground truth from the simulator, or an on-board estimate).
# Frames: "world" as in ServicerState; "target" is the target bus body frame at its centre of mass;
# "capture_point" is the grapple fixture frame on one face of the bus.

std_msgs/Header header                  # stamp: simulated time [s]; frame_id: "world"
geometry_msgs/Pose pose                 # pose of "target" in "world" [m, unit quaternion xyzw]
geometry_msgs/Twist twist               # target velocity: linear [m/s], angular [rad/s], expressed in "world"
geometry_msgs/Pose capture_point_pose   # pose of "capture_point" in "world" [m, unit quaternion xyzw]
geometry_msgs/Twist capture_point_twist # capture point velocity, linear [m/s] and angular [rad/s], in "world"
bool attached                           # true while rigidly attached to the servicer's tool frame
bool estimated                          # false: simulator ground truth; true: on-board estimate
float64[36] pose_covariance             # row-major 6x6 covariance of (x, y, z, rot_x, rot_y, rot_z) [m², rad²]; zeros for ground truth; [0] = -1: no estimate yet (REP 145)

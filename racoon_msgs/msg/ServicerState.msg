# Servicer state: bus (free-flyer base), 7-DOF arm and gripper, as simulated or estimated.
# Frames: "world" is the inertial frame of the simulation (origin and axes: the bus frame at t = 0;
# in OBDH telemetry: origin at the servicer's centre of mass, which zero momentum keeps fixed);
# "base" is the bus body frame at its geometric centre.

uint8 FREE_FLOATING = 0          # no base force or torque (thesis §2.1)
uint8 FREE_FLYING = 1            # base torque only
uint8 AUTO_FLYING = 2            # base force and torque

uint8 GRIPPER_OPEN = 0           # fingers open
uint8 GRIPPER_CLOSED = 1         # fingers closed (holding the target when target_attached)

uint8 COMMAND_NOMINAL = 0        # the last joint command was applied as sent
uint8 COMMAND_SAFE_DEADLINE = 1  # no command within the deadline: safe command (joint damping, zero wrench)
uint8 COMMAND_SAFE_INVALID = 2   # the last command was rejected (NaN, wrong length, out of range): safe command

std_msgs/Header header                  # stamp: simulated time [s]; frame_id: "world"
geometry_msgs/Pose base_pose            # pose of "base" in "world" [m, unit quaternion xyzw]
geometry_msgs/Twist base_twist          # base velocity: linear [m/s] and angular [rad/s], both expressed in "world"
string[] joint_names                    # arm joints, base to tip; every array below follows this order
float64[] joint_position                # joint angles [rad]
float64[] joint_velocity                # joint rates [rad/s]
float64[] joint_torque                  # torques applied this period, after saturation [N·m]
bool[] torque_saturated                 # per joint: true when the commanded torque was clipped this period
uint8 gripper                           # GRIPPER_OPEN or GRIPPER_CLOSED
geometry_msgs/Pose end_effector_pose    # pose of the gripper's tool frame in "world" [m, unit quaternion xyzw]
geometry_msgs/Twist end_effector_twist  # tool frame velocity, linear [m/s] and angular [rad/s], expressed in "world"
geometry_msgs/Vector3 linear_momentum   # total linear momentum of servicer (+ attached target), in "world" [N·s]
geometry_msgs/Vector3 angular_momentum  # total angular momentum about the "world" origin, in "world" [N·m·s]
uint8 flying_mode                       # FREE_FLOATING, FREE_FLYING or AUTO_FLYING
bool target_attached                    # true after a successful grasp: target rigidly attached to the tool frame
uint8 command_state                     # COMMAND_NOMINAL, COMMAND_SAFE_DEADLINE or COMMAND_SAFE_INVALID
string command_reason                   # why the safe command is applied (empty when nominal)
builtin_interfaces/Time applied_command_stamp  # the dynamics': the last joint command received (even one rejected)
                                        # when this period was simulated, -1 s if none; before the period's start
                                        # (header.stamp less a period): a missed deadline (0 in the OBDH's telemetry)
uint32 grasp_attempts                   # gripper closings since the last reset
string grasp_result                     # outcome of the last closing: "captured" or "failed: <reason>"

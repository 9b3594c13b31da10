# Joint-level command from the OBDH's motion controller to the servicer (100 Hz by default).
# The dynamics node rejects a command with NaN/Inf, a wrong length, unknown joint names or values
# outside the limits, and applies its safe command instead (ServicerState.command_state).

uint8 GRIPPER_KEEP = 0           # leave the gripper as it is
uint8 GRIPPER_OPEN = 1           # open the gripper
uint8 GRIPPER_CLOSE = 2          # close the gripper (a grasp is attempted)

std_msgs/Header header           # stamp: simulated time the command was computed for [s]
uint64 sequence                  # strictly increasing per sender; lets lockstep pair commands with periods
string[] joint_names             # joint order of joint_torque; empty means the model's canonical order
float64[] joint_torque           # requested joint torques, before saturation [N·m]
uint8 gripper                    # GRIPPER_KEEP, GRIPPER_OPEN or GRIPPER_CLOSE
bool apply_base_wrench           # false: free-floating (base_wrench ignored)
geometry_msgs/Wrench base_wrench # base force [N] and torque [N·m], expressed in the bus frame "base"

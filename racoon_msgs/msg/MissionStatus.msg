# The AMM's current state and the reason of its last transition (thesis §2.3.2).
# Published reliable + transient local: a late joiner sees the current phase.

uint8 MODE_AUTONOMOUS = 0        # the AMM runs the mission sequence
uint8 MODE_MANUAL = 1            # the operator commands the end-effector twist; constraints stay active

std_msgs/Header header           # stamp: simulated time of the transition or report [s]
string phase                     # top-level state, e.g. "station_keeping", "robotic_operations", "complete"
string sub_state                 # innermost active state, e.g. "tracking.close_in"; empty if none
string previous                  # innermost state before the last transition
uint8 mode                       # MODE_AUTONOMOUS or MODE_MANUAL
string reason                    # why the last transition happened (guard, telecommand, event)
string event                     # the AMM event that fired it: a telecommand's name ("start", "manoeuvre"),
                                 # or an internal one ("manoeuvre_done", "guard_failed"); empty at OBDH start
string[] arguments               # the firing telecommand's name=value arguments, e.g. ["path=ring"]
uint32 transition_count          # number of transitions since the OBDH started
bool paused                      # true while soft-stopped

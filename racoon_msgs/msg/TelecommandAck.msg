# The answer to one telecommand: every telecommand gets exactly one ack or nack.

uint8 ACCEPTED = 0          # verified and executed (or queued for execution)
uint8 NACK_MALFORMED = 1    # fields missing, too long or unparsable
uint8 NACK_AUTH = 2         # authentication tag does not verify
uint8 NACK_REPLAY = 3       # sequence already seen or outside the replay window
uint8 NACK_EXPIRED = 4      # time tag older than the allowed age, or in the future
uint8 NACK_STATE = 5        # the command is not allowed in the current mission state
uint8 NACK_UNKNOWN = 6      # unknown command name
uint8 NACK_LINK = 7         # the relay could not deliver it (uplink queue full / link down past its bound)

std_msgs/Header header      # stamp: simulated time of the decision [s]
uint64 sequence             # sequence of the telecommand answered
string command              # command name answered (as received)
uint8 status                # ACCEPTED or one of the NACK_* codes
string reason               # human-readable reason, always set for a nack
string origin               # who decided: "obdh" or "relay"

# A telecommand from the Mission Control Center to the servicer, through the GEO relay.
# auth_tag = HMAC-SHA256(key, canonical encoding of sequence, time_tag, command, arguments);
# the relay holds no key and cannot forge or alter a command. The space side rejects a bad tag,
# a replayed sequence, an expired time tag and a command the current mission state forbids.

builtin_interfaces/Time time_tag # simulated time at which the ground issued (signed) the command [s]
uint64 sequence                  # strictly increasing per key; replay protection window on board
string source                    # operator console id (informational, signed through key_id)
string key_id                    # which shared key signed this command
string command                   # command name, e.g. "start", "soft_stop", "abort" (≤ 64 bytes)
string[] arguments               # "name=value" pairs, in signed order (each ≤ 256 bytes, ≤ 32 pairs)
uint8[32] auth_tag               # HMAC-SHA256 tag [32 bytes]; assign list(digest), not bytes
